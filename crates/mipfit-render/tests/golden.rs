//! Golden images of the CPU renderer: a fixed set of small frames, every mode on the built-in
//! plane, sphere and torus, trilinear against anisotropic ×16, both level rules and the switch
//! past the distant level, each compared with a committed golden in `tests/golden/`.
//!
//! The GPU renderer is tested against the CPU renderer (`mipfit-gpu-tests/tests/gpu_vs_cpu.rs`), so
//! a change to a decision they share (level selection, the distant level, culling, the
//! reference pattern, the BRDF) moves both together and passes there. These goldens pin the
//! CPU side, so such a change shows up here, in review, as a rewritten golden.
//!
//! - **Material**: fitted in the test (default `FitOptions`) from a 64×64 procedural map of
//!   hemispherical bumps at power 64, so the goldens also pin the fitter's output as the
//!   renderer sees it. The `ggx-` frames fit the same map with [`Brdf::Ggx`] (a GGX chain,
//!   α = sqrt(2/66) ≈ 0.17 at level 0) and shade it with Cook–Torrance (SPEC §7) at `ks = 1`
//!   ([`GGX_KS`]) and the default `F0 = 0.04`; the others are Blinn-Phong (eq. 5).
//! - **Goldens**: `NAME.bin` (magic `MFGOLD1\0`, width and height as little-endian `u32`, then
//!   `width × height` little-endian `f32` radiances, row-major, then one coverage byte per
//!   pixel) and `NAME.json` (the frame statistics in [`STAT_KEYS`]). The images are grey
//!   (`render` writes `[v, v, v]`), so one channel is stored; the test checks the image is grey.
//! - **Bound**: radiance `max |Δ| ≤ 1e-5` absolute (radiances here are below 1), coverage and
//!   statistics exact. Not bit-exact because the fit and the shading go through libm's `exp`,
//!   `ln` and `pow`, whose last bit differs between glibc versions and between the FMA and
//!   non-FMA code paths glibc picks by CPU at run time; `1e-5` is about 100 ulps of 1.0 in f32
//!   and 400× below one 8-bit display step, so it hides no visible change.
//! - **Bless**: `MIPFIT_BLESS=1 cargo test -p mipfit-render --test golden` rewrites every
//!   golden and deletes files of frames no longer in [`FRAMES`]; review them in the diff.
//! - **On failure**: `NAME-actual.png`, `NAME-expected.png` and `NAME-difference.png` (sRGB;
//!   the difference is `|Δ|` scaled so the largest is white, coverage mismatches red) in
//!   `target/golden-failures/`, named in the panic message.

use mipfit_core::distant::DEFAULT_TOLERANCE;
use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::{build_chain, Brdf, FitOptions, Named};
use mipfit_mesh::builtin_mesh;
use mipfit_render::camera::Camera;
use mipfit_render::image::{to_srgb8, Image};
use mipfit_render::level::LevelRule;
use mipfit_render::render::{render, Frame, Material, Mode, RenderOptions, Scene};
use mipfit_render::shading::{Light, Surface, DEFAULT_KD, DEFAULT_KS};
use mipfit_render::texture::Filter;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Largest radiance difference accepted (module doc).
const MAX_ABS_DIFF: f32 = 1e-5;
const WIDTH: u32 = 48;
const HEIGHT: u32 = 40;
/// Sub-samples of `reference`.
const SPP: u32 = 16;
const MAGIC: &[u8; 8] = b"MFGOLD1\0";
/// Specular scale of the GGX frames: Cook–Torrance carries its own reflectance (`F`, with
/// `F0 = 0.04`), so the chain's `k ≈ 1` is used as it is; eq. 5's default `ks = 0.01` would
/// leave a GGX highlight at 1 % of its physical value.
const GGX_KS: f32 = 1.0;

