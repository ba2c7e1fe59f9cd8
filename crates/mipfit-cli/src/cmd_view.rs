//! `mipfit view`: a window on a scene, rendered on the GPU (`mipfit_view`) — orbit (drag), zoom (wheel), keys
//! 1–5 switch modes (reference, screen-linear, screen-fitted, tsl, tsl-full), A toggles
//! anisotropic filtering ×16; the title bar shows the mode, m, D and per-pass GPU times.

use crate::args::named;
use crate::exit::Fail;
use crate::progress::note;
use crate::scene_args::SceneArgs;
use crate::Context;
use clap::Args;
use mipfit_render::render::Mode;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ViewArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Initial mode.
    #[arg(long, value_parser = named::<Mode>(), default_value = "tsl")]
    pub mode: Mode,
    /// Close after this many frames (for scripts and tests).
    #[arg(long, value_name = "N")]
    pub frames: Option<u32>,
    /// Write the last frame as PNG when the window closes.
    #[arg(long, value_name = "FILE")]
    pub screenshot: Option<PathBuf>,
}

pub fn run(a: &ViewArgs, ctx: &Context) -> Result<(), Fail> {
    let quiet = ctx.quiet;
    a.scene.check()?;
    if let Some(p) = &a.screenshot {
        crate::cmd_render::check_image_output(p)?;
    }
    let scene = a.scene.load_scene(ctx)?.scene;
    let opts = mipfit_view::ViewerOptions {
        frames: a.frames,
        screenshot: a.screenshot.clone(),
        width: a.scene.size.0,
        height: a.scene.size.1,
        distance: a.scene.distance,
        render: a.scene.options(a.mode),
    };
    note(
        quiet,
        "view: drag to orbit, wheel to zoom, 1–5 modes, A anisotropic ×16, Esc to close",
    );
    mipfit_view::run_viewer(scene, opts).map_err(|e| match e {
        mipfit_view::ViewError::Gpu(e) => Fail::from(e),
        // The window system and the screenshot's file: the environment, exit 2.
        other => Fail::Io(format!("GPU: {other}")),
    })
}
