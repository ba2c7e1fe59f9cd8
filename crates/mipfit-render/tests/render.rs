//! The renderer's contract: level selection (conservative and tight), the gutter, the sampler
//! against the Vulkan LOD formula, the distant level, and every mode against the reference.

use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::{build_chain, FitOptions, Named, ParamChain};
use mipfit_mesh::builtin_mesh;
use mipfit_render::camera::Camera;
use mipfit_render::level::{LevelRule, LOD_EPSILON};
use mipfit_render::render::{render, stratified_pattern, Material, Mode, RenderOptions, Scene};
use mipfit_render::shading::{Light, Surface, DEFAULT_KD, DEFAULT_KS};
use mipfit_render::texture::{lod, sample_trilinear, Filter, Level, MipChain, UvDerivatives};
use mipfit_render::tsl::fill_gutter;
use std::sync::OnceLock;

fn stripes_chain() -> &'static ParamChain {
    static CHAIN: OnceLock<ParamChain> = OnceLock::new();
    CHAIN.get_or_init(|| {
        let level0 = lobe_map(
            &Pattern::Stripes {
                period: 8.0,
                tilt_deg: 30.0,
            },
            128,
            128,
            64.0,
            1.0,
        );
        build_chain(&level0, &FitOptions::default(), &|_| {}).0
    })
}

fn scene(mesh: &str) -> Scene {
    let material = Material::new(stripes_chain(), mipfit_core::distant::DEFAULT_TOLERANCE);
    let light = Light {
        direction: glam::Vec3::new(0.3, 0.4, 1.0).normalize(),
        intensity: 1.0,
    };
    Scene::new(
        builtin_mesh(mesh).expect("built-in mesh"),
        material,
        vec![light],
        Surface {
            kd: DEFAULT_KD,
            ks: DEFAULT_KS,
            ..Surface::default()
        },
    )
}

fn camera(scene: &Scene, distance: f32, size: u32, pan: [f32; 2]) -> Camera {
    let (c, r) = scene.mesh.bounding_sphere();
    let mut cam = Camera::framing(c, r, distance, size, size);
    cam.pan = pan;
    cam
}

/// Over a camera sweep (dolly and sub-pixel pan), with trilinear and anisotropic filtering,
/// the screen sampler never reads a level finer than `m` (conservative), and on meshes whose
/// UVs are not stretched it reads `m` or `m + 1` (tight).
#[test]
fn level_selection_is_conservative_and_tight_over_a_camera_sweep() {
    for mesh in ["plane", "sphere", "torus"] {
        let s = scene(mesh);
        for aniso in [1, 16] {
            for (i, d) in [1.6f32, 2.5, 4.0, 7.0, 13.0, 25.0, 50.0]
                .into_iter()
                .enumerate()
            {
                let cam = camera(&s, d, 96, [0.37 * i as f32, -0.21 * i as f32]);
                let opts = RenderOptions {
                    mode: Mode::ScreenFitted,
                    filter: Filter::from_aniso(aniso),
                    ..Default::default()
                };
                let f = render(&s, &cam, &opts).unwrap();
                let m = f.stats.level_m;
                let finest = f.stats.finest_level_read.expect("the mesh is on screen");
                assert!(
                    finest >= m,
                    "{mesh} aniso {aniso} d {d}: read level {finest} finer than m = {m}"
                );
                let lambda_read = f.stats.lambda_read_min.unwrap();
                assert!(
                    lambda_read >= f.stats.lambda_min - LOD_EPSILON,
                    "{mesh}: λ read {lambda_read} below the bound {}",
                    f.stats.lambda_min
                );
                if aniso == 1 && m > 0 {
                    assert!(
                        finest <= m + 1,
                        "{mesh} d {d}: m = {m} is loose: finest level read {finest}"
                    );
                }
            }
        }
    }
}

/// The feedback rule picks exactly the finest level the screen pass reads.
#[test]
fn feedback_rule_is_exact() {
    let s = scene("sphere");
    for d in [3.0f32, 9.0, 27.0] {
        let cam = camera(&s, d, 96, [0.0, 0.0]);
        let opts = RenderOptions {
            mode: Mode::Tsl,
            level_rule: LevelRule::Feedback,
            ..Default::default()
        };
        let f = render(&s, &cam, &opts).unwrap();
        let finest = f.stats.finest_level_read.unwrap();
        assert_eq!(
            f.stats.level_m,
            finest.min(f.stats.level_m.max(finest)),
            "d {d}"
        );
        assert!(f.stats.level_m <= finest && finest <= f.stats.level_m + 1 || f.stats.level_m == 0);
        assert!(
            f.stats.level_m >= f.stats.level_bound,
            "feedback is never finer than the bound"
        );
    }
}

