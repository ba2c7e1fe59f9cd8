//! `mipfit compare`: every mode along a camera path (dolly from near to far, sub-pixel pan),
//! scored against the reference, written as a side-by-side image, an animated GIF, a metrics
//! JSON and a self-contained HTML report.

use crate::args::OutputArgs;
use crate::exit::Fail;
use crate::output::print;
use crate::progress::{frame_bar, note};
use crate::scene_args::SceneArgs;
use crate::Context;
use clap::Args;
use mipfit_core::Named;
use mipfit_render::level::LevelRule;
use mipfit_render::render::{render, Mode, RenderOptions, Scene};
use mipfit_render::setup::{MaterialSource, MeshSource, SceneSetup, View};
use mipfit_report::compare::{
    dolly, run_comparison, write_comparison, CameraPath, Comparison, Variant,
};
use std::path::Path;

#[derive(Args, Debug)]
#[command(mut_arg("output", |a| a.help("Output directory (created): side-by-side.png, sequence.gif or .apng, metrics.json, report.html").value_name("DIR")))]
pub struct CompareArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Nearest stop of the dolly (radii); with --stops 1 the path is --distance alone.
    #[arg(long, value_name = "D", default_value_t = 2.0)]
    pub near: f32,
    /// Farthest stop of the dolly (radii).
    #[arg(long, value_name = "D", default_value_t = 24.0)]
    pub far: f32,
    /// Number of stops, geometrically spaced from --near to --far.
    #[arg(long, value_name = "N", default_value_t = 6)]
    pub stops: u32,
    /// Frames per stop (≥ 2 to measure shimmer).
    #[arg(long, value_name = "N", default_value_t = 6)]
    pub frames: u32,
    /// Image shift between frames, pixels.
    #[arg(long, value_name = "DX,DY", default_value = "0.25,0.125", value_parser = crate::scene_args::parse_vec2, allow_negative_numbers = true)]
    pub pan_step: [f32; 2],
    /// Also run tsl with the feedback level rule (beside the patent's bound).
    #[arg(long)]
    pub with_feedback: bool,
    #[command(flatten)]
    pub out: OutputArgs,
    /// Write the sequence as APNG (exact 8-bit frames) instead of GIF.
    #[arg(long)]
    pub apng: bool,
}

/// The variants of a comparison: every mode with the scene's options, the reference first.
pub fn variants(base: &RenderOptions, with_feedback: bool) -> Vec<Variant> {
    let mut v: Vec<Variant> = Mode::ALL.iter().map(|&m| Variant::of(m, base)).collect();
    if with_feedback {
        v.push(Variant {
            label: "tsl-feedback".into(),
            options: RenderOptions {
                mode: Mode::Tsl,
                level_rule: LevelRule::Feedback,
                ..*base
            },
            scene: 0,
        });
    }
    v
}

/// Runs a comparison with a progress bar, on the CPU renderer or (`gpu`) the GPU renderer;
/// each variant renders its scene of `scenes` ([`Variant::scene`]).
pub fn compare_with_progress(
    scenes: &[&Scene],
    variants: &[Variant],
    path: &CameraPath,
    size: (u32, u32),
    gpu: bool,
    quiet: bool,
) -> Result<Comparison, Fail> {
    let total = (path.distances.len() * variants.len()) as u64 * path.frames as u64;
    let pb = frame_bar(total, "compare", quiet);
    let progress = |done, _| pb.set_position(done);
    let c = if gpu {
        let mut g = mipfit_gpu::GpuRenderer::new()?;
        note(quiet, &format!("compare: on {}", g.adapter_info()));
        let mut on_gpu =
            |s: &Scene, cam: &mipfit_render::camera::Camera, o: &RenderOptions| g.render(s, cam, o);
        run_comparison(scenes, variants, path, size, &mut on_gpu, &progress)?
    } else {
        let mut cpu =
            |s: &Scene, cam: &mipfit_render::camera::Camera, o: &RenderOptions| render(s, cam, o);
        run_comparison(scenes, variants, path, size, &mut cpu, &progress).map_err(Fail::from)?
    };
    pb.finish_and_clear();
    Ok(c)
}

/// The mesh's name as the reports show it.
fn mesh_name(setup: &SceneSetup) -> String {
    match &setup.mesh {
        MeshSource::Builtin(n) => n.clone(),
        MeshSource::File { path, .. } => path.display().to_string(),
    }
}

/// The material's file as the reports show it.
fn material_name(setup: &SceneSetup) -> Option<String> {
    match &setup.material {
        MaterialSource::Chain(p) => Some(p.display().to_string()),
        MaterialSource::Fit(n) => Some(n.path.display().to_string()),
        MaterialSource::MeshTexture { .. } => None,
    }
}

/// A JSON description of the scene for the metrics file.
pub fn describe(
    setup: &SceneSetup,
    view: &View,
    opts: &RenderOptions,
    scene: &Scene,
) -> serde_json::Value {
    let (w, h) = scene.material.size();
    serde_json::json!({
        "mesh": mesh_name(setup),
        "triangles": scene.mesh.triangles.len(),
        "material": material_name(setup),
        "brdf": scene.material.brdf.name(),
        "texture": [w, h],
        "levels": scene.material.level_count(),
        "distant_level": {
            "level": scene.material.distant.level,
            "tolerance": scene.material.distant.tolerance,
            "aliasing": scene.material.distant.aliasing,
        },
        "size": [view.size.0, view.size.1],
        "fov_deg": view.fov_y_deg,
        "lights": scene.lights.iter().map(|l| serde_json::json!({"direction": l.direction.to_array(), "intensity": l.intensity})).collect::<Vec<_>>(),
        "kd": scene.surface.kd,
        // A glTF material's base colour and metallic: per-texel kd (unless --kd) and F0.
        "appearance": scene.material.appearance.as_ref().map(|a| {
            if a.kd_from_base { "base colour and metallic" } else { "metallic (kd given)" }
        }),
        "specular": scene.surface.ks,
        "spp": opts.spp,
        "aniso": opts.filter.max_aniso(),
        "level_rule": opts.level_rule.name(),
    })
}

