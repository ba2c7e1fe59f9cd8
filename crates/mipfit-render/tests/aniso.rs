//! Anisotropic GGX chains in the CPU renderer (SPEC §7): the anisotropy travels from the
//! parameter chain into every mode that shades the fitted lobes, the screen pass shades exactly
//! [`shade_aniso`] of the filtered texel, and the linear chain stays isotropic.

use glam::Vec3;
use mipfit_core::aniso::{Aniso, AnisoMap};
use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::{build_chain, Brdf, FitOptions, ParamChain};
use mipfit_mesh::builtin_mesh;
use mipfit_render::camera::Camera;
use mipfit_render::raster::Projected;
use mipfit_render::render::{render, screen_visibility, Material, Mode, RenderOptions, Scene};
use mipfit_render::shading::{default_ks, shade_aniso, shade_texel, Light, Surface};
use mipfit_render::texture::{has_anisotropy, lobe_chain, sample_filtered, Filter};
use std::sync::OnceLock;

/// A GGX chain of bumps, isotropic as fitted.
fn ggx_chain() -> &'static ParamChain {
    static CHAIN: OnceLock<ParamChain> = OnceLock::new();
    CHAIN.get_or_init(|| {
        let level0 = lobe_map(&Pattern::Bumps { period: 8.0 }, 64, 64, 64.0, 1.0);
        let opts = FitOptions {
            brdf: Brdf::Ggx,
            ..FitOptions::default()
        };
        build_chain(&level0, &opts, &|_| {}).0
    })
}

/// `chain` with every level's texels anisotropic: a direction turning with the texel index
/// (so filtering blends different directions) and strength 0.4–0.8.
fn with_anisotropy(chain: &ParamChain) -> ParamChain {
    let mut c = chain.clone();
    c.aniso = Some(
        c.levels
            .iter()
            .map(|l| AnisoMap {
                width: l.width,
                height: l.height,
                texels: (0..l.lobes.len())
                    .map(|k| {
                        let a = 0.3 + 0.05 * (k % 17) as f32;
                        Aniso {
                            d: [a.cos(), a.sin()],
                            s: 0.4 + 0.4 * ((k % 5) as f32 / 4.0),
                        }
                    })
                    .collect(),
            })
            .collect(),
    );
    c
}

fn scene(chain: &ParamChain) -> Scene {
    let lights = vec![
        Light {
            direction: Vec3::new(0.3, 0.4, 1.0).normalize(),
            intensity: 1.0,
        },
        Light {
            direction: Vec3::new(-0.6, 0.1, 0.8).normalize(),
            intensity: 0.5,
        },
    ];
    Scene::new(
        builtin_mesh("plane").expect("built-in mesh"),
        Material::new(chain, mipfit_core::distant::DEFAULT_TOLERANCE),
        lights,
        Surface {
            ks: default_ks(Brdf::Ggx),
            ..Surface::default()
        },
    )
}

fn camera(scene: &Scene, distance: f32, size: u32) -> Camera {
    let (c, r) = scene.mesh.bounding_sphere();
    let mut cam = Camera::framing(c, r, distance, size, size);
    cam.pan = [0.31, -0.17];
    cam
}

#[test]
fn the_renderers_lobe_chain_carries_the_anisotropy_of_every_level() {
    let iso = ggx_chain();
    let aniso = with_anisotropy(iso);
    let (a, i) = (lobe_chain(&aniso), lobe_chain(iso));
    assert!(has_anisotropy(&a) && !has_anisotropy(&i));
    for (l, (la, li)) in a.levels.iter().zip(&i.levels).enumerate() {
        let map = &aniso.aniso.as_ref().unwrap()[l];
        for (k, (ta, ti)) in la.texels.iter().zip(&li.texels).enumerate() {
            assert_eq!(
                ta[..5],
                ti[..5],
                "level {l} texel {k}: the five lobe channels"
            );
            let want = map.texels[k];
            assert_eq!(
                ta[5..],
                [want.d[0], want.d[1], want.s],
                "level {l} texel {k}"
            );
            assert_eq!(ti[5..], [1.0, 0.0, 0.0], "level {l} texel {k}: isotropic");
        }
    }
    // Only GGX has anisotropic lobes: a Blinn-Phong chain's maps are not read.
    let mut bp = aniso.clone();
    bp.info.brdf = Brdf::BlinnPhong;
    assert!(!has_anisotropy(&lobe_chain(&bp)));
}