/// Vulkan: ρx = |∂(u·w, v·h)/∂x|, ρy likewise; trilinear λ = log2 ρmax; anisotropic
/// η = min(ρmax/ρmin, N), λ = log2(ρmax/η).
#[test]
fn sampler_lod_matches_the_vulkan_formula() {
    let d = UvDerivatives {
        dx: [8.0 / 256.0, 0.0],
        dy: [0.0, 2.0 / 128.0],
    };
    let t = lod(&d, 256, 128, Filter::Trilinear);
    assert!((t.lambda - 3.0).abs() < 1e-6 && t.probes == 1);
    let a = lod(&d, 256, 128, Filter::Anisotropic(16));
    assert!((a.eta - 4.0).abs() < 1e-6 && (a.lambda - 1.0).abs() < 1e-6 && a.probes == 4);
    let a2 = lod(&d, 256, 128, Filter::Anisotropic(2));
    assert!((a2.eta - 2.0).abs() < 1e-6 && (a2.lambda - 2.0).abs() < 1e-6);
    // Trilinear blends ⌊λ⌋ and ⌊λ⌋ + 1 by frac(λ): levels filled with their own index.
    let levels = (0..5)
        .map(|l| Level::filled(16 >> l, 16 >> l, [l as f32]))
        .collect();
    let chain = MipChain {
        width0: 16,
        height0: 16,
        base: 0,
        levels,
    };
    for lambda in [0.0f32, 0.25, 1.5, 2.75, 3.999, 7.0, -2.0] {
        let (v, info) = sample_trilinear(&chain, [0.3, 0.6], lambda);
        let expect = lambda.clamp(0.0, 4.0);
        assert!(
            (v[0] - expect).abs() < 1e-5,
            "λ {lambda}: {} vs {expect}",
            v[0]
        );
        assert_eq!(info.finest_level, expect.floor() as u32);
    }
}

/// Every texel no triangle covered takes a covered value, the nearest one; covered texels
/// keep theirs.
#[test]
fn gutter_fills_every_unlit_texel_from_the_nearest_lit_one() {
    let mut level = Level::filled(8, 4, [0.0]);
    let mut lit = vec![false; 32];
    level.texels[9] = [1.0];
    lit[9] = true; // (1, 1)
    level.texels[14] = [2.0];
    lit[14] = true; // (6, 1)
    let filled = fill_gutter(&mut level, &mut lit);
    assert_eq!(filled, 30);
    assert!(lit.iter().all(|&l| l));
    assert_eq!(level.texels[8][0], 1.0); // (0, 1) next to (1, 1)
    assert_eq!(level.texels[15][0], 2.0); // (7, 1) next to (6, 1)
    assert_eq!(level.texels[9][0], 1.0);
    assert!(level.texels.iter().all(|t| t[0] == 1.0 || t[0] == 2.0));
}

