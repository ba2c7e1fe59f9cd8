//! The GPU renderer against the CPU renderer: every mode on the built-in plane and sphere with
//! the stripes material (`mipfit_gpu_tests`) at 128×128, mean FLIP within a stated threshold, and
//! the frame statistics that must agree (level m, lit level, shaded-as, distant level exactly;
//! texels shaded and pixels covered within a stated tolerance).
//!
//! Each threshold is about three times the value measured on lavapipe (Mesa 22.3.6, LLVM 15)
//! and stated beside it. Without an adapter each test prints `SKIP: no GPU adapter (set
//! MIPFIT_REQUIRE_GPU=1 to fail)` and passes, unless `MIPFIT_REQUIRE_GPU=1`.

use mipfit_gpu_tests::{
    camera, compare, material_ggx, material_ggx_aniso, material_ggx_aniso_level0, material_npot,
    renderer, scene, scene_ggx, scene_ggx_appearance, scene_with, scene_with_ks, GGX_KS,
};
use mipfit_render::level::LevelRule;
use mipfit_render::render::{render, Mode, RenderOptions};
use mipfit_render::texture::has_anisotropy;
use mipfit_render::texture::Filter;

/// One comparison.
struct Case {
    name: &'static str,
    mesh: &'static str,
    /// Camera distance (bounding-sphere radii) and elevation (degrees, see `mipfit_gpu_tests::camera`).
    distance: f32,
    elevation: f32,
    mode: Mode,
    filter: Filter,
    cull: bool,
    npot: bool,
    /// The GGX stripes (`mipfit_gpu_tests::scene_ggx`, Cook–Torrance) instead of Blinn-Phong.
    ggx: bool,
    /// The GGX stripes with per-texel base colour and metallic
    /// (`mipfit_gpu_tests::scene_ggx_appearance`).
    appearance: bool,
    /// Anisotropic GGX lobes (SPEC §7): the fitted ones (`mipfit_gpu_tests::material_ggx_aniso`,
    /// levels ≥ 1), or synthetic ones on every level (`material_ggx_aniso_level0`, for the
    /// reference, which shades level 0). The CPU frame must differ from the isotropic chain's
    /// by a mean FLIP of at least [`ANISO_EFFECT`], so that the case exercises the anisotropy.
    aniso: Aniso,
    rule: LevelRule,
    /// Mean FLIP allowed.
    threshold: f64,
    /// Expected `shaded_as` and `lit_level`, to pin what the case exercises.
    shaded_as: Mode,
    lit_level: Option<u32>,
}

/// Which anisotropic chain a case renders ([`Case::aniso`]).
#[derive(Clone, Copy, PartialEq)]
enum Aniso {
    None,
    Fitted,
    Level0,
}

/// Least mean FLIP between an anisotropic case's CPU frame and the same frame of the isotropic
/// GGX stripes: the anisotropy shows (measured values beside each case).
const ANISO_EFFECT: f64 = 0.002;

const BASE: Case = Case {
    name: "",
    mesh: "plane",
    distance: 2.5,
    elevation: 55.0,
    mode: Mode::ScreenFitted,
    filter: Filter::Trilinear,
    cull: true,
    npot: false,
    ggx: false,
    appearance: false,
    aniso: Aniso::None,
    rule: LevelRule::Bound,
    threshold: 0.05,
    shaded_as: Mode::ScreenFitted,
    lit_level: None,
};

