//! `mipfit`: fit non-linearly optimized Blinn-Phong MIP chains (US 7,973,799 B2) and measure them.
//!
//! A thin binary over `mipfit-core` (maths) and `mipfit-io` (files): one file per subcommand.
//! Exit codes (documented in the README): 0 success, 1 usage, 2 I/O, 3 invalid input,
//! 4 internal error.

mod cmd_compare;
mod cmd_demo;
mod cmd_eval;
mod cmd_fit;
mod cmd_info;
mod cmd_render;
mod cmd_view;
mod exit;
mod material;
mod output;
mod progress;
mod scene_args;

use clap::{Parser, Subcommand};
use exit::Fail;

/// Non-linearly optimized MIP chains for normal-mapped specular shading.
#[derive(Parser, Debug)]
#[command(name = "mipfit", version, about, long_about = None, args_override_self = true)]
struct Cli {
    /// Worker threads (default: all cores). Output bytes do not depend on it.
    #[arg(long, global = true, value_name = "N")]
    threads: Option<usize>,
    /// No progress bar or status messages on stderr.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Fit the MIP chain of a normal map and write it as KTX2.
    Fit(cmd_fit::FitArgs),
    /// Score a chain against the level-0 truth, beside linear, Toksvig and vMF.
    Eval(cmd_eval::EvalArgs),
    /// Describe and validate a KTX2 chain.
    Info(cmd_info::InfoArgs),
    /// Render one frame: texture-space lighting, screen shading or the supersampled reference.
    Render(cmd_render::RenderArgs),
    /// Every mode along a camera path, scored against the reference: images, GIF, JSON, HTML.
    Compare(cmd_compare::CompareArgs),
    /// Open a window on a scene rendered on the GPU (orbit, zoom, switch modes).
    View(cmd_view::ViewArgs),
    /// Run the whole job on a built-in procedural map (vertical stripes, the patent's FIG. 1B).
    Demo(cmd_demo::DemoArgs),
}

fn run(cli: Cli) -> Result<(), Fail> {
    if let Some(n) = cli.threads {
        if n == 0 {
            return Err(Fail::Usage("--threads must be at least 1".into()));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| Fail::Internal(format!("cannot start {n} threads: {e}")))?;
    }
    match cli.command {
        Command::Fit(a) => cmd_fit::run(&a, cli.quiet),
        Command::Eval(a) => cmd_eval::run(&a, cli.quiet),
        Command::Info(a) => cmd_info::run(&a),
        Command::Render(a) => cmd_render::run(&a, cli.quiet),
        Command::Compare(a) => cmd_compare::run(&a, cli.quiet),
        Command::View(a) => cmd_view::run(&a, cli.quiet),
        Command::Demo(a) => cmd_demo::run(&a, cli.quiet),
    }
}

/// A scene file's path and the flags it contributed.
type SceneFlags = Option<(String, Vec<String>)>;

/// The command line with a `--scene FILE` expanded: the file's flags go right after the
/// subcommand, before the command line's own, so that the command line wins
/// (`args_override_self`). Returns the expanded command line and, when a scene file was used,
/// its path and the flags it contributed (so that a flag it got wrong is reported against the
/// file).
fn expand_scene_file(args: Vec<String>) -> Result<(Vec<String>, SceneFlags), Fail> {
    let Some(pos) = args
        .iter()
        .position(|a| a == "--scene" || a.starts_with("--scene="))
    else {
        return Ok((args, None));
    };
    let path = match args[pos].strip_prefix("--scene=") {
        Some(p) => p.to_string(),
        None => args
            .get(pos + 1)
            .cloned()
            .ok_or_else(|| Fail::Usage("--scene needs a FILE".into()))?,
    };
    let flags = scene_args::scene_file_flags(std::path::Path::new(&path))?;
    let sub = args
        .iter()
        .position(|a| ["render", "compare", "view"].contains(&a.as_str()))
        .ok_or_else(|| Fail::Usage("--scene is a flag of render, compare and view".into()))?;
    let mut out = args[..=sub].to_vec();
    out.extend(flags.iter().cloned());
    out.extend_from_slice(&args[sub + 1..]);
    Ok((out, Some((path, flags))))
}

/// A usage error caused by a scene file's key: one line naming the file, else `None`.
fn scene_file_usage_error(e: &clap::Error, scene: &SceneFlags) -> Option<String> {
    let (path, flags) = scene.as_ref()?;
    let text = e.to_string();
    let first = text.lines().next()?.trim_start_matches("error: ");
    flags
        .iter()
        .map(|f| f.split('=').next().unwrap_or(f))
        .find(|name| first.contains(&format!("'{name}")))
        .map(|_| format!("{path}: {first}"))
}

fn main() {
    exit::install_panic_hook();
    let (args, scene) = match expand_scene_file(std::env::args().collect()) {
        Ok(a) => a,
        Err(f) => {
            eprintln!("mipfit: {f}");
            std::process::exit(f.code());
        }
    };
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() {
                exit::USAGE
            } else {
                exit::OK
            };
            if let Some(line) = scene_file_usage_error(&e, &scene) {
                eprintln!("mipfit: {line}");
                std::process::exit(code);
            }
            let _ = e.print();
            std::process::exit(code);
        }
    };
    match run(cli) {
        Ok(()) => {}
        Err(Fail::BrokenPipe) => std::process::exit(exit::OK),
        Err(f) => {
            eprintln!("mipfit: {f}");
            std::process::exit(f.code());
        }
    }
}