/// The frame statistics compared exactly (every integer or name field of `FrameStats` that
/// `mipfit render --json` reports; the floats `lambda_min`, `lambda_read_min` and `seconds`
/// are not compared).
const STAT_KEYS: &[&str] = &[
    "mode",
    "shaded_as",
    "level_rule",
    "level_m",
    "level_bound",
    "lit_level",
    "distant_level",
    "texels_shaded",
    "gutter_texels",
    "overlapping_texels",
    "pixels_covered",
    "screen_shades",
    "finest_level_read",
];

/// One golden frame: mesh, camera (distance in bounding-sphere radii, orbit `[yaw, pitch]`
/// in degrees) and options.
struct Golden {
    name: &'static str,
    mesh: &'static str,
    distance: f32,
    orbit: [f32; 2],
    mode: Mode,
    aniso: u32,
    rule: LevelRule,
    brdf: Brdf,
}

/// Per mesh, the camera of its "every mode" frames.
const MESH_VIEWS: [(&str, f32, [f32; 2]); 3] = [
    ("plane", 3.5, [10.0, 20.0]),
    ("sphere", 3.0, [30.0, 15.0]),
    ("torus", 3.5, [0.0, 40.0]),
];

const fn frame(
    name: &'static str,
    mesh: &'static str,
    distance: f32,
    orbit: [f32; 2],
    mode: Mode,
    aniso: u32,
    rule: LevelRule,
) -> Golden {
    Golden {
        name,
        mesh,
        distance,
        orbit,
        mode,
        aniso,
        rule,
        brdf: Brdf::BlinnPhong,
    }
}

/// A GGX frame on the sphere's "every mode" view.
const fn ggx(name: &'static str, mode: Mode) -> Golden {
    Golden {
        brdf: Brdf::Ggx,
        ..frame(name, "sphere", 3.0, [30.0, 15.0], mode, 1, LevelRule::Bound)
    }
}

/// Every mode on every mesh (from [`MESH_VIEWS`]), then the filter, rule and distance cases.
#[rustfmt::skip]
const FRAMES: &[Golden] = &[
    frame("plane-screen-linear", "plane", 3.5, [10.0, 20.0], Mode::ScreenLinear, 1, LevelRule::Bound),
    frame("plane-screen-fitted", "plane", 3.5, [10.0, 20.0], Mode::ScreenFitted, 1, LevelRule::Bound),
    frame("plane-tsl", "plane", 3.5, [10.0, 20.0], Mode::Tsl, 1, LevelRule::Bound),
    frame("plane-tsl-full", "plane", 3.5, [10.0, 20.0], Mode::TslFull, 1, LevelRule::Bound),
    frame("plane-reference", "plane", 3.5, [10.0, 20.0], Mode::Reference, 1, LevelRule::Bound),
    frame("sphere-screen-linear", "sphere", 3.0, [30.0, 15.0], Mode::ScreenLinear, 1, LevelRule::Bound),
    frame("sphere-screen-fitted", "sphere", 3.0, [30.0, 15.0], Mode::ScreenFitted, 1, LevelRule::Bound),
    frame("sphere-tsl", "sphere", 3.0, [30.0, 15.0], Mode::Tsl, 1, LevelRule::Bound),
    frame("sphere-tsl-full", "sphere", 3.0, [30.0, 15.0], Mode::TslFull, 1, LevelRule::Bound),
    frame("sphere-reference", "sphere", 3.0, [30.0, 15.0], Mode::Reference, 1, LevelRule::Bound),
    frame("torus-screen-linear", "torus", 3.5, [0.0, 40.0], Mode::ScreenLinear, 1, LevelRule::Bound),
    frame("torus-screen-fitted", "torus", 3.5, [0.0, 40.0], Mode::ScreenFitted, 1, LevelRule::Bound),
    frame("torus-tsl", "torus", 3.5, [0.0, 40.0], Mode::Tsl, 1, LevelRule::Bound),
    frame("torus-tsl-full", "torus", 3.5, [0.0, 40.0], Mode::TslFull, 1, LevelRule::Bound),
    frame("torus-reference", "torus", 3.5, [0.0, 40.0], Mode::Reference, 1, LevelRule::Bound),
    // A plane at a grazing angle: trilinear against anisotropic ×16, screen and texture space.
    frame("grazing-screen-fitted", "plane", 3.0, [0.0, 72.0], Mode::ScreenFitted, 1, LevelRule::Bound),
    frame("grazing-screen-fitted-aniso16", "plane", 3.0, [0.0, 72.0], Mode::ScreenFitted, 16, LevelRule::Bound),
    frame("grazing-tsl", "plane", 3.0, [0.0, 72.0], Mode::Tsl, 1, LevelRule::Bound),
    frame("grazing-tsl-aniso16", "plane", 3.0, [0.0, 72.0], Mode::Tsl, 16, LevelRule::Bound),
    // The feedback rule, where it is coarser (tighter) than the bound and where it agrees.
    frame("grazing-tsl-feedback", "plane", 3.0, [0.0, 72.0], Mode::Tsl, 1, LevelRule::Feedback),
    frame("torus-tsl-feedback", "torus", 3.5, [0.0, 40.0], Mode::Tsl, 1, LevelRule::Feedback),
    // Far enough that m ≥ D: tsl is shaded as screen-fitted.
    frame("plane-far-tsl", "plane", 12.0, [0.0, 0.0], Mode::Tsl, 1, LevelRule::Bound),
    // A GGX chain shaded with Cook–Torrance (SPEC §7).
    ggx("ggx-sphere-screen-fitted", Mode::ScreenFitted),
    ggx("ggx-sphere-tsl", Mode::Tsl),
    ggx("ggx-sphere-reference", Mode::Reference),
];