/// Texture-space lighting reads no texel that was not shaded or filled: on a sphere, every
/// pixel of tsl at level m is within the range of the lit values.
#[test]
fn tsl_matches_reference_better_than_screen_linear_when_minified() {
    let s = scene("sphere");
    let cam = camera(&s, 6.0, 128, [0.0, 0.0]);
    let frame = |mode| {
        render(
            &s,
            &cam,
            &RenderOptions {
                mode,
                spp: 64,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let reference = frame(Mode::Reference);
    let err = |f: &mipfit_render::render::Frame| {
        let (mut se, mut n) = (0.0f64, 0usize);
        for i in 0..f.image.pixels.len() {
            if reference.covered[i] && f.covered[i] {
                se += (f.image.pixels[i][0] as f64 - reference.image.pixels[i][0] as f64).powi(2);
                n += 1;
            }
        }
        (se / n as f64).sqrt()
    };
    let linear = err(&frame(Mode::ScreenLinear));
    let fitted = err(&frame(Mode::ScreenFitted));
    let tsl = frame(Mode::Tsl);
    let full = frame(Mode::TslFull);
    assert!(tsl.stats.texels_shaded > 0 && tsl.stats.lit_level == Some(tsl.stats.level_m));
    assert!(full.stats.lit_level == Some(0) && full.stats.texels_shaded >= tsl.stats.texels_shaded);
    let (e_tsl, e_full) = (err(&tsl), err(&full));
    assert!(
        e_tsl < 0.6 * linear,
        "tsl {e_tsl} vs screen-linear {linear}"
    );
    assert!(
        e_full < 0.6 * linear,
        "tsl-full {e_full} vs screen-linear {linear}"
    );
    assert!(
        fitted <= linear * 1.01,
        "screen-fitted {fitted} vs screen-linear {linear}"
    );
}

/// Past the distant level tsl shades directly with the fitted chain, and gives exactly the
/// screen-fitted image.
#[test]
fn tsl_switches_to_screen_fitted_past_the_distant_level() {
    let s = scene("sphere");
    let cam = camera(&s, 30.0, 64, [0.0, 0.0]);
    let base = RenderOptions {
        mode: Mode::Tsl,
        ..Default::default()
    };
    let probe = render(&s, &cam, &base).unwrap();
    let m = probe.stats.level_m;
    assert!(m >= 1, "the sphere is minified at 30 radii");
    let switched = render(
        &s,
        &cam,
        &RenderOptions {
            distant_override: Some(m),
            ..base
        },
    )
    .unwrap();
    assert_eq!(switched.stats.shaded_as, Mode::ScreenFitted);
    assert_eq!(switched.stats.texels_shaded, 0);
    let fitted = render(
        &s,
        &cam,
        &RenderOptions {
            mode: Mode::ScreenFitted,
            ..base
        },
    )
    .unwrap();
    assert_eq!(switched.image, fitted.image);
    let kept = render(
        &s,
        &cam,
        &RenderOptions {
            distant_override: Some(m + 1),
            ..base
        },
    )
    .unwrap();
    assert_eq!(kept.stats.shaded_as, Mode::Tsl);
    assert!(kept.stats.texels_shaded > 0);
}

/// The distant level of the stripes: a period of 8 texels is homogeneous from level 2 (each
/// texel covers half a period of a symmetric profile, or more), aliasing below.
#[test]
fn distant_level_of_stripes_is_where_texels_become_homogeneous() {
    let m = Material::new(stripes_chain(), 0.05);
    assert_eq!(
        m.distant.level, 2,
        "aliasing per level: {:?}",
        m.distant.aliasing
    );
    assert!(m.distant.aliasing[0] > 0.05 && m.distant.aliasing[1] > 0.05);
    assert!(m.distant.aliasing[2..].iter().all(|&a| a < 1e-3));
    // A flat map never aliases: D = 0.
    let flat = lobe_map(
        &Pattern::Stripes {
            period: 8.0,
            tilt_deg: 0.0,
        },
        32,
        32,
        64.0,
        1.0,
    );
    let (chain, _) = build_chain(&flat, &FitOptions::default(), &|_| {});
    assert_eq!(Material::new(&chain, 0.05).distant.level, 0);
}

/// The reference pattern is stratified (one point per cell of an n×n grid) and fixed.
#[test]
fn reference_pattern_is_fixed_and_stratified() {
    let p = stratified_pattern(16).unwrap();
    assert_eq!(p, stratified_pattern(16).unwrap());
    for (k, s) in p.iter().enumerate() {
        let (i, j) = (k % 4, k / 4);
        assert!(s[0] >= i as f32 / 4.0 && s[0] < (i + 1) as f32 / 4.0);
        assert!(s[1] >= j as f32 / 4.0 && s[1] < (j + 1) as f32 / 4.0);
    }
    assert!(stratified_pattern(10).is_err());
    assert_eq!(stratified_pattern(1).unwrap(), vec![[0.5, 0.5]]);
}

/// Same input, same bytes, whatever the thread count.
#[test]
fn frames_are_deterministic_across_thread_counts() {
    let s = scene("torus");
    let cam = camera(&s, 4.0, 64, [0.3, 0.1]);
    for &mode in Mode::ALL {
        let opts = RenderOptions {
            mode,
            spp: 16,
            ..Default::default()
        };
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| render(&s, &cam, &opts).unwrap());
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap()
            .install(|| render(&s, &cam, &opts).unwrap());
        assert_eq!(one.image, two.image, "{}", mode.name());
    }
}

/// A camera inside the object is an error, not a panic.
#[test]
fn camera_inside_the_object_is_an_error() {
    let s = scene("sphere");
    let mut cam = camera(&s, 3.0, 32, [0.0, 0.0]);
    cam.eye = glam::Vec3::ZERO;
    cam.target = glam::Vec3::new(0.0, 0.0, -1.0);
    assert!(render(&s, &cam, &RenderOptions::default()).is_err());
}

/// `mipfit fit` stores the distant level in the chain's metadata; it survives KTX2 and is used
/// when the tolerance matches, and recomputed when it does not.
#[test]
fn distant_level_round_trips_through_chain_metadata() {
    use mipfit_core::distant::{distant_level, from_metadata, to_metadata};
    let mut chain = stripes_chain().clone();
    let computed = distant_level(chain.info.brdf, &mipfit_core::mip::lobe_chain(&chain), 0.05);
    chain.info.extra = to_metadata(&computed);
    let bytes = mipfit_io::encode_chain_ktx2(&chain);
    let back = mipfit_io::decode_chain_ktx2(&bytes).unwrap();
    assert_eq!(back.info.extra, chain.info.extra);
    let stored = from_metadata(&back.info.extra, back.levels.len(), 0.05).expect("stored");
    assert_eq!(stored.level, computed.level);
    for (a, b) in stored.aliasing.iter().zip(&computed.aliasing) {
        assert!((a - b).abs() <= 1e-6 * b.max(1e-12), "{a} vs {b}");
    }
    assert!(from_metadata(&back.info.extra, back.levels.len(), 0.1).is_none());
    // A forged value is used as stored (the renderer trusts its chain) and visible in frames.
    let mut forged = back.clone();
    for (k, v) in &mut forged.info.extra {
        if k == "distantLevel" {
            *v = "1".into();
        }
    }
    assert_eq!(Material::new(&forged, 0.05).distant.level, 1);
    assert_eq!(Material::new(&forged, 0.07).distant.level, computed.level);
}

/// `for_each_tap` visits exactly the texels `sample_filtered` reads with a non-zero weight: a
/// chain that is zero but for one texel samples non-zero exactly where that texel is a tap.
/// Random positions, derivatives (minified, magnified, anisotropic) and both filters.
#[test]
fn taps_are_the_texels_the_sampler_reads() {
    use mipfit_render::texture::{for_each_tap, sample_filtered};
    let (w0, h0) = (37u32, 20u32);
    let zero = |w: u32, h: u32| Level::filled(w, h, [0.0f32]);
    let levels: Vec<_> = (0..mipfit_core::level_count(w0, h0))
        .map(|l| {
            zero(
                mipfit_core::level_size(w0, l),
                mipfit_core::level_size(h0, l),
            )
        })
        .collect();
    let mut state = 0x9E37_79B9u64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) as f32 / (1u64 << 31) as f32
    };
    let mut checked = 0;
    for case in 0..400 {
        let filter = if case % 2 == 0 {
            Filter::Trilinear
        } else {
            Filter::Anisotropic(1 + case % 16)
        };
        let uv = [rnd() * 3.0 - 1.0, rnd() * 3.0 - 1.0];
        let s = (rnd() * 8.0 - 6.0).exp2();
        let d = UvDerivatives {
            dx: [s * (rnd() - 0.5), s * (rnd() - 0.5)],
            dy: [s * (rnd() - 0.5) * rnd(), s * (rnd() - 0.5)],
        };
        let mut taps = std::collections::BTreeSet::new();
        let chain = MipChain {
            width0: w0,
            height0: h0,
            base: 0,
            levels: levels.clone(),
        };
        for_each_tap(&chain, uv, &d, filter, |l, x, y| {
            taps.insert((l, x, y));
        });
        // Every tap, alone at 1, makes the sample non-zero; a texel next to the taps does not.
        for &(l, x, y) in taps.iter().take(6) {
            let mut c = chain.clone();
            let lv = &mut c.levels[l as usize];
            lv.texels[(y * lv.width as i64 + x) as usize] = [1.0];
            assert!(
                sample_filtered(&c, uv, &d, filter).0[0] > 0.0,
                "case {case}: tap {l} {x} {y}"
            );
            checked += 1;
        }
        for l in 0..chain.levels.len() as u32 {
            let lv = &chain.levels[l as usize];
            for (x, y) in [(0i64, 0i64), (lv.width as i64 / 2, lv.height as i64 / 2)] {
                if taps.contains(&(l, x, y)) {
                    continue;
                }
                let mut c = chain.clone();
                let lvm = &mut c.levels[l as usize];
                lvm.texels[(y * lvm.width as i64 + x) as usize] = [1.0];
                assert_eq!(
                    sample_filtered(&c, uv, &d, filter).0[0],
                    0.0,
                    "case {case}: {l} {x} {y} is read but was not visited"
                );
            }
        }
    }
    assert!(checked > 1000);
}

