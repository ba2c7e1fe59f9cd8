//! GPU renderer benchmark (not a test): milliseconds per pass and per frame of every mode at
//! 1920×1080 on the bunny with the demo material (`mipfit demo`: 256² vertical stripes, period
//! 16 texels, ±30°, p = 128, fitted with the default options), on whatever adapter is present.
//! Prints a markdown table.
//!
//! Run: `cargo build --workspace --release --examples && target/release/examples/gpu_bench
//! [--frames N] [--spp N] [--size WxH]`. Each mode renders one warm-up frame (pipeline and
//! shader-cache warm-up, uploads), then N frames (default 5); the table gives the median of
//! each pass (GPU timestamps when the adapter has them) and of the whole `render` call (wall
//! clock: CPU work, submission, GPU, read-back of the image), and texels shaded per covered
//! pixel (the cost of texture-space lighting relative to the screen). `--cpu` adds one frame of
//! the CPU renderer per mode, for scale.

use mipfit_core::distant::DEFAULT_TOLERANCE;
use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::Named;
use mipfit_core::{build_chain, FitOptions};
use mipfit_gpu::GpuRenderer;
use mipfit_mesh::builtin_mesh;
use mipfit_render::camera::Camera;
use mipfit_render::level::LevelRule;
use mipfit_render::render::{Material, Mode, RenderOptions, Scene};
use mipfit_render::shading::{Light, Surface, DEFAULT_KD, DEFAULT_KS};
use mipfit_render::texture::Filter;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn main() {
    let mut frames = 5usize;
    let mut cpu = false;
    let mut spp = 16u32;
    let (mut width, mut height) = (1920u32, 1080u32);
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < args.len() {
        let value = args.get(i + 1).cloned().unwrap_or_default();
        if args[i] == "--cpu" {
            cpu = true;
            i += 1;
            continue;
        }
        match args[i].as_str() {
            "--frames" => frames = value.parse().expect("--frames N"),
            "--spp" => spp = value.parse().expect("--spp N"),
            "--size" => {
                let (w, h) = value.split_once('x').expect("--size WxH");
                width = w.parse().expect("width");
                height = h.parse().expect("height");
            }
            other => panic!("unknown argument {other} (--frames N, --spp N, --size WxH, --cpu)"),
        }
        i += 2;
    }
    let mut gpu = match GpuRenderer::new() {
        Ok(g) => g,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let t = Instant::now();
    let map = lobe_map(
        &Pattern::Stripes {
            period: 16.0,
            tilt_deg: 30.0,
        },
        256,
        256,
        128.0,
        1.0,
    );
    let (chain, _) = build_chain(&map, &FitOptions::default(), &|_| {});
    let material = Material::new(&chain, DEFAULT_TOLERANCE);
    eprintln!("material fitted in {:.1} s", t.elapsed().as_secs_f64());
    let mesh = builtin_mesh("bunny").expect("the built-in bunny");
    let (centre, radius) = mesh.bounding_sphere();
    let scene = Scene::new(
        mesh,
        material,
        vec![Light {
            direction: glam::Vec3::new(0.3, 0.4, 1.0).normalize(),
            intensity: 1.0,
        }],
        Surface {
            kd: DEFAULT_KD,
            ks: DEFAULT_KS,
            ..Surface::default()
        },
    );
    let cam = Camera::framing(centre, radius, 3.0, width, height);
    println!(
        "GPU renderer, {width}×{height}, bunny ({} triangles), demo stripes 256², {frames} frames after one warm-up; adapter: {}; pass times from {}",
        scene.mesh.triangles.len(),
        gpu.adapter_info(),
        if gpu.has_timestamps() { "GPU timestamps" } else { "CPU submit+wait" }
    );
    println!();
    println!("| mode | m | lit level | passes (median ms) | frame ms (median, wall) | texels shaded | texels / covered pixel | CPU renderer ms (1 frame, --cpu) |");
    println!("|---|---|---|---|---|---|---|---|");
    let cases = [
        (Mode::Reference, Filter::Trilinear),
        (Mode::ScreenLinear, Filter::Trilinear),
        (Mode::ScreenFitted, Filter::Trilinear),
        (Mode::ScreenFitted, Filter::Anisotropic(16)),
        (Mode::Tsl, Filter::Trilinear),
        (Mode::Tsl, Filter::Anisotropic(16)),
        (Mode::TslFull, Filter::Trilinear),
    ];
    let cases = cases
        .into_iter()
        .map(|(m, f)| (m, f, LevelRule::Bound))
        .chain([(Mode::Tsl, Filter::Trilinear, LevelRule::Feedback)]);
    for (mode, filter, level_rule) in cases {
        let opts = RenderOptions {
            mode,
            spp,
            filter,
            level_rule,
            ..RenderOptions::default()
        };
        let warm = gpu.render(&scene, &cam, &opts).expect("render");
        let mut walls = Vec::new();
        let mut passes: Vec<(String, Vec<f64>)> = Vec::new();
        for _ in 0..frames {
            let t = Instant::now();
            let f = gpu.render(&scene, &cam, &opts).expect("render");
            walls.push(t.elapsed().as_secs_f64() * 1e3);
            assert_eq!(f.stats.level_m, warm.stats.level_m);
            for (k, (name, ms)) in gpu.last_pass_times().into_iter().enumerate() {
                if passes.len() <= k {
                    passes.push((name, Vec::new()));
                }
                passes[k].1.push(ms);
            }
        }
        let s = &warm.stats;
        let mut label = match (mode, filter) {
            (Mode::Reference, _) => format!("reference (spp {spp})"),
            (m, Filter::Anisotropic(n)) => format!("{} aniso {n}", m.name()),
            (m, _) => m.name().to_string(),
        };
        if level_rule == LevelRule::Feedback {
            label.push_str(", feedback rule");
        }
        let passes: Vec<String> = passes
            .into_iter()
            .map(|(n, v)| format!("{n} {:.2}", median(v)))
            .collect();
        let per_pixel = if s.pixels_covered > 0 {
            s.texels_shaded as f64 / s.pixels_covered as f64
        } else {
            0.0
        };
        let cpu_ms = if cpu {
            let t = Instant::now();
            mipfit_render::render::render(&scene, &cam, &opts).expect("CPU render");
            format!("{:.0}", t.elapsed().as_secs_f64() * 1e3)
        } else {
            "–".to_string()
        };
        println!(
            "| {label}{} | {} | {} | {} | {:.1} | {} | {:.3} | {cpu_ms} |",
            if s.shaded_as != s.mode {
                format!(" (as {})", s.shaded_as)
            } else {
                String::new()
            },
            s.level_m,
            s.lit_level.map_or("–".to_string(), |l| l.to_string()),
            passes.join(", "),
            median(walls),
            s.texels_shaded,
            per_pixel
        );
    }
}