fn material(brdf: Brdf) -> &'static Material {
    static MATERIALS: [OnceLock<Material>; 2] = [OnceLock::new(), OnceLock::new()];
    let slot = match brdf {
        Brdf::BlinnPhong => 0,
        Brdf::Ggx => 1,
    };
    MATERIALS[slot].get_or_init(|| {
        // Distant level 2 (a texel of level 2 covers a whole bump), so a far frame can pass it.
        let level0 = lobe_map(&Pattern::Bumps { period: 8.0 }, 64, 64, 64.0, 1.0);
        let opts = FitOptions {
            brdf,
            ..FitOptions::default()
        };
        let (chain, _) = build_chain(&level0, &opts, &|_| {});
        assert_eq!(chain.info.brdf, brdf);
        Material::new(&chain, DEFAULT_TOLERANCE)
    })
}

/// The golden's light: one directional light, intensity 1.
fn golden_light() -> Light {
    Light {
        direction: glam::Vec3::new(0.3, 0.4, 1.0).normalize(),
        intensity: 1.0,
    }
}

fn render_golden(g: &Golden) -> Frame {
    render_with_ks(
        g,
        match g.brdf {
            Brdf::BlinnPhong => DEFAULT_KS,
            Brdf::Ggx => GGX_KS,
        },
    )
}

/// [`render_golden`] with specular scale `ks`.
fn render_with_ks(g: &Golden, ks: f32) -> Frame {
    let light = golden_light();
    let scene = Scene::new(
        builtin_mesh(g.mesh).expect("built-in mesh"),
        material(g.brdf).clone(),
        vec![light],
        Surface {
            kd: DEFAULT_KD,
            ks,
            ..Surface::default()
        },
    );
    let (centre, radius) = scene.mesh.bounding_sphere();
    let cam = Camera::orbiting(centre, radius, g.distance, g.orbit, WIDTH, HEIGHT);
    let opts = RenderOptions {
        mode: g.mode,
        spp: SPP,
        filter: Filter::from_aniso(g.aniso),
        level_rule: g.rule,
        ..RenderOptions::default()
    };
    render(&scene, &cam, &opts).unwrap_or_else(|e| panic!("{}: {e}", g.name))
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// `target/golden-failures/` (beside `target/tmp/`, so it follows `CARGO_TARGET_DIR`).
fn failure_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("CARGO_TARGET_TMPDIR has a parent")
        .join("golden-failures")
}

