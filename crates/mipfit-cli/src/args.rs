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

/// The engine-file flags of `mipfit export` and `mipfit fit --format` (one definition): the
/// format and its options (`mipfit_export::ExportOptions`).
#[derive(Args, Debug, Clone, Default)]
pub struct ExportFormatArgs {
    /// Engine files to write (mipfit export: required; mipfit fit: also write them beside the
    /// chain as OUT_engine.*).
    #[arg(long, value_parser = named::<mipfit_export::Format>(), value_name = "FORMAT")]
    pub format: Option<mipfit_export::Format>,
    /// png: bits per channel.
    #[arg(long, value_name = "8|16", default_value_t = 8, value_parser = clap::builder::PossibleValuesParser::new(["8", "16"]).map(|s| s.parse::<u8>().expect("8 or 16")))]
    pub bits: u8,
    /// dds: BC7 normals (RGB) instead of BC5 (RG, z rebuilt by the reader).
    #[arg(long)]
    pub bc7: bool,
    /// ktx2-uastc: UASTC rate-distortion optimization (smaller after zstd, a little more error).
    #[arg(long)]
    pub rdo: bool,
    /// ktx2-uastc: zstd supercompression at LEVEL (1-22).
    #[arg(long, value_name = "LEVEL", value_parser = clap::value_parser!(u32).range(1..=22))]
    pub zstd: Option<u32>,
    /// ktx2, ktx2-uastc: pack roughness into G of this metallic-roughness image (R occlusion
    /// and B metallic kept; resized to each level's size): writes OUT_orm.ktx2 instead of
    /// OUT_roughness.ktx2.
    #[arg(long, value_name = "IMAGE")]
    pub pack_mr: Option<PathBuf>,
}

impl ExportFormatArgs {
    /// The library's options; a flag that does not apply to the format is a usage error.
    pub fn options(
        &self,
        format: mipfit_export::Format,
    ) -> Result<mipfit_export::ExportOptions, crate::exit::Fail> {
        let opts = mipfit_export::ExportOptions {
            bits: self.bits,
            bc7: self.bc7,
            rdo: self.rdo,
            zstd: self.zstd,
            pack_mr: self.pack_mr.clone(),
            // Set from the chain by the export itself.
            anisotropy: false,
        };
        if let Some((option, formats)) = opts.misapplied(format) {
            return Err(crate::exit::Fail::Usage(format!(
                "--{} is for --format {formats}, not {}",
                option.replace('_', "-"),
                format.name()
            )));
        }
        Ok(opts)
    }
}