fn check(case: Case) {
    let Some(mut gpu) = renderer() else {
        return;
    };
    let scene = if case.npot {
        scene_with(case.mesh, material_npot())
    } else if case.aniso == Aniso::Fitted {
        scene_with_ks(case.mesh, material_ggx_aniso(), GGX_KS)
    } else if case.aniso == Aniso::Level0 {
        scene_with_ks(case.mesh, material_ggx_aniso_level0(), GGX_KS)
    } else if case.appearance {
        scene_ggx_appearance(case.mesh)
    } else if case.ggx {
        scene_ggx(case.mesh)
    } else {
        scene(case.mesh)
    };
    let cam = camera(&scene, case.distance, case.elevation, 128);
    let opts = RenderOptions {
        mode: case.mode,
        spp: 16,
        filter: case.filter,
        cull: case.cull,
        level_rule: case.rule,
        ..RenderOptions::default()
    };
    let cpu = render(&scene, &cam, &opts).expect("CPU render");
    let g = gpu.render(&scene, &cam, &opts).expect("GPU render");
    drop(gpu);
    if case.aniso != Aniso::None {
        assert!(has_anisotropy(&scene.material.fitted));
        let iso = scene_with_ks(case.mesh, material_ggx(), GGX_KS);
        let plain = render(&iso, &cam, &opts).expect("CPU render");
        let (effect, _) = mipfit_report::metrics::flip_map(&plain.image, &cpu.image);
        println!(
            "{}: mean FLIP against the isotropic chain {effect:.4}",
            case.name
        );
        assert!(
            effect >= ANISO_EFFECT,
            "{}: the anisotropy barely shows (mean FLIP {effect:.4} against the isotropic chain)",
            case.name
        );
    }
    let (c, s) = (&cpu.stats, &g.stats);
    let name = case.name;
    println!(
        "{name}: m {} lit {:?} D {} as {} | texels {}/{} gutter {}/{} overlap {}/{} px {}/{} finest {:?}/{:?} λ {:?}/{:?} (CPU/GPU)",
        c.level_m, c.lit_level, c.distant_level, c.shaded_as, c.texels_shaded, s.texels_shaded,
        c.gutter_texels, s.gutter_texels, c.overlapping_texels, s.overlapping_texels,
        c.pixels_covered, s.pixels_covered, c.finest_level_read, s.finest_level_read,
        c.lambda_read_min, s.lambda_read_min
    );
    assert_eq!(
        c.shaded_as, case.shaded_as,
        "{name}: the case exercises what it says (CPU)"
    );
    assert_eq!(
        c.lit_level, case.lit_level,
        "{name}: the case exercises what it says (CPU)"
    );
    assert_eq!(s.mode, c.mode);
    assert_eq!(s.level_m, c.level_m, "{name}: level m");
    assert_eq!(s.level_bound, c.level_bound, "{name}: level bound");
    assert_eq!(s.lit_level, c.lit_level, "{name}: lit level");
    assert_eq!(s.shaded_as, c.shaded_as, "{name}: shaded as");
    assert_eq!(s.distant_level, c.distant_level, "{name}: distant level");
    // Texels exactly on a UV edge are decided by each rasterizer's own rule: 1 %.
    let tol = (c.texels_shaded as f64 * 0.01).ceil() as u64;
    assert!(
        s.texels_shaded.abs_diff(c.texels_shaded) <= tol,
        "{name}: texels shaded: GPU {} CPU {} (tolerance {tol})",
        s.texels_shaded,
        c.texels_shaded
    );
    // Silhouette pixels likewise: 1 % of the covered pixels.
    let ptol = (c.pixels_covered as f64 * 0.01).ceil() as u64;
    assert!(
        s.pixels_covered.abs_diff(c.pixels_covered) <= ptol,
        "{name}: pixels covered: GPU {} CPU {} (tolerance {ptol})",
        s.pixels_covered,
        c.pixels_covered
    );
    // The finest level read by the shader's λ: equal, or one finer/coarser where λ sits on an
    // integer (GPU derivatives come from 2×2 quads, the CPU's are analytic).
    if let (Some(a), Some(b)) = (c.finest_level_read, s.finest_level_read) {
        assert!(
            a.abs_diff(b) <= 1,
            "{name}: finest level read CPU {a} GPU {b}"
        );
    }
    let flip =
        compare(name, &cpu.image, &g.image, case.threshold).unwrap_or_else(|e| panic!("{e}"));
    println!("{name}: mean FLIP {flip:.4} (threshold {})", case.threshold);
}