/// What a golden holds: one radiance and one coverage flag per pixel.
#[derive(Clone, Debug, PartialEq)]
struct Pixels {
    width: u32,
    height: u32,
    radiance: Vec<f32>,
    covered: Vec<bool>,
}

impl Pixels {
    fn of(name: &str, f: &Frame) -> Pixels {
        let grey = f.image.pixels.iter().all(|p| p[0] == p[1] && p[1] == p[2]);
        assert!(
            grey,
            "{name}: the image is not grey; the golden format stores one channel"
        );
        Pixels {
            width: f.image.width,
            height: f.image.height,
            radiance: f.image.pixels.iter().map(|p| p[0]).collect(),
            covered: f.covered.clone(),
        }
    }

    fn encode(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(16 + self.radiance.len() * 5);
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&self.width.to_le_bytes());
        b.extend_from_slice(&self.height.to_le_bytes());
        for v in &self.radiance {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend(self.covered.iter().map(|&c| u8::from(c)));
        b
    }

    fn decode(bytes: &[u8]) -> Result<Pixels, String> {
        if bytes.len() < 16 || &bytes[..8] != MAGIC {
            return Err("not a golden (bad magic or shorter than its header)".into());
        }
        let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap());
        let (width, height) = (u32_at(8), u32_at(12));
        let n = width as usize * height as usize;
        if bytes.len() != 16 + 5 * n {
            return Err(format!(
                "{width}×{height} needs {} bytes, the file has {}",
                16 + 5 * n,
                bytes.len()
            ));
        }
        let radiance = bytes[16..16 + 4 * n]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let covered = bytes[16 + 4 * n..].iter().map(|&c| c != 0).collect();
        Ok(Pixels {
            width,
            height,
            radiance,
            covered,
        })
    }

    fn image(&self) -> Image {
        Image {
            width: self.width,
            height: self.height,
            pixels: self.radiance.iter().map(|&v| [v, v, v]).collect(),
        }
    }
}

/// The compared statistics of a frame, as the JSON stored beside its golden.
fn stats_json(f: &Frame) -> serde_json::Value {
    let all = serde_json::to_value(&f.stats).expect("FrameStats serializes");
    let mut out = serde_json::Map::new();
    for &k in STAT_KEYS {
        let v = all
            .get(k)
            .unwrap_or_else(|| panic!("FrameStats has no field {k}"));
        out.insert(k.to_string(), v.clone());
    }
    serde_json::Value::Object(out)
}

