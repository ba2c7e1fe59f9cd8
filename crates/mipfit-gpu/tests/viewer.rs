//! The viewer under Xvfb: a few frames of the sphere, the last one written as PNG, which must
//! not be blank (some pixels differ from the background).
//!
//! Skips with a SKIP line without a GPU adapter or without Xvfb, unless
//! `MIPFIT_REQUIRE_GPU=1`.

mod common;

use mipfit_gpu::{run_viewer, GpuError, GpuRenderer, ViewerOptions};
use mipfit_render::render::{Mode, RenderOptions};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Kills the Xvfb this test started when dropped.
struct Xvfb(Child);

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `Xvfb :N` on a free display number; `None` when Xvfb is not installed.
fn start_xvfb() -> Option<(Xvfb, u32)> {
    let n = (90..400).find(|n| {
        !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists()
            && !Path::new(&format!("/tmp/.X{n}-lock")).exists()
    })?;
    let child = Command::new("Xvfb")
        .args([
            format!(":{n}").as_str(),
            "-screen",
            "0",
            "640x480x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    let guard = Xvfb(child);
    let start = Instant::now();
    while !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() {
        if start.elapsed() > Duration::from_secs(15) {
            panic!("Xvfb :{n} did not start within 15 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Some((guard, n))
}

fn skip(why: &str) {
    assert!(!common::require_gpu(), "{why} and MIPFIT_REQUIRE_GPU=1");
    common::skip_line(why);
}

#[test]
fn viewer_writes_a_non_blank_screenshot_under_xvfb() {
    match GpuRenderer::new() {
        Ok(_) => {}
        Err(GpuError::NoAdapter) => return skip("no GPU adapter"),
        Err(e) => panic!("GpuRenderer::new: {e}"),
    }
    let Some((_xvfb, display)) = start_xvfb() else {
        return skip("no Xvfb");
    };
    // SAFETY of the environment: this test binary runs this one test.
    std::env::set_var("DISPLAY", format!(":{display}"));
    std::env::remove_var("WAYLAND_DISPLAY");
    let dir = common::failure_dir().with_file_name("gpu-test-artifacts");
    std::fs::create_dir_all(&dir).expect("create the artifact folder");
    let path = dir.join("viewer-screenshot.png");
    let _ = std::fs::remove_file(&path);
    let scene = common::scene("sphere");
    let opts = ViewerOptions {
        frames: Some(4),
        screenshot: Some(path.clone()),
        width: 160,
        height: 120,
        render: RenderOptions {
            mode: Mode::Tsl,
            ..ViewerOptions::default().render
        },
        ..ViewerOptions::default()
    };
    run_viewer(scene, opts).expect("the viewer runs");
    let img = image::open(&path)
        .expect("the screenshot decodes")
        .to_rgb8();
    assert_eq!((img.width(), img.height()), (160, 120));
    let background = *img.get_pixel(0, 0);
    let differing = img.pixels().filter(|p| **p != background).count();
    println!(
        "screenshot {}: {differing} of {} pixels differ from the background",
        path.display(),
        160 * 120
    );
    assert!(
        differing > 160 * 120 / 10,
        "the screenshot is (nearly) blank: {differing} pixels differ"
    );
}