// ---- Anisotropic GGX (SPEC §7): the GGX cases' views and FLIP bounds ----

#[test]
fn aniso_sphere_reference() {
    // Measured 0.0004; against the isotropic chain 0.026 (lavapipe).
    check(Case {
        name: "aniso-sphere-reference",
        mode: Mode::Reference,
        aniso: Aniso::Level0,
        threshold: 0.002,
        shaded_as: Mode::Reference,
        ..SPHERE
    });
}

#[test]
fn aniso_plane_screen_fitted() {
    // Measured 0.0019; against the isotropic chain 0.018 (lavapipe).
    check(Case {
        name: "aniso-plane-screen-fitted",
        aniso: Aniso::Fitted,
        threshold: 0.02,
        ..BASE
    });
}

#[test]
fn aniso_plane_screen_fitted_aniso16() {
    // Measured 0.0057; against the isotropic chain 0.0056 (lavapipe).
    check(Case {
        name: "aniso-plane-screen-fitted-aniso16",
        aniso: Aniso::Fitted,
        filter: Filter::from_aniso(16),
        threshold: 0.02,
        ..BASE
    });
}

#[test]
fn aniso_plane_tsl() {
    // Measured 0.0011; against the isotropic chain 0.0033 (lavapipe).
    check(Case {
        name: "aniso-plane-tsl",
        distance: 5.0,
        elevation: 0.0,
        mode: Mode::Tsl,
        aniso: Aniso::Fitted,
        threshold: 0.005,
        shaded_as: Mode::Tsl,
        lit_level: Some(1),
        ..BASE
    });
}

#[test]
fn aniso_sphere_tsl_full() {
    // Measured 0.0012; against the isotropic chain 0.026 (lavapipe).
    check(Case {
        name: "aniso-sphere-tsl-full",
        mode: Mode::TslFull,
        aniso: Aniso::Level0,
        threshold: 0.005,
        shaded_as: Mode::TslFull,
        lit_level: Some(0),
        ..SPHERE
    });
}

// ---- GGX (Cook–Torrance, SPEC §7): the Blinn-Phong cases' views and FLIP bounds ----

#[test]
fn ggx_sphere_reference() {
    // Measured 0.0003.
    check(Case {
        name: "ggx-sphere-reference",
        mode: Mode::Reference,
        ggx: true,
        threshold: 0.002,
        shaded_as: Mode::Reference,
        ..SPHERE
    });
}

#[test]
fn ggx_sphere_screen_fitted() {
    // Measured 0.0011.
    check(Case {
        name: "ggx-sphere-screen-fitted",
        ggx: true,
        threshold: 0.005,
        ..SPHERE
    });
}

#[test]
fn ggx_sphere_tsl() {
    // Measured 0.0012.
    check(Case {
        name: "ggx-sphere-tsl",
        mode: Mode::Tsl,
        ggx: true,
        threshold: 0.005,
        shaded_as: Mode::Tsl,
        lit_level: Some(0),
        ..SPHERE
    });
}

#[test]
fn ggx_plane_screen_fitted() {
    // Measured 0.0025.
    check(Case {
        name: "ggx-plane-screen-fitted",
        ggx: true,
        threshold: 0.02,
        ..BASE
    });
}

#[test]
fn ggx_plane_tsl() {
    // Measured 0.0012.
    check(Case {
        name: "ggx-plane-tsl",
        distance: 5.0,
        elevation: 0.0,
        mode: Mode::Tsl,
        ggx: true,
        threshold: 0.005,
        shaded_as: Mode::Tsl,
        lit_level: Some(1),
        ..BASE
    });
}

// ---- a glTF-like appearance (per-texel kd and F0 from base colour and metallic) on the GGX
// stripes: the GGX cases' views and FLIP bounds. A GPU that ignores the appearance measures
// 0.09–0.47 on these cases. ----