/// Every mode that shades the fitted lobes renders an anisotropic chain differently from the
/// same chain without its anisotropy; `screen-linear` (the linear chain) does not change.
#[test]
fn anisotropy_changes_every_mode_that_shades_the_fitted_chain() {
    let (iso, aniso) = (scene(ggx_chain()), scene(&with_anisotropy(ggx_chain())));
    for (mode, distance) in [
        (Mode::ScreenFitted, 1.5),
        (Mode::ScreenFitted, 6.0),
        (Mode::Tsl, 1.5),
        (Mode::Tsl, 4.0),
        (Mode::TslFull, 3.0),
        (Mode::Reference, 2.0),
        (Mode::ScreenLinear, 2.0),
    ] {
        let opts = RenderOptions {
            mode,
            spp: 4,
            ..Default::default()
        };
        let cam = camera(&iso, distance, 64);
        let (a, b) = (
            render(&aniso, &cam, &opts).unwrap(),
            render(&iso, &cam, &opts).unwrap(),
        );
        assert_eq!(a.stats.shaded_as, b.stats.shaded_as);
        let covered = a.covered.iter().filter(|&&c| c).count();
        assert!(
            covered > 200,
            "{mode} at {distance}: the plane is on screen"
        );
        let differ = a
            .image
            .pixels
            .iter()
            .zip(&b.image.pixels)
            .zip(&a.covered)
            .filter(|((p, q), &c)| c && (p[0] - q[0]).abs() > 1e-4 * q[0].abs().max(1e-3))
            .count();
        if mode == Mode::ScreenLinear {
            assert_eq!(
                a.image.pixels, b.image.pixels,
                "the linear chain is isotropic"
            );
        } else {
            assert!(
                differ * 2 > covered,
                "{mode} at {distance}: only {differ} of {covered} pixels changed"
            );
        }
    }
}

/// `screen-fitted` shades, at every covered pixel, exactly [`shade_aniso`] of the texel the
/// sampler filters there (`[nx, ny, nz, k, ρ, d_x, d_y, s]`, trilinear or anisotropic), summed
/// over the lights: at magnification (level 0), in between, and minified.
#[test]
fn screen_fitted_shades_the_filtered_anisotropic_texel() {
    let s = scene(&with_anisotropy(ggx_chain()));
    let chain = &s.material.fitted;
    for (distance, aniso) in [(1.2f32, 1u32), (3.0, 1), (3.0, 8), (9.0, 1)] {
        let cam = camera(&s, distance, 40);
        let filter = Filter::from_aniso(aniso);
        let opts = RenderOptions {
            mode: Mode::ScreenFitted,
            filter,
            ..Default::default()
        };
        let frame = render(&s, &cam, &opts).unwrap();
        let projected = Projected::new(&s.mesh, &cam).unwrap();
        let visibility = screen_visibility(&s, &projected);
        let mut checked = 0;
        for (i, px) in visibility.iter().enumerate() {
            let Some(p) = px else {
                assert!(!frame.covered[i]);
                continue;
            };
            let (texel, _) = sample_filtered(chain, p.uv, &p.d, filter);
            assert!(texel[7] > 0.0, "every texel is anisotropic");
            let v = p
                .frame
                .to_tangent((cam.eye - p.pos).normalize_or(p.frame.n));
            let want: f32 = s
                .lights
                .iter()
                .map(|l| {
                    let l_t = p.frame.to_tangent(l.direction);
                    let a = shade_aniso(&texel, l_t, v, l.intensity, &s.surface);
                    assert_eq!(
                        a,
                        shade_texel(Brdf::Ggx, &texel, l_t, v, l.intensity, &s.surface)
                    );
                    a
                })
                .fold(0.0, |acc, x| acc + x);
            assert_eq!(frame.image.pixels[i][0], want, "pixel {i} at {distance}");
            checked += 1;
        }
        assert!(checked > 50, "{checked} pixels at {distance}");
        if distance < 1.5 {
            assert_eq!(frame.stats.finest_level_read, Some(0), "magnified: level 0");
        }
    }
}

/// `shade_texel` of an isotropic texel is `shade` of its five channels, to the bit, for both
/// models: isotropic renders are unchanged by the wider texel.
#[test]
fn isotropic_texels_shade_as_before() {
    let l = Vec3::new(0.3, 0.4, 1.0).normalize();
    let v = Vec3::new(-0.2, 0.1, 1.0).normalize();
    let surface = Surface::default();
    for brdf in [Brdf::BlinnPhong, Brdf::Ggx] {
        for (k, n) in [[0.1f32, 0.05, 0.99], [0.3, -0.2, 0.9], [0.0, 0.0, 1.0]]
            .into_iter()
            .enumerate()
        {
            let value = if brdf == Brdf::Ggx {
                0.3 + 0.1 * k as f32
            } else {
                40.0
            };
            let five = [n[0], n[1], n[2], 0.9, value];
            let eight = [n[0], n[1], n[2], 0.9, value, 1.0, 0.0, 0.0];
            let want = mipfit_render::shading::shade(brdf, &five, l, v, 1.0, &surface);
            assert_eq!(shade_texel(brdf, &eight, l, v, 1.0, &surface), want);
        }
    }
}