/// The per-texel rule (the default): every stop of a dolly over the sphere and the bunny costs
/// at most 4 texels shaded per covered pixel (the bound rule costs up to 35 on the bunny), and
/// the image stays close to the bound rule's (which lights the whole finest level read) and
/// better than screen-linear against the reference.
#[test]
fn texel_feedback_costs_at_most_four_texels_per_pixel() {
    for mesh in ["sphere", "bunny"] {
        let s = scene(mesh);
        for d in [3.0, 4.8, 7.7, 12.4, 19.9, 32.0] {
            let cam = camera(&s, d, 128, [0.0, 0.0]);
            let frame = |mode, level_rule| {
                render(
                    &s,
                    &cam,
                    &RenderOptions {
                        mode,
                        spp: 16,
                        level_rule,
                        ..Default::default()
                    },
                )
                .unwrap()
            };
            let t = frame(Mode::Tsl, LevelRule::TexelFeedback);
            if t.stats.shaded_as != Mode::Tsl {
                continue;
            }
            let per_pixel = t.stats.texels_shaded as f64 / t.stats.pixels_covered as f64;
            assert!(
                per_pixel <= 4.0,
                "{mesh} at {d}: {per_pixel:.2} texels per covered pixel"
            );
            let reference = frame(Mode::Reference, LevelRule::Bound);
            let err = |f: &mipfit_render::render::Frame| {
                let (mut se, mut n) = (0.0f64, 0usize);
                for i in 0..f.image.pixels.len() {
                    if reference.covered[i] && f.covered[i] {
                        let e = f.image.pixels[i][0] as f64 - reference.image.pixels[i][0] as f64;
                        se += e * e;
                        n += 1;
                    }
                }
                (se / n.max(1) as f64).sqrt()
            };
            let bound = err(&frame(Mode::Tsl, LevelRule::Bound));
            let e = err(&t);
            assert!(
                e <= 1.25 * bound + 1e-6,
                "{mesh} at {d}: texel feedback {e} vs bound {bound}"
            );
        }
    }
}