#[test]
fn appearance_sphere_reference() {
    // Measured 0.0006 (the GGX case's bound).
    check(Case {
        name: "appearance-sphere-reference",
        mode: Mode::Reference,
        appearance: true,
        threshold: 0.002,
        shaded_as: Mode::Reference,
        ..SPHERE
    });
}

#[test]
fn appearance_sphere_screen_fitted() {
    // Measured 0.0027 (the GGX case's bound).
    check(Case {
        name: "appearance-sphere-screen-fitted",
        appearance: true,
        threshold: 0.005,
        ..SPHERE
    });
}

#[test]
fn appearance_sphere_tsl() {
    // Measured 0.0023 (the GGX case's bound).
    check(Case {
        name: "appearance-sphere-tsl",
        mode: Mode::Tsl,
        appearance: true,
        threshold: 0.005,
        shaded_as: Mode::Tsl,
        lit_level: Some(0),
        ..SPHERE
    });
}

#[test]
fn appearance_plane_screen_fitted() {
    // Measured 0.0056 (the GGX case's bound).
    check(Case {
        name: "appearance-plane-screen-fitted",
        appearance: true,
        threshold: 0.02,
        ..BASE
    });
}

#[test]
fn appearance_plane_tsl() {
    // Measured 0.0019 (the GGX case's bound).
    check(Case {
        name: "appearance-plane-tsl",
        distance: 5.0,
        elevation: 0.0,
        mode: Mode::Tsl,
        appearance: true,
        threshold: 0.005,
        shaded_as: Mode::Tsl,
        lit_level: Some(1),
        ..BASE
    });
}

// ---- plane, oblique (55°, 2.5 radii): m = 0, strong anisotropy ----

#[test]
fn plane_reference() {
    // Measured 0.0002.
    check(Case {
        name: "plane-reference",
        mode: Mode::Reference,
        threshold: 0.001,
        shaded_as: Mode::Reference,
        ..BASE
    });
}

#[test]
fn plane_screen_linear() {
    // Measured 0.0032.
    check(Case {
        name: "plane-screen-linear",
        mode: Mode::ScreenLinear,
        threshold: 0.01,
        shaded_as: Mode::ScreenLinear,
        ..BASE
    });
}

#[test]
fn plane_screen_fitted() {
    // Measured 0.0065.
    check(Case {
        name: "plane-screen-fitted",
        threshold: 0.02,
        ..BASE
    });
}

#[test]
fn plane_screen_fitted_aniso16() {
    // Measured 0.0160: lavapipe's anisotropic filter is not the CPU's ⌈η⌉ probes.
    check(Case {
        name: "plane-screen-fitted-aniso16",
        filter: Filter::Anisotropic(16),
        threshold: 0.05,
        ..BASE
    });
}

#[test]
fn plane_tsl_full() {
    // Measured 0.0023.
    check(Case {
        name: "plane-tsl-full",
        mode: Mode::TslFull,
        threshold: 0.01,
        shaded_as: Mode::TslFull,
        lit_level: Some(0),
        ..BASE
    });
}

// ---- plane, head-on (5 radii): m = 1 < D = 2 ----

#[test]
fn plane_tsl() {
    // Measured 0.0013.
    check(Case {
        name: "plane-tsl",
        distance: 5.0,
        elevation: 0.0,
        mode: Mode::Tsl,
        threshold: 0.005,
        shaded_as: Mode::Tsl,
        lit_level: Some(1),
        ..BASE
    });
}

#[test]
fn plane_tsl_aniso16() {
    // Measured 0.0059.
    check(Case {
        name: "plane-tsl-aniso16",
        distance: 5.0,
        elevation: 0.0,
        mode: Mode::Tsl,
        filter: Filter::Anisotropic(16),
        threshold: 0.02,
        shaded_as: Mode::Tsl,
        lit_level: Some(1),
        ..BASE
    });
}

