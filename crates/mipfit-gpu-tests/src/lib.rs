//! The harness of the GPU renderer's image tests (`tests/gpu_vs_cpu.rs`, `tests/errors.rs`, and
//! the viewer's test in `mipfit-view`): the test scenes, the renderer (one per test process),
//! the skip rule and the FLIP comparison that writes failure images.
//!
//! As wgpu keeps its GPU tests in a separate `tests` crate, this workspace-internal crate
//! (`publish = false`) holds the tests that need image metrics (`mipfit-report`: FLIP, PNG), so
//! that `mipfit-gpu` itself depends on none of them; its own tests need only naga (shader
//! validation, uniform layouts).
//!
//! Without an adapter, a GPU test prints `SKIP: no GPU adapter (set MIPFIT_REQUIRE_GPU=1 to
//! fail)` and passes, unless `MIPFIT_REQUIRE_GPU=1` ([`renderer`], [`skip`]).

use mipfit_core::distant::DEFAULT_TOLERANCE;
use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::{build_chain, Brdf, FitOptions, ParamChain};
use mipfit_gpu::{GpuError, GpuRenderer};
use mipfit_mesh::builtin_mesh;
use mipfit_render::appearance::Appearance;
use mipfit_render::camera::Camera;
use mipfit_render::image::{from_srgb8, Image};
use mipfit_render::render::{Material, Scene};
use mipfit_render::shading::{Light, Surface, DEFAULT_KD, DEFAULT_KS};
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard, OnceLock};

/// Stripes (period 8, 30°), p = 64, k = 1, `width × height`, fitted with the default options
/// for lobe model `brdf`.
fn stripes(width: u32, height: u32, brdf: Brdf) -> Material {
    Material::new(&stripes_chain(width, height, brdf), DEFAULT_TOLERANCE)
}

/// The parameter chain of [`stripes`].
fn stripes_chain(width: u32, height: u32, brdf: Brdf) -> ParamChain {
    let map = lobe_map(
        &Pattern::Stripes {
            period: 8.0,
            tilt_deg: 30.0,
        },
        width,
        height,
        64.0,
        1.0,
    );
    let opts = FitOptions {
        brdf,
        ..FitOptions::default()
    };
    build_chain(&map, &opts, &|_| {}).0
}

/// The small procedural material of the tests: 128² stripes.
pub fn material() -> &'static Material {
    static M: OnceLock<Material> = OnceLock::new();
    M.get_or_init(|| stripes(128, 128, Brdf::BlinnPhong))
}

/// The 128² stripes fitted as a GGX chain (Cook–Torrance shading, SPEC §7).
pub fn material_ggx() -> &'static Material {
    static M: OnceLock<Material> = OnceLock::new();
    M.get_or_init(|| stripes(128, 128, Brdf::Ggx))
}

/// The GGX stripes with a glTF-like appearance ([`mipfit_render::appearance::Appearance`],
/// `kd` and `F0` from it): base colour luminance a ramp from 0.1 to 0.9 across u, metallic 1 on
/// the squares of a 16-texel checkerboard and 0 elsewhere, so that coarse levels blend metals
/// and dielectrics.
pub fn material_ggx_appearance() -> &'static Material {
    static M: OnceLock<Material> = OnceLock::new();
    M.get_or_init(|| {
        let mut m = material_ggx().clone();
        let (w, h) = m.size();
        let texels = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let base = 0.1 + 0.8 * x as f32 / (w - 1) as f32;
                let metal = ((x / 16 + y / 16) % 2) as f32;
                [base, metal]
            })
            .collect();
        m.appearance = Some(Appearance::new(w, h, texels, true));
        m
    })
}

/// The GGX stripes with anisotropic lobes (SPEC §7, `mipfit fit --lobe aniso`): the chain of
/// [`material_ggx`] through [`mipfit_core::aniso::fit_anisotropy`] (default options), so that
/// levels 1 and coarser, where a texel covers several stripes, hold stretched lobes; level 0
/// stays isotropic, as the fit leaves it.
pub fn material_ggx_aniso() -> &'static Material {
    static M: OnceLock<Material> = OnceLock::new();
    M.get_or_init(|| {
        let mut chain = stripes_chain(128, 128, Brdf::Ggx);
        let opts = mipfit_core::aniso::AnisoOptions::default();
        mipfit_core::aniso::fit_anisotropy(&mut chain, &opts, &|_| {});
        Material::new(&chain, DEFAULT_TOLERANCE)
    })
}

/// The GGX stripes with a synthetic anisotropy on every level, level 0 included (what the
/// reference shades): the direction turning with the texel index and strength 0.4–0.8, so that
/// bilinear taps blend different directions and strengths.
pub fn material_ggx_aniso_level0() -> &'static Material {
    static M: OnceLock<Material> = OnceLock::new();
    M.get_or_init(|| {
        let mut m = material_ggx().clone();
        for level in &mut m.fitted.levels {
            for (k, t) in level.texels.iter_mut().enumerate() {
                let a = 0.3 + 0.05 * (k % 17) as f32;
                t[5] = a.cos();
                t[6] = a.sin();
                t[7] = 0.4 + 0.4 * ((k % 5) as f32 / 4.0);
            }
        }
        m
    })
}

/// A built-in mesh with [`material_ggx_appearance`] at `ks =` [`GGX_KS`].
pub fn scene_ggx_appearance(mesh: &str) -> Scene {
    scene_with_ks(mesh, material_ggx_appearance(), GGX_KS)
}

