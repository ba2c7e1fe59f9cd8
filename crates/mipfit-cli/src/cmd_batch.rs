//! `mipfit batch MANIFEST|DIR -o OUT`: many fits, each cached under the hash of what it reads
//! (`mipfit_jobs::batch`, where the cache and its guarantees are described).

use crate::exit::Fail;
use crate::output::print;
use crate::progress::{job_bar, note};
use crate::Context;
use clap::Args;
use mipfit_jobs::batch::{self, BatchOptions};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BatchArgs {
    /// A JSON manifest, `{"defaults": {OPTIONS}, "jobs": [{"normal": "rock_n.png", "name":
    /// "rock", OPTIONS}, {"gltf": "scene.gltf", "lobe": "aniso", "max_size": 1024,
    /// "no_fallback": false}, …]}` (a glTF job writes NAME.glb as `mipfit gltf` does; paths relative to it; OPTIONS are `mipfit fit`'s flags with `_`:
    /// brdf, lobe, objective, error, roughness, power, roughness_map, gloss_map, power_map,
    /// power_scale, map_channel, normal_y, fix_invalid, ks; and image, default false: the image
    /// measure's figures in the report, at about 20 times a fit's cost), or a folder: every image named
    /// like a normal map (`normal`, `_nor`, `_n`), with a roughness map beside it if one is named
    /// alike.
    pub input: PathBuf,
    /// Output folder: `NAME.ktx2` per job (with its companions) and `batch-report.json`.
    #[arg(short, long, value_name = "DIR")]
    pub out: PathBuf,
    /// Jobs run at once (each fit is parallel itself).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub jobs: usize,
    /// Cache folder (default `OUT/.mipfit-cache`); may be shared by runs and machines.
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// With a folder: every job's options as a JSON object of the manifest's keys, e.g.
    /// '{"brdf": "ggx", "roughness": 0.4}'.
    #[arg(long, value_name = "JSON")]
    pub options: Option<String>,
    /// Run the jobs on a Dask scheduler (`tcp://HOST:PORT`, or `local` for a LocalCluster of
    /// worker processes on 127.0.0.1), one task per job, through the
    /// Python package (`mipfit.batch(..., client=...)`) in `$MIPFIT_PYTHON` (default
    /// `python3`), which needs `mipfit` and `dask.distributed`. The cache must be a folder every
    /// worker sees.
    #[arg(long, value_name = "ADDRESS", conflicts_with = "jobs")]
    pub scheduler: Option<String>,
}

/// The farm's driver, run by `$MIPFIT_PYTHON`: the jobs on the scheduler, the report written
/// by the package as for a local run.
const FARM_DRIVER: &str = r#"
import json, sys
try:
    import mipfit, distributed
except ImportError as e:
    sys.stderr.write(f"--scheduler needs the mipfit Python package and dask.distributed: {e}\n")
    sys.exit(2)
source, out, cache, options, address = sys.argv[1:6]
options = json.loads(options) if options else None
if address == "local":
    mipfit.batch(source, out, cache=cache, options=options, client="local")
else:
    with distributed.Client(address) as client:
        mipfit.batch(source, out, cache=cache, options=options, client=client)
"#;

pub fn run(a: &BatchArgs, ctx: &Context) -> Result<(), Fail> {
    if a.jobs == 0 {
        return Err(Fail::Usage("--jobs must be at least 1".into()));
    }
    let t = Instant::now();
    let jobs = if a.input.is_dir() {
        let options = match &a.options {
            None => serde_json::Map::new(),
            Some(s) => match serde_json::from_str::<serde_json::Value>(s) {
                Ok(serde_json::Value::Object(o)) => o,
                _ => {
                    return Err(Fail::Usage(format!(
                        "--options: a JSON object was expected, got {s:?}"
                    )))
                }
            },
        };
        batch::scan_folder(&a.input, &options)?
    } else {
        if a.options.is_some() {
            return Err(Fail::Usage(
                "--options applies to a folder; a manifest sets its own \"defaults\"".into(),
            ));
        }
        batch::parse_manifest(&a.input)?
    };
    let opts = BatchOptions {
        out: a.out.clone(),
        cache: a
            .cache
            .clone()
            .unwrap_or_else(|| batch::default_cache(&a.out)),
        jobs: a.jobs,
        max_memory: ctx.max_memory,
    };
    if let Some(address) = &a.scheduler {
        return run_on_scheduler(a, address, &opts, jobs.len(), t);
    }
    let pb = job_bar(jobs.len() as u64, ctx.quiet);
    let quiet = ctx.quiet;
    let outcomes = batch::run(&jobs, &opts, &|_| {}, &|o| {
        pb.inc(1);
        if let Some(e) = &o.error {
            pb.suspend(|| eprintln!("mipfit: {e}"));
        } else if !quiet {
            let how = if o.cache_hit { "cached" } else { "fitted" };
            pb.suspend(|| eprintln!("mipfit: {} ({how})", o.name));
        }
    })?;
    pb.finish_and_clear();
    let seconds = t.elapsed().as_secs_f64();
    let (report_path, _) = batch::write_report(&a.out, &batch::report_json(&outcomes, seconds))?;
    let line = batch::summary_line(&outcomes, seconds);
    print(&format!("{line}\n"))?;
    note(quiet, &format!("wrote {}", report_path.display()));
    let failed = outcomes.iter().filter(|o| o.error.is_some()).count();
    if failed > 0 {
        return Err(Fail::JobsFailed(format!(
            "batch: {failed} of {} jobs failed (errors in {})",
            outcomes.len(),
            report_path.display()
        )));
    }
    Ok(())
}

/// `--scheduler`: the farm's driver in Python, then the summary from its report.
fn run_on_scheduler(
    a: &BatchArgs,
    address: &str,
    opts: &BatchOptions,
    n: usize,
    t: Instant,
) -> Result<(), Fail> {
    if !(address == "local" || address.starts_with("tcp://") || address.starts_with("tls://")) {
        return Err(Fail::Usage(format!(
            "--scheduler {address:?}: a Dask address such as tcp://HOST:8786, or local, was expected"
        )));
    }
    let python = std::env::var("MIPFIT_PYTHON").unwrap_or_else(|_| "python3".into());
    let status = std::process::Command::new(&python)
        .arg("-c")
        .arg(FARM_DRIVER)
        .arg(&a.input)
        .arg(&opts.out)
        .arg(&opts.cache)
        .arg(a.options.as_deref().unwrap_or(""))
        .arg(address)
        .status()
        .map_err(|e| Fail::Io(format!("--scheduler: cannot run {python}: {e}")))?;
    if !status.success() {
        return Err(Fail::Io(format!(
            "--scheduler: the farm's driver ({python}) failed ({status})"
        )));
    }
    let report_path = a.out.join(batch::REPORT);
    let report: serde_json::Value = std::fs::read(&report_path)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .ok_or_else(|| {
            Fail::Io(format!(
                "{}: no report from the farm",
                report_path.display()
            ))
        })?;
    let s = &report["summary"];
    let num = |k: &str| s[k].as_u64().unwrap_or(0);
    print(&format!(
        "{n} jobs: {} succeeded ({} from the cache), {} failed, in {:.2} s\n",
        num("succeeded"),
        num("cache_hits"),
        num("failed"),
        t.elapsed().as_secs_f64()
    ))?;
    if num("failed") > 0 {
        return Err(Fail::JobsFailed(format!(
            "batch: {} of {n} jobs failed (errors in {})",
            num("failed"),
            report_path.display()
        )));
    }
    Ok(())
}