#[test]
fn plane_tsl_npot() {
    // 100 × 60 material (8 radii, m = 1): the fractional box-filter weights of the lit chain.
    // Measured 0.0004.
    check(Case {
        name: "plane-tsl-npot",
        distance: 8.0,
        elevation: 0.0,
        mode: Mode::Tsl,
        npot: true,
        threshold: 0.002,
        shaded_as: Mode::Tsl,
        lit_level: Some(1),
        ..BASE
    });
}

#[test]
fn plane_tsl_distant() {
    // Far (12 radii): m = 2 ≥ D = 2, so tsl renders as screen-fitted. Measured 0.0000.
    check(Case {
        name: "plane-tsl-distant",
        distance: 12.0,
        elevation: 0.0,
        mode: Mode::Tsl,
        threshold: 0.001,
        ..BASE
    });
}

// ---- sphere, head-on (3 radii): m = 0, seam at the back, culling leaves a wide gutter ----

const SPHERE: Case = Case {
    mesh: "sphere",
    distance: 3.0,
    elevation: 0.0,
    ..BASE
};

#[test]
fn sphere_reference() {
    // Measured 0.0004.
    check(Case {
        name: "sphere-reference",
        mode: Mode::Reference,
        threshold: 0.002,
        shaded_as: Mode::Reference,
        ..SPHERE
    });
}

#[test]
fn sphere_screen_linear() {
    // Measured 0.0011.
    check(Case {
        name: "sphere-screen-linear",
        mode: Mode::ScreenLinear,
        threshold: 0.005,
        shaded_as: Mode::ScreenLinear,
        ..SPHERE
    });
}

#[test]
fn sphere_screen_fitted() {
    // Measured 0.0011.
    check(Case {
        name: "sphere-screen-fitted",
        threshold: 0.005,
        ..SPHERE
    });
}

#[test]
fn sphere_screen_fitted_aniso16() {
    // Measured 0.0092.
    check(Case {
        name: "sphere-screen-fitted-aniso16",
        filter: Filter::Anisotropic(16),
        threshold: 0.03,
        ..SPHERE
    });
}

#[test]
fn sphere_tsl() {
    // Measured 0.0012.
    check(Case {
        name: "sphere-tsl",
        mode: Mode::Tsl,
        threshold: 0.005,
        shaded_as: Mode::Tsl,
        lit_level: Some(0),
        ..SPHERE
    });
}

#[test]
fn sphere_tsl_no_cull() {
    // Every triangle lit (a gutter only at the poles). Measured 0.0012.
    check(Case {
        name: "sphere-tsl-no-cull",
        mode: Mode::Tsl,
        cull: false,
        threshold: 0.005,
        shaded_as: Mode::Tsl,
        lit_level: Some(0),
        ..SPHERE
    });
}

#[test]
fn sphere_tsl_full() {
    // Measured 0.0012.
    check(Case {
        name: "sphere-tsl-full",
        mode: Mode::TslFull,
        threshold: 0.005,
        shaded_as: Mode::TslFull,
        lit_level: Some(0),
        ..SPHERE
    });
}

// ---- the feedback level rule (m from the screen pass's own λ) ----

#[test]
fn plane_tsl_feedback() {
    // Oblique plane, 5 radii: m = 1 on both. Measured FLIP 0.0003.
    check(Case {
        name: "plane-tsl-feedback",
        distance: 5.0,
        mode: Mode::Tsl,
        rule: LevelRule::Feedback,
        threshold: 0.002,
        shaded_as: Mode::Tsl,
        lit_level: Some(1),
        ..BASE
    });
}

#[test]
fn sphere_tsl_feedback() {
    // Measured FLIP 0.0012.
    check(Case {
        name: "sphere-tsl-feedback",
        mode: Mode::Tsl,
        rule: LevelRule::Feedback,
        threshold: 0.005,
        shaded_as: Mode::Tsl,
        lit_level: Some(0),
        ..SPHERE
    });
}
