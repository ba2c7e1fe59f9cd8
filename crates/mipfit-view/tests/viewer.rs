//! The viewer under Xvfb: a few frames of the sphere in `tsl`, the last one written as PNG
//! (`--screenshot`), compared with the CPU renderer's frame of the same scene, camera
//! ([`mipfit_view::orbit_camera`] at the start position) and options: mean FLIP within a stated
//! threshold, writing `-actual`, `-expected` and `-difference` PNGs to
//! `target/gpu-test-failures/` when above it (as `mipfit-gpu-tests`' `gpu_vs_cpu.rs`). The same
//! screenshot against a CPU frame of a perturbed scene (the light moved) must exceed the
//! threshold: the comparison can fail.
//!
//! Skips with a SKIP line without a GPU adapter or without Xvfb, unless
//! `MIPFIT_REQUIRE_GPU=1`.

use mipfit_gpu::{GpuError, GpuRenderer};
use mipfit_gpu_tests::{compare, failure_dir, scene, skip};
use mipfit_render::image::from_srgb8;
use mipfit_render::render::{render, Mode, RenderOptions};
use mipfit_view::{orbit_camera, run_viewer, ViewerOptions};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Mean FLIP allowed between the screenshot and the CPU frame: about 4× the 0.0011 measured on
/// lavapipe (Mesa 22.3.6), the threshold of `sphere-tsl` in `gpu_vs_cpu.rs` (measured 0.0012
/// there; the PNG's 8-bit rounding adds nothing measurable).
const THRESHOLD: f64 = 0.005;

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

#[test]
fn viewer_screenshot_matches_the_cpu_render_under_xvfb() {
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
    let dir = failure_dir().with_file_name("gpu-test-artifacts");
    std::fs::create_dir_all(&dir).expect("create the artifact folder");
    let path = dir.join("viewer-screenshot.png");
    let _ = std::fs::remove_file(&path);
    let (width, height) = (160, 120);
    let opts = ViewerOptions {
        frames: Some(4),
        screenshot: Some(path.clone()),
        width,
        height,
        render: RenderOptions {
            mode: Mode::Tsl,
            ..ViewerOptions::default().render
        },
        ..ViewerOptions::default()
    };
    let (distance, render_opts) = (opts.distance, opts.render);
    run_viewer(scene("sphere"), opts).expect("the viewer runs");
    let png = image::open(&path)
        .expect("the screenshot decodes")
        .to_rgb8();
    assert_eq!((png.width(), png.height()), (width, height));
    let shot = from_srgb8(width, height, png.as_raw());

    // The CPU renderer's frame of the same scene, camera and options.
    let expected_scene = scene("sphere");
    let cam = orbit_camera(&expected_scene, distance, 0.0, 0.0, width, height);
    let cpu = render(&expected_scene, &cam, &render_opts).expect("CPU render");
    let flip = compare("viewer-screenshot", &cpu.image, &shot, THRESHOLD)
        .unwrap_or_else(|e| panic!("{e} (screenshot {})", path.display()));
    println!(
        "viewer screenshot against the CPU render: mean FLIP {flip:.4} (threshold {THRESHOLD})"
    );

    // The comparison can fail: the light moved on the CPU side only.
    let mut perturbed = scene("sphere");
    perturbed.lights[0].direction = glam::Vec3::new(-0.6, 0.2, 0.8).normalize();
    let other = render(&perturbed, &cam, &render_opts).expect("CPU render");
    let flip_perturbed = mipfit_report::metrics::flip(&other.image, &shot);
    println!("against a CPU render with the light moved: mean FLIP {flip_perturbed:.4}");
    assert!(
        flip_perturbed > THRESHOLD,
        "a perturbed scene passes the comparison (FLIP {flip_perturbed:.4} ≤ {THRESHOLD})"
    );
}