/// The comparison's table as text (stdout).
pub fn summary_table(c: &Comparison) -> String {
    let mut s = format!(
        "{:>8}  {:<14} {:<14} {:>3} {:>4} {:>9} {:>8} {:>9} {:>11} {:>12}\n",
        "distance",
        "renderer",
        "shaded as",
        "m",
        "D",
        "RMSE",
        "FLIP",
        "shimmer",
        "RMSE/truth",
        "texels/pixel"
    );
    for stop in &c.results {
        for r in stop {
            s.push_str(&format!(
                "{:>8.2}  {:<14} {:<14} {:>3} {:>4} {:>9.5} {:>8.4} {:>9.5} {:>11.5} {:>12.2}\n",
                r.distance,
                r.label,
                r.shaded_as,
                r.level_m,
                r.distant_level,
                r.rmse,
                r.flip,
                r.shimmer,
                r.truth_rmse,
                r.texels_per_pixel
            ));
        }
    }
    s
}

fn check_path(a: &CompareArgs) -> Result<CameraPath, Fail> {
    if a.frames == 0 || a.frames > 240 {
        return Err(Fail::Usage(format!(
            "--frames must be in 1..=240 (got {})",
            a.frames
        )));
    }
    if a.stops == 0 || a.stops > 64 {
        return Err(Fail::Usage(format!(
            "--stops must be in 1..=64 (got {})",
            a.stops
        )));
    }
    let distances = if a.stops == 1 {
        vec![a.scene.distance]
    } else {
        if !(a.near.is_finite() && a.far.is_finite() && a.near > 1.0 && a.far >= a.near) {
            return Err(Fail::Usage(format!(
                "--near and --far must satisfy 1 < near ≤ far (got {} and {})",
                a.near, a.far
            )));
        }
        dolly(a.near, a.far, a.stops)
    };
    Ok(CameraPath {
        distances,
        frames: a.frames,
        pan_step: a.pan_step,
        pan: a.scene.pan,
        orbit: a.scene.orbit,
        fov_y_deg: a.scene.fov,
    })
}

pub fn run(a: &CompareArgs, ctx: &Context) -> Result<(), Fail> {
    let quiet = ctx.quiet;
    a.scene.check()?;
    let path = check_path(a)?;
    let output = a.out.path();
    for input in a.scene.input_paths() {
        if same_dir_file(output, &input) {
            return Err(Fail::Invalid(format!(
                "{}: output directory is an input",
                output.display()
            )));
        }
    }
    let scene = a.scene.load_scene(ctx)?.scene;
    let base = a.scene.options(Mode::Tsl);
    let vars = variants(&base, a.with_feedback);
    let c = compare_with_progress(&[&scene], &vars, &path, a.scene.size, a.scene.gpu, quiet)?;
    let setup = a.scene.setup()?;
    let view = a.scene.view(a.scene.distance);
    let description = describe(&setup, &view, &base, &scene);
    let files = write_comparison(
        output,
        &c,
        "mipfit compare",
        intro(&setup, &view, &base, &scene),
        &description,
        if a.apng {
            mipfit_report::compare::Animation::Apng
        } else {
            mipfit_report::compare::Animation::Gif
        },
        a.out.force,
    )?;
    if a.out.json() {
        let json = mipfit_report::compare::metrics_json(&c, &description);
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&json).unwrap_or_default()
        ))?;
    } else {
        print(&summary_table(&c))?;
    }
    note(
        quiet,
        &format!(
            "compare: wrote {}",
            files
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    );
    Ok(())
}

fn same_dir_file(dir: &Path, input: &Path) -> bool {
    dir.canonicalize()
        .ok()
        .is_some_and(|d| input.canonicalize().ok().is_some_and(|i| i == d))
}

/// The report's introduction.
pub fn intro(setup: &SceneSetup, view: &View, opts: &RenderOptions, scene: &Scene) -> Vec<String> {
    let (w, h) = scene.material.size();
    let aniso = opts.filter.max_aniso();
    vec![
        format!(
            "Mesh {} ({} triangles), material {} ({}x{}, {} levels of {} lobes), image {}x{}, {} sub-samples per reference pixel, {}.",
            mesh_name(setup),
            scene.mesh.triangles.len(),
            material_name(setup).unwrap_or_else(|| "(built in)".to_string()),
            w,
            h,
            scene.material.level_count(),
            scene.material.brdf.name(),
            view.size.0,
            view.size.1,
            opts.spp,
            if aniso > 1 { format!("anisotropic filtering ×{aniso}") } else { "trilinear filtering".into() }
        ),
        format!(
            "Distant level D = {} (tolerance {}; aliasing per level: {}). Past D, tsl shades directly with the fitted chain (screen-fitted).",
            scene.material.distant.level,
            scene.material.distant.tolerance,
            scene.material.distant.aliasing.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join(", ")
        ),
    ]
}
