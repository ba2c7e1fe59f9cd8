//! `mipfit render`: one frame of one mode, as an 8-bit sRGB PNG or a linear EXR, with the
//! frame's level selection, distant level and cost (`--json`).

use crate::args::{named, OutputArgs};
use crate::exit::Fail;
use crate::output::print;
use crate::progress::note;
use crate::scene_args::SceneArgs;
use crate::Context;
use clap::Args;
use mipfit_core::Named;
use mipfit_io::IoError;
use mipfit_render::render::{render, Frame, Mode};
use mipfit_report::output::write_image;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(mut_arg("output", |a| a.help("Output image: .png (8-bit sRGB) or .exr (linear float)")))]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Rendering mode.
    #[arg(long, value_parser = named::<Mode>(), default_value = "tsl")]
    pub mode: Mode,
    #[command(flatten)]
    pub out: OutputArgs,
}

/// Checks that an output path has a supported image extension.
pub fn check_image_output(out: &std::path::Path) -> Result<(), Fail> {
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("png") | Some("exr") => Ok(()),
        _ => Err(Fail::Usage(format!(
            "{}: output must be a .png or .exr file",
            out.display()
        ))),
    }
}

pub fn run(a: &RenderArgs, ctx: &Context) -> Result<(), Fail> {
    let quiet = ctx.quiet;
    a.scene.check()?;
    let output = a.out.path();
    check_image_output(output)?;
    let inputs = a.scene.input_paths();
    let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    mipfit_io::check_not_same_file(output, &inputs)?;
    if output.exists() && !a.out.force {
        return Err(IoError::OutputExists {
            path: output.to_path_buf(),
        }
        .into());
    }
    let scene = a.scene.load_scene(ctx)?.scene;
    let cam = a.scene.view(a.scene.distance).camera(&scene);
    let opts = a.scene.options(a.mode);
    note(
        quiet,
        &format!("render: {} {}x{}…", opts.mode.name(), cam.width, cam.height),
    );
    let frame = if a.scene.gpu {
        let mut gpu = mipfit_gpu::GpuRenderer::new()?;
        note(quiet, &format!("render: on {}", gpu.adapter_info()));
        gpu.render(&scene, &cam, &opts)?
    } else {
        render(&scene, &cam, &opts)?
    };
    write_image(output, &frame.image, a.out.force)?;
    if a.out.json() {
        print(&format!("{}\n", frame_json(&frame, output)))?;
    } else {
        note(quiet, &summary(&frame, output));
    }
    Ok(())
}

/// The frame's statistics and output path as JSON.
pub fn frame_json(frame: &Frame, output: &std::path::Path) -> serde_json::Value {
    let mut v = serde_json::to_value(&frame.stats).unwrap_or_default();
    if let Some(o) = v.as_object_mut() {
        o.insert("output".into(), output.display().to_string().into());
        o.insert("width".into(), frame.image.width.into());
        o.insert("height".into(), frame.image.height.into());
    }
    v
}

/// A one-line human summary.
pub fn summary(frame: &Frame, output: &std::path::Path) -> String {
    let s = &frame.stats;
    format!(
        "render: wrote {} ({}; m = {}, D = {}, {} texels shaded, {} pixels covered, {:.3} s)",
        output.display(),
        s.shaded_as,
        s.level_m,
        s.distant_level,
        s.texels_shaded,
        s.pixels_covered,
        s.seconds
    )
}
