//! `mipfit`: fit non-linearly optimized MIP chains (US 7,973,799 B2) and measure them.
//!
//! A thin binary over the library crates: one file per subcommand (`cmd_*.rs`); the flags
//! several subcommands share are defined once (`args.rs`, `material.rs`, `scene_args.rs`); the
//! exit codes and the error type are `mipfit_cli::exit`.

mod args;
mod cmd_batch;
mod cmd_compare;
mod cmd_demo;
mod cmd_eval;
mod cmd_export;
mod cmd_fit;
mod cmd_gltf;
mod cmd_info;
mod cmd_render;
mod cmd_view;
mod demo_floor;
mod demo_web;
mod material;
mod output;
mod progress;
mod scene_args;

use clap::{CommandFactory, Parser, Subcommand};
use mipfit_cli::exit::{self, Fail};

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
    /// Most memory one job may need, as bytes or with a unit (512M, 8G); inputs that would
    /// need more are refused before the work starts (default: 3/4 of physical memory).
    #[arg(long, global = true, value_name = "SIZE", value_parser = parse_bytes)]
    max_memory: Option<u64>,
    #[command(subcommand)]
    command: Command,
}

/// What every subcommand gets besides its own flags.
#[derive(Clone, Copy, Debug)]
pub struct Context {
    /// No progress bar or status lines (`--quiet`).
    pub quiet: bool,
    /// The memory budget of one job, bytes (`--max-memory`).
    pub max_memory: u64,
}

/// `SIZE` of `--max-memory`: bytes, or a number with `K`, `M`, `G` or `T` (powers of 1024;
/// an optional `iB`/`B` after the unit).
fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let t = t
        .strip_suffix("iB")
        .or_else(|| t.strip_suffix('B'))
        .unwrap_or(t);
    let (num, shift) = match t.chars().last().map(|c| c.to_ascii_uppercase()) {
        Some('K') => (&t[..t.len() - 1], 10),
        Some('M') => (&t[..t.len() - 1], 20),
        Some('G') => (&t[..t.len() - 1], 30),
        Some('T') => (&t[..t.len() - 1], 40),
        _ => (t, 0),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("expected a size such as 512M or 8G, got {s:?}"))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("the size must be > 0, got {s:?}"));
    }
    Ok((v * (1u64 << shift) as f64).min(u64::MAX as f64) as u64)
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Fit the MIP chain of a normal map and write it as KTX2.
    Fit(cmd_fit::FitArgs),
    /// Score a chain against the level-0 truth, beside linear, Toksvig and vMF.
    Eval(cmd_eval::EvalArgs),
    /// Write engine files (KTX2 RGBA8/UASTC, DDS BC5/BC7+BC4, PNG per level) from a chain, with its levels.
    Export(cmd_export::ExportArgs),
    /// Fit every normal-mapped material of a glTF (GGX) and write its textures as UASTC KTX2 (KHR_texture_basisu).
    Gltf(cmd_gltf::GltfArgs),
    /// Describe and validate a KTX2 chain.
    Info(cmd_info::InfoArgs),
    /// Render one frame: texture-space lighting, screen shading or the supersampled reference.
    Render(cmd_render::RenderArgs),
    /// Every mode along a camera path, scored against the reference: images, GIF, JSON, HTML.
    Compare(cmd_compare::CompareArgs),
    /// Open a window on a scene rendered on the GPU (orbit, zoom, switch modes).
    View(cmd_view::ViewArgs),
    /// Fit many normal maps (a JSON manifest or a folder), each cached by the hash of its inputs and options.
    Batch(cmd_batch::BatchArgs),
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
    let ctx = Context {
        quiet: cli.quiet,
        max_memory: mipfit_jobs::memory::budget(cli.max_memory),
    };
    match cli.command {
        Command::Fit(a) => cmd_fit::run(&a, &ctx),
        Command::Eval(a) => cmd_eval::run(&a, &ctx),
        Command::Export(a) => cmd_export::run(&a, &ctx),
        Command::Gltf(a) => cmd_gltf::run(&a, &ctx),
        Command::Info(a) => cmd_info::run(&a, &ctx),
        Command::Render(a) => cmd_render::run(&a, &ctx),
        Command::Compare(a) => cmd_compare::run(&a, &ctx),
        Command::View(a) => cmd_view::run(&a, &ctx),
        Command::Demo(a) => cmd_demo::run(&a, &ctx),
        Command::Batch(a) => cmd_batch::run(&a, &ctx),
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
    // The subcommands that take `--scene`, from the parser's own definition.
    let cli = Cli::command();
    let takers: Vec<&str> = cli
        .get_subcommands()
        .filter(|c| c.get_arguments().any(|a| a.get_id() == "scene"))
        .map(|c| c.get_name())
        .collect();
    let sub = args[..pos]
        .iter()
        .position(|a| takers.contains(&a.as_str()))
        .ok_or_else(|| Fail::Usage(format!("--scene is a flag of {}", takers.join(", "))))?;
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