fn write_png(path: &Path, w: u32, h: u32, rgb: &[u8]) {
    image::save_buffer(path, rgb, w, h, image::ExtendedColorType::Rgb8)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

/// Writes the three failure images of `name` and returns their paths.
fn write_failure_images(name: &str, actual: &Pixels, expected: &Pixels) -> Vec<PathBuf> {
    let dir = failure_dir();
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let paths: Vec<PathBuf> = ["actual", "expected", "difference"]
        .iter()
        .map(|k| dir.join(format!("{name}-{k}.png")))
        .collect();
    write_png(
        &paths[0],
        actual.width,
        actual.height,
        &to_srgb8(&actual.image()),
    );
    write_png(
        &paths[1],
        expected.width,
        expected.height,
        &to_srgb8(&expected.image()),
    );
    if (actual.width, actual.height) == (expected.width, expected.height) {
        let diffs: Vec<f32> = actual
            .radiance
            .iter()
            .zip(&expected.radiance)
            .map(|(a, e)| (a - e).abs())
            .collect();
        let max = diffs.iter().copied().fold(0.0f32, f32::max);
        let mut rgb = Vec::with_capacity(diffs.len() * 3);
        for (i, d) in diffs.iter().enumerate() {
            if actual.covered[i] != expected.covered[i] {
                rgb.extend_from_slice(&[255, 0, 0]);
            } else {
                let g = if max > 0.0 {
                    (d / max * 255.0).round() as u8
                } else {
                    0
                };
                rgb.extend_from_slice(&[g, g, g]);
            }
        }
        write_png(&paths[2], actual.width, actual.height, &rgb);
    } else {
        // Sizes differ: the difference image is the actual frame in red.
        let rgb: Vec<u8> = to_srgb8(&actual.image())
            .chunks_exact(3)
            .flat_map(|c| [c[0], 0, 0])
            .collect();
        write_png(&paths[2], actual.width, actual.height, &rgb);
    }
    paths
}

/// `Err` describes how `actual` differs from `expected` beyond the bound.
fn compare_pixels(actual: &Pixels, expected: &Pixels) -> Result<(), String> {
    if (actual.width, actual.height) != (expected.width, expected.height) {
        return Err(format!(
            "size {}×{}, golden {}×{}",
            actual.width, actual.height, expected.width, expected.height
        ));
    }
    let mut why = Vec::new();
    let (mut worst, mut at) = (0.0f32, 0usize);
    let mut over = 0usize;
    for (i, (a, e)) in actual.radiance.iter().zip(&expected.radiance).enumerate() {
        // NaN compares as a difference, never as equal.
        let d = if a == e { 0.0 } else { (a - e).abs() };
        let d = if d.is_nan() { f32::INFINITY } else { d };
        if d > MAX_ABS_DIFF {
            over += 1;
        }
        if d > worst {
            (worst, at) = (d, i);
        }
    }
    if over > 0 {
        let w = actual.width as usize;
        why.push(format!(
            "{over} pixels differ by more than {MAX_ABS_DIFF:e}; max |Δ| = {worst:.3e} at ({}, {}): {} vs golden {}",
            at % w,
            at / w,
            actual.radiance[at],
            expected.radiance[at]
        ));
    }
    let coverage = actual
        .covered
        .iter()
        .zip(&expected.covered)
        .filter(|(a, e)| a != e)
        .count();
    if coverage > 0 {
        why.push(format!("coverage differs at {coverage} pixels"));
    }
    if why.is_empty() {
        Ok(())
    } else {
        Err(why.join("; "))
    }
}

fn blessing() -> bool {
    std::env::var_os("MIPFIT_BLESS").is_some_and(|v| !v.is_empty() && v != "0")
}

/// Every frame matches its golden (pixels within the bound, coverage and statistics exact).
#[test]
fn cpu_frames_match_their_goldens() {
    let dir = golden_dir();
    let bless = blessing();
    if bless {
        std::fs::create_dir_all(&dir).unwrap();
    }
    let mut failures = Vec::new();
    for g in FRAMES {
        let f = render_golden(g);
        let (actual, stats) = (Pixels::of(g.name, &f), stats_json(&f));
        let (bin, json) = (
            dir.join(format!("{}.bin", g.name)),
            dir.join(format!("{}.json", g.name)),
        );
        if bless {
            assert!(
                f.stats.pixels_covered > 0,
                "{}: nothing on screen; not blessing an empty frame",
                g.name
            );
            std::fs::write(&bin, actual.encode()).unwrap();
            let text = serde_json::to_string_pretty(&stats).unwrap() + "\n";
            std::fs::write(&json, text).unwrap();
            continue;
        }
        let expected = match std::fs::read(&bin) {
            Ok(b) => Pixels::decode(&b).map_err(|e| format!("{}: {e}", bin.display())),
            Err(e) => Err(format!(
                "{}: {e} (new frame? run MIPFIT_BLESS=1 cargo test -p mipfit-render --test golden)",
                bin.display()
            )),
        };
        let expected = match expected {
            Ok(p) => p,
            Err(e) => {
                failures.push(format!("{}: {e}", g.name));
                continue;
            }
        };
        match compare_pixels(&actual, &expected) {
            Ok(()) => {
                // Images of an earlier failure of this frame would mislead.
                for k in ["actual", "expected", "difference"] {
                    let _ = std::fs::remove_file(failure_dir().join(format!("{}-{k}.png", g.name)));
                }
            }
            Err(e) => {
                let paths = write_failure_images(g.name, &actual, &expected);
                let shown: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
                failures.push(format!("{}: {e}\n    see {}", g.name, shown.join(", ")));
            }
        }
        let want: Result<serde_json::Value, String> = std::fs::read_to_string(&json)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()));
        match want {
            Ok(w) if w == stats => {}
            Ok(w) => {
                let diff: Vec<String> = STAT_KEYS
                    .iter()
                    .filter(|&&k| w.get(k) != stats.get(k))
                    .map(|&k| {
                        format!(
                            "{k} = {}, golden {}",
                            stats[k],
                            w.get(k).unwrap_or(&serde_json::Value::Null)
                        )
                    })
                    .collect();
                failures.push(format!("{}: statistics: {}", g.name, diff.join(", ")));
            }
            Err(e) => failures.push(format!("{}: {}: {e}", g.name, json.display())),
        }
    }
    // Files of frames no longer in the list: deleted when blessing, else an error.
    let known: Vec<String> = FRAMES
        .iter()
        .flat_map(|g| [format!("{}.bin", g.name), format!("{}.json", g.name)])
        .collect();
    for e in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if known.contains(&name) || name == "README.md" {
            continue;
        }
        if bless {
            std::fs::remove_file(&p).unwrap();
        } else {
            failures.push(format!(
                "{}: not a golden of any frame (delete it, or bless)",
                p.display()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} golden mismatches (after reviewing a deliberate change: MIPFIT_BLESS=1 cargo test -p mipfit-render --test golden):\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// The set covers what it says: every mode on every built-in mesh (at the mesh's view), both
/// filters in both screen-sampling modes, both level rules, and the distant switch, with
/// distinct names.
#[test]
fn golden_set_covers_every_mode_mesh_filter_and_rule() {
    for (mesh, distance, orbit) in MESH_VIEWS {
        for &mode in Mode::ALL {
            assert!(
                FRAMES.iter().any(|g| g.mesh == mesh
                    && g.mode == mode
                    && g.distance == distance
                    && g.orbit == orbit
                    && g.aniso == 1
                    && g.rule == LevelRule::Bound
                    && g.brdf == Brdf::BlinnPhong),
                "no golden of {} on {mesh}",
                mode.name()
            );
        }
    }
    for mode in [Mode::ScreenFitted, Mode::Tsl] {
        for aniso in [1, 16] {
            assert!(
                FRAMES.iter().any(|g| g.mode == mode && g.aniso == aniso),
                "no golden of {} with aniso {aniso}",
                mode.name()
            );
        }
    }
    assert!(FRAMES.iter().any(|g| g.rule == LevelRule::Feedback));
    for mode in [Mode::ScreenFitted, Mode::Tsl, Mode::Reference] {
        assert!(
            FRAMES
                .iter()
                .any(|g| g.brdf == Brdf::Ggx && g.mesh == "sphere" && g.mode == mode),
            "no GGX golden of {} on the sphere",
            mode.name()
        );
    }
    let mut names: Vec<&str> = FRAMES.iter().map(|g| g.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), FRAMES.len(), "duplicate golden names");
}

/// The cases are the ones their names say: anisotropic filtering changes the grazing frames,
/// the feedback rule picks a coarser (tighter) level than the bound there, the far plane is
/// past the distant level, the near `tsl` frames shade texels, and on the plane `tsl` lights
/// level 1 (fewer texels than `tsl-full`). Checked on fresh renders, so that a
/// re-bless cannot quietly lose a case.
#[test]
fn golden_cases_exercise_what_they_name() {
    let by_name = |name: &str| -> Frame {
        let g = FRAMES
            .iter()
            .find(|g| g.name == name)
            .unwrap_or_else(|| panic!("no frame {name}"));
        render_golden(g)
    };
    for (tri, aniso) in [
        ("grazing-screen-fitted", "grazing-screen-fitted-aniso16"),
        ("grazing-tsl", "grazing-tsl-aniso16"),
    ] {
        let (a, b) = (by_name(tri), by_name(aniso));
        let moved = a
            .image
            .pixels
            .iter()
            .zip(&b.image.pixels)
            .filter(|(x, y)| (x[0] - y[0]).abs() > 100.0 * MAX_ABS_DIFF)
            .count();
        assert!(moved > 0, "{aniso} is the same image as {tri}");
    }
    let (bound, feedback) = (by_name("grazing-tsl"), by_name("grazing-tsl-feedback"));
    assert_eq!(feedback.stats.level_rule, LevelRule::Feedback);
    assert!(
        feedback.stats.level_m > bound.stats.level_m,
        "feedback m {} not above the bound's {} on the grazing plane",
        feedback.stats.level_m,
        bound.stats.level_m
    );
    let far = by_name("plane-far-tsl").stats;
    assert_eq!(far.shaded_as, Mode::ScreenFitted, "{far:?}");
    assert_eq!(far.texels_shaded, 0, "{far:?}");
    let (tsl, full) = (by_name("plane-tsl").stats, by_name("plane-tsl-full").stats);
    assert_eq!(tsl.lit_level, Some(1), "{tsl:?}");
    assert!(tsl.texels_shaded < full.texels_shaded, "{tsl:?} {full:?}");
    for mesh in ["plane", "sphere", "torus"] {
        let tsl = by_name(&format!("{mesh}-tsl")).stats;
        assert_eq!(tsl.shaded_as, Mode::Tsl, "{mesh}: {tsl:?}");
        assert!(tsl.texels_shaded > 0, "{mesh}: {tsl:?}");
    }
}

/// The GGX frames are plausible Cook–Torrance images: every radiance finite and non-negative,
/// the specular part (the frame minus the same frame at `ks = 0`) non-negative and visible, and
/// its brightest pixel near the sphere's mirror point (where the sphere's normal is the half
/// vector of the light and the eye), within a quarter of the sphere's radius on screen.
#[test]
fn ggx_frames_are_plausible_cook_torrance() {
    for g in FRAMES.iter().filter(|g| g.brdf == Brdf::Ggx) {
        let lit = render_golden(g);
        let dark = render_with_ks(g, 0.0);
        let mut best = (0.0f32, 0usize);
        for (i, (a, b)) in lit.image.pixels.iter().zip(&dark.image.pixels).enumerate() {
            assert!(
                a[0].is_finite() && a[0] >= 0.0,
                "{}: pixel {i} = {}",
                g.name,
                a[0]
            );
            let spec = a[0] - b[0];
            assert!(spec >= -1e-6, "{}: pixel {i}: specular {spec}", g.name);
            if lit.covered[i] && spec > best.0 {
                best = (spec, i);
            }
        }
        assert!(best.0 > 0.05, "{}: brightest specular {}", g.name, best.0);
        // The mirror point P = c + r N, N = normalize(L + normalize(eye − P)), by iteration.
        let mesh = builtin_mesh(g.mesh).expect("built-in mesh");
        let (centre, radius) = mesh.bounding_sphere();
        let cam = Camera::orbiting(centre, radius, g.distance, g.orbit, WIDTH, HEIGHT);
        let c = glam::Vec3::from(centre);
        let l = golden_light().direction;
        let mut n = (l + (cam.eye - c).normalize()).normalize();
        for _ in 0..20 {
            let p = c + radius * n;
            n = (l + (cam.eye - p).normalize()).normalize();
        }
        let axes = cam.axes();
        let f = cam.focal_px();
        let [cx, cy] = cam.principal_point();
        let project = |p: glam::Vec3| {
            let q = cam.to_view(&axes, p);
            [cx + f * q.x / -q.z, cy - f * q.y / -q.z]
        };
        let mirror = project(c + radius * n);
        let r_px = f * radius / cam.to_view(&axes, c).z.abs();
        let (x, y) = (
            (best.1 as u32 % WIDTH) as f32 + 0.5,
            (best.1 as u32 / WIDTH) as f32 + 0.5,
        );
        let dist = ((x - mirror[0]).powi(2) + (y - mirror[1]).powi(2)).sqrt();
        assert!(
            dist < 0.25 * r_px,
            "{}: brightest specular at ({x}, {y}), mirror point at {mirror:?} (sphere radius {r_px} px)",
            g.name
        );
    }
}