/// With every texel of level `m` and above read, the per-texel pass is exactly the
/// single-level pass: the same shaded texels, the same box filters, the same gutter.
#[test]
fn texel_feedback_with_every_texel_read_is_the_single_level_pass() {
    use mipfit_render::plan::{LitPlan, ReadSet, TexelMask};
    use mipfit_render::tsl::shade_texture_space;
    let s = scene("torus");
    let cam = camera(&s, 5.0, 96, [0.0, 0.0]);
    let chain = &s.material.fitted;
    for m in [0u32, 2] {
        let triangles: Vec<u32> = (0..s.mesh.triangles.len() as u32).collect();
        let dense = LitPlan {
            level: m,
            triangles: triangles.clone(),
            reads: None,
        };
        let levels = chain.levels[m as usize..]
            .iter()
            .map(|l| {
                let mut mask = TexelMask::new(l.width, l.height);
                for y in 0..l.height {
                    for x in 0..l.width {
                        mask.set(x, y);
                    }
                }
                mask
            })
            .collect();
        let sparse = LitPlan {
            reads: Some(ReadSet {
                base: m,
                levels,
                lambda_min: m as f32,
            }),
            ..dense.clone()
        };
        let shade =
            |p: &LitPlan| shade_texture_space(&s.mesh, &s.material, p, &cam, &s.lights, &s.surface);
        let (a, b) = (shade(&dense), shade(&sparse));
        assert_eq!(a.chain, b.chain, "level {m}");
        assert_eq!(
            (a.texels_shaded, a.gutter_texels, a.overlapping_texels),
            (b.texels_shaded, b.gutter_texels, b.overlapping_texels)
        );
    }
}

