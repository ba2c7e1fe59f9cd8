//! `mipfit render`: one frame of one mode, as an 8-bit sRGB PNG or a linear EXR, with the
//! frame's level selection, distant level and cost (`--json`).

use crate::exit::Fail;
use crate::output::print;
use crate::progress::note;
use crate::scene_args::{ModeArg, SceneArgs};
use clap::Args;
use mipfit_core::Named;
use mipfit_render::render::{render, Frame};
use mipfit_report::output::write_image;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Rendering mode.
    #[arg(long, value_enum, default_value_t = ModeArg::Tsl)]
    pub mode: ModeArg,
    /// Output image: .png (8-bit sRGB) or .exr (linear float).
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    /// Overwrite the output.
    #[arg(long)]
    pub force: bool,
    /// Print the frame's statistics as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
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

pub fn run(a: &RenderArgs, quiet: bool) -> Result<(), Fail> {
    a.scene.check()?;
    check_image_output(&a.output)?;
    mipfit_io::check_not_same_file(&a.output, &a.scene.input_paths())?;
    if a.output.exists() && !a.force {
        return Err(Fail::Invalid(format!(
            "{}: output exists (use --force to overwrite)",
            a.output.display()
        )));
    }
    let scene = a.scene.load_scene(quiet)?;
    let cam = a.scene.camera(&scene, a.scene.distance);
    let opts = a.scene.options(a.mode.into());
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
    write_image(&a.output, &frame.image, a.force)?;
    if a.json {
        print(&format!("{}\n", frame_json(&frame, &a.output)))?;
    } else {
        note(quiet, &summary(&frame, &a.output));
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