/// Specular scale of the GGX scenes: Cook–Torrance carries its own reflectance (`F0 = 0.04`),
/// so the chain's `k` is used as it is (eq. 5's `ks = 0.01` would hide the highlight).
pub const GGX_KS: f32 = 1.0;

/// The same stripes at a non-power-of-two size, 100 × 60 (fractional box-filter weights).
pub fn material_npot() -> &'static Material {
    static M: OnceLock<Material> = OnceLock::new();
    M.get_or_init(|| stripes(100, 60, Brdf::BlinnPhong))
}

/// A built-in mesh with the test material, the CLI's default light and surface.
pub fn scene(mesh: &str) -> Scene {
    scene_with(mesh, material())
}

/// A built-in mesh with `material`, the CLI's default light and surface.
pub fn scene_with(mesh: &str, material: &Material) -> Scene {
    scene_with_ks(mesh, material, DEFAULT_KS)
}

/// A built-in mesh with the GGX stripes ([`material_ggx`]) at `ks =` [`GGX_KS`].
pub fn scene_ggx(mesh: &str) -> Scene {
    scene_with_ks(mesh, material_ggx(), GGX_KS)
}

/// A built-in mesh with `material`, the CLI's default light, and specular scale `ks`.
pub fn scene_with_ks(mesh: &str, material: &Material, ks: f32) -> Scene {
    let mesh = builtin_mesh(mesh).expect("a built-in mesh");
    Scene::new(
        mesh,
        material.clone(),
        vec![Light {
            direction: glam::Vec3::new(0.3, 0.4, 1.0).normalize(),
            intensity: 1.0,
        }],
        Surface {
            kd: DEFAULT_KD,
            ks,
            ..Surface::default()
        },
    )
}

/// The framing camera at `distance` radii, the eye rotated by `elevation_deg` about the
/// centre's x axis (towards −y, so an oblique view of the plane).
pub fn camera(scene: &Scene, distance: f32, elevation_deg: f32, size: u32) -> Camera {
    let (c, r) = scene.mesh.bounding_sphere();
    let mut cam = Camera::framing(c, r, distance, size, size);
    let e = elevation_deg.to_radians();
    let centre = glam::Vec3::from(c);
    cam.eye = centre + glam::Vec3::new(0.0, -e.sin(), e.cos()) * distance * r;
    cam
}

/// Whether a missing adapter must fail the test (`MIPFIT_REQUIRE_GPU=1`).
pub fn require_gpu() -> bool {
    std::env::var("MIPFIT_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

/// The test process's renderer, or `None` (after printing the SKIP line) without an adapter.
///
/// # Panics
/// Without an adapter when `MIPFIT_REQUIRE_GPU=1`, and on any other error.
pub fn renderer() -> Option<MutexGuard<'static, GpuRenderer>> {
    static R: OnceLock<Option<Mutex<GpuRenderer>>> = OnceLock::new();
    let r = R.get_or_init(|| match GpuRenderer::new() {
        Ok(r) => {
            eprintln!("adapter: {}", r.adapter_info());
            Some(Mutex::new(r))
        }
        Err(GpuError::NoAdapter) => None,
        Err(e) => panic!("GpuRenderer::new: {e}"),
    });
    match r {
        Some(m) => Some(m.lock().unwrap_or_else(|e| e.into_inner())),
        None => {
            assert!(!require_gpu(), "no GPU adapter and MIPFIT_REQUIRE_GPU=1");
            skip_line("no GPU adapter");
            None
        }
    }
}

/// Prints `SKIP: <why> (set MIPFIT_REQUIRE_GPU=1 to fail)` straight to stderr (the test
/// harness captures `println!` of passing tests; this line must show).
pub fn skip_line(why: &str) {
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "SKIP: {why} (set MIPFIT_REQUIRE_GPU=1 to fail)"
    );
}

/// Skips the calling test: fails when `MIPFIT_REQUIRE_GPU=1` (`why` and that variable in the
/// message), else prints the SKIP line ([`skip_line`]).
///
/// # Panics
/// When `MIPFIT_REQUIRE_GPU=1`.
pub fn skip(why: &str) {
    assert!(!require_gpu(), "{why} and MIPFIT_REQUIRE_GPU=1");
    skip_line(why);
}

/// `target/gpu-test-failures/` of the workspace.
pub fn failure_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../target")));
    target.join("gpu-test-failures")
}

/// Mean FLIP of `actual` against `expected`; when above `threshold`, writes
/// `<name>-actual.png`, `<name>-expected.png` and `<name>-difference.png` (FLIP's magma map)
/// to [`failure_dir`] and returns `Err` with the paths.
pub fn compare(
    name: &str,
    expected: &Image,
    actual: &Image,
    threshold: f64,
) -> Result<f64, String> {
    let (mean, map) = mipfit_report::metrics::flip_map(expected, actual);
    if mean <= threshold {
        return Ok(mean);
    }
    let dir = failure_dir();
    std::fs::create_dir_all(&dir).expect("create target/gpu-test-failures");
    let diff = from_srgb8(expected.width, expected.height, &map);
    for (suffix, img) in [
        ("actual", actual),
        ("expected", expected),
        ("difference", &diff),
    ] {
        let path = dir.join(format!("{name}-{suffix}.png"));
        mipfit_report::output::write_image(&path, img, true).expect("write a failure image");
    }
    Err(format!(
        "{name}: mean FLIP {mean:.4} > {threshold}; images in {}",
        dir.display()
    ))
}