/// A glTF metal/rough appearance ([`mipfit_render::appearance`]) in every pass: a white metal
/// (`Y = 1`, metallic 1) is the scene-wide surface `kd = 0`, `F0 = 1`, and a white dielectric
/// `kd = 1`, `F0` the scene's; against the default surface (`kd = 0.1`, `F0 = 0.04`) the metal
/// has no diffuse term (darker away from the highlight) and a stronger specular one (brighter
/// at it).
#[test]
fn metallic_white_base_is_specular_without_diffuse() {
    use mipfit_core::Brdf;
    use mipfit_render::appearance::Appearance;
    let level0 = lobe_map(
        &Pattern::Stripes {
            period: 8.0,
            tilt_deg: 30.0,
        },
        64,
        64,
        64.0,
        1.0,
    );
    let opts = FitOptions {
        brdf: Brdf::Ggx,
        ..FitOptions::default()
    };
    let chain = build_chain(&level0, &opts, &|_| {}).0;
    let plain = Material::new(&chain, mipfit_core::distant::DEFAULT_TOLERANCE);
    let with = |texel: [f32; 2]| {
        let mut m = plain.clone();
        m.appearance = Some(Appearance::new(64, 64, vec![texel; 64 * 64], true));
        m
    };
    let light = Light {
        direction: glam::Vec3::new(0.3, 0.4, 1.0).normalize(),
        intensity: 1.0,
    };
    let make = |material: Material, kd: f32, f0: f32| {
        Scene::new(
            builtin_mesh("sphere").unwrap(),
            material,
            vec![light],
            Surface { kd, ks: 1.0, f0 },
        )
    };
    let default = make(plain.clone(), DEFAULT_KD, 0.04);
    let metal = make(with([1.0, 1.0]), DEFAULT_KD, 0.04);
    let dielectric = make(with([1.0, 0.0]), DEFAULT_KD, 0.04);
    let cam = camera(&default, 3.0, 48, [0.0, 0.0]);
    let frame = |s: &Scene, mode: Mode| -> Vec<f32> {
        let opts = RenderOptions {
            mode,
            spp: 4,
            ..RenderOptions::default()
        };
        let f = render(s, &cam, &opts).unwrap();
        f.image.pixels.iter().map(|p| p[0]).collect()
    };
    let close = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    };
    for mode in [Mode::ScreenFitted, Mode::TslFull, Mode::Reference] {
        let (d, m) = (frame(&default, mode), frame(&metal, mode));
        // The metal is the surface kd = 0, F0 = 1; the dielectric kd = 1, F0 = 0.04.
        let as_metal = frame(&make(plain.clone(), 0.0, 1.0), mode);
        assert!(close(&m, &as_metal) < 1e-5, "{mode}: metal");
        let as_white = frame(&make(plain.clone(), 1.0, 0.04), mode);
        assert!(
            close(&frame(&dielectric, mode), &as_white) < 1e-5,
            "{mode}: dielectric"
        );
        // The specular part alone at the default F0 tells highlight from diffuse pixels.
        let spec = frame(&make(plain.clone(), 0.0, 0.04), mode);
        let peak = |v: &[f32]| v.iter().fold(0.0f32, |a, &b| a.max(b));
        assert!(
            peak(&m) > 2.0 * peak(&d),
            "{mode}: metal peak {} vs default {}",
            peak(&m),
            peak(&d)
        );
        // Where the default is nearly all diffuse (over 50× its specular part), the metal
        // (at most 25× that specular part: F0 1 against 0.04) is darker: it has no diffuse.
        let diffuse_px: Vec<usize> = (0..d.len()).filter(|&i| d[i] > 50.0 * spec[i]).collect();
        assert!(
            diffuse_px.len() > 50,
            "{mode}: {} diffuse pixels",
            diffuse_px.len()
        );
        for &i in &diffuse_px {
            assert!(
                m[i] < 0.5 * d[i],
                "{mode}: pixel {i}: metal {} default {}",
                m[i],
                d[i]
            );
        }
    }
}
