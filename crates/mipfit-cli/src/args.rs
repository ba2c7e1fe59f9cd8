//! Flags that several subcommands share, each defined once (as ripgrep's `defs.rs`), and the
//! parser that turns a library enum's names into a flag's values.
//!
//! The library enums ([`mipfit_core::Named`]: `Method`, `ErrorIntegral`, `InitMode`, `Brdf`,
//! `Mode`, `LevelRule`, …) carry their own names, help lines and parsing, so a flag over one of
//! them is `#[arg(long, value_parser = named::<T>(), default_value = "…")]`: its possible
//! values and their help come from the library and cannot drift from it.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::Args;
use mipfit_core::Named;
use std::path::{Path, PathBuf};

/// The value parser of a flag whose values are the names of `T` ([`Named`]), with each
/// value's help line shown by `--help`.
pub fn named<T: Named + Clone>() -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(
        T::ALL
            .iter()
            .map(|v| PossibleValue::new(v.name()).help(v.help())),
    )
    .map(|s: String| T::from_name(&s).expect("clap checked the possible values"))
}

/// `--json`: the command's report as JSON on stdout instead of text.
#[derive(Args, Debug, Clone, Default)]
pub struct JsonArg {
    /// Print the report as JSON on stdout instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `-o/--output` (alias `--out`), `--force` and `--json`: where a command writes, whether it
/// may replace what is there, and how it reports. Each command words `--output`'s help and
/// value name with `#[command(mut_arg("output", …))]`.
#[derive(Args, Debug, Clone)]
pub struct OutputArgs {
    /// Where to write.
    #[arg(short, long, value_name = "OUT", alias = "out")]
    pub output: PathBuf,
    /// Overwrite existing outputs.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub report: JsonArg,
}

impl OutputArgs {
    /// The output path.
    pub fn path(&self) -> &Path {
        &self.output
    }

    /// Whether the report goes to stdout as JSON.
    pub fn json(&self) -> bool {
        self.report.json
    }
}
