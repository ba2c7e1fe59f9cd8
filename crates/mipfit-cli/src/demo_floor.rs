//! The demo's floor (`OUT/report-floor/`): the demo's stripes as GGX lobes on the built-in
//! `floor` (one texture repeat per unit, 16 × 48 units) seen at a grazing angle, so that one
//! frame recedes to the horizon and reads every MIP level. Side by side, as engines sample a
//! chain (`screen-*` modes, trilinear): the GGX linear chain (box-filtered normals and
//! perceptual roughness, what engines do by default), the GGX vMF chain (`α'² = α² + 2/κ`,
//! Karis 2018, current Filament), mipfit's fitted chain and the same chain with anisotropic
//! lobes (`--lobe aniso`: KHR_materials_anisotropy's direction and strength per texel, fitted
//! by [`mipfit_core::aniso::fit_anisotropy`] in `cmd_demo`), against the supersampled Cook–Torrance
//! reference, over a sub-pixel pan (shimmer). `close-ups.png` magnifies the far
//! band below the horizon, where linear mips stay "too shiny and wet".
//!
//! Texture-space lighting is not part of it: every tile maps to the same texels, so the
//! patent's texture-space pass has no unique layout to shade (the Spot report shows it).

use crate::cmd_compare::{compare_with_progress, summary_table};
use crate::exit::Fail;
use crate::progress::note;
use mipfit_core::{build_chain, Brdf, FitOptions, Method, Named, ParamChain};
use mipfit_mesh::{builtin_mesh, FLOOR_TILES};
use mipfit_render::image::Image;
use mipfit_render::render::{Material, Mode, RenderOptions, Scene};
use mipfit_render::shading::{default_ks, Light, Surface, DEFAULT_KD};
use mipfit_report::compare::{write_comparison, Animation, CameraPath, Comparison, Variant};
use std::path::Path;

/// The camera: just outside the floor's bounding sphere (in radii), pitched down by
/// [`PITCH_DEG`] over the near edge, looking along `−Z`.
pub const DISTANCE: f32 = 1.02;
/// Degrees above the floor's plane, seen from the floor's centre: the eye is about 2.7 units
/// above the floor, which it sees from about 8 units ahead to its far edge 50 units away.
pub const PITCH_DEG: f32 = 6.0;
/// Vertical field of view, degrees (the image is twice as wide as high).
pub const FOV_DEG: f32 = 24.0;
/// Direction towards the light (world): ahead of the camera, 4° above the horizon, so that the
/// mirror direction of the view meets it in the far half of the floor.
pub const LIGHT: [f32; 3] = [0.0, 0.07, -1.0];
/// The light's intensity: Cook–Torrance at grazing angles (Fresnel towards 1, `1/(4 N·L N·V)`)
/// peaks far above 1, and a display clamps what a highlight shows; at 0.25 the reference's
/// highlight stays mostly below 1.
pub const LIGHT_INTENSITY: f32 = 0.25;
/// Anisotropic filtering of the screen modes, as engines set it for floors.
pub const ANISO: u32 = 16;
/// Sub-samples per reference pixel: far pixels cover hundreds of texels.
pub const REFERENCE_SPP: u32 = 256;
/// Frames of the pan (shimmer).
pub const FRAMES: u32 = 6;
/// Magnification of the close-ups.
pub const ZOOM: u32 = 4;

/// Labels of the variants, in order: the reference, then what a viewer would compare.
pub const LABELS: [&str; 5] = ["reference", "linear", "vmf", "mipfit", "mipfit-aniso"];

/// Renders the floor comparison of `fitted` (the demo's GGX chain, isotropic) beside the GGX
/// vMF chain of its level 0 and `aniso` (`fitted` with anisotropic lobes) into `dir`, and
/// returns the comparison.
pub fn render_floor(
    dir: &Path,
    fitted: &ParamChain,
    aniso: &ParamChain,
    size: (u32, u32),
    quiet: bool,
) -> Result<Comparison, Fail> {
    assert_eq!(fitted.info.brdf, Brdf::Ggx, "the floor shows a GGX chain");
    let vmf_options = FitOptions {
        brdf: Brdf::Ggx,
        method: Method::Vmf,
        ..FitOptions::default()
    };
    let vmf: ParamChain = build_chain(&fitted.levels[0], &vmf_options, &|_| {}).0;
    assert!(
        fitted.aniso.is_none() && aniso.aniso.is_some(),
        "the floor's mipfit chain is isotropic, its mipfit-aniso chain anisotropic"
    );
    let tolerance = mipfit_core::distant::DEFAULT_TOLERANCE;
    let mesh = builtin_mesh("floor").expect("built-in floor");
    let lights = vec![Light {
        direction: glam::Vec3::from(LIGHT).normalize(),
        intensity: LIGHT_INTENSITY,
    }];
    let surface = Surface {
        kd: DEFAULT_KD,
        ks: default_ks(Brdf::Ggx),
        ..Surface::default()
    };
    let scene = Scene::new(
        mesh.clone(),
        Material::new(fitted, tolerance),
        lights.clone(),
        surface,
    );
    let vmf_scene = Scene::new(
        mesh.clone(),
        Material::new(&vmf, tolerance),
        lights.clone(),
        surface,
    );
    let aniso_scene = Scene::new(mesh, Material::new(aniso, tolerance), lights, surface);
    let base = RenderOptions {
        spp: REFERENCE_SPP,
        filter: mipfit_render::texture::Filter::from_aniso(ANISO),
        ..RenderOptions::default()
    };
    let variant = |label: &str, mode: Mode, scene: usize| Variant {
        label: label.to_string(),
        options: RenderOptions { mode, ..base },
        scene,
    };
    let variants = vec![
        variant(LABELS[0], Mode::Reference, 0),
        variant(LABELS[1], Mode::ScreenLinear, 0),
        variant(LABELS[2], Mode::ScreenFitted, 1),
        variant(LABELS[3], Mode::ScreenFitted, 0),
        variant(LABELS[4], Mode::ScreenFitted, 2),
    ];
    let path = CameraPath {
        distances: vec![DISTANCE],
        frames: FRAMES,
        pan_step: [0.25, 0.125],
        pan: [0.0, 0.0],
        orbit: [0.0, PITCH_DEG],
        fov_y_deg: FOV_DEG,
    };
    note(
        quiet,
        "demo: rendering the floor: GGX linear, vMF, mipfit and mipfit-aniso beside the reference…",
    );
    let c = compare_with_progress(
        &[&scene, &vmf_scene, &aniso_scene],
        &variants,
        &path,
        size,
        false,
        quiet,
    )?;
    let (w0, h0) = scene.material.size();
    let description = serde_json::json!({
        "mesh": "floor",
        "tiles": FLOOR_TILES,
        "texture": [w0, h0],
        "levels": scene.material.level_count(),
        "brdf": Brdf::Ggx.name(),
        "variants": {
            "reference": "Cook–Torrance (SPEC §7) of the level-0 texels, supersampled",
            "linear": "screen-linear: the GGX linear chain (box-filtered normals and perceptual roughness)",
            "vmf": "screen-fitted with the GGX vMF chain (α'² = α² + 2/κ, Karis 2018, current Filament)",
            "mipfit": "screen-fitted with mipfit's GGX chain",
            "mipfit-aniso": "screen-fitted with mipfit's GGX chain with anisotropic lobes (KHR_materials_anisotropy: direction and strength per texel)",
        },
        "size": [size.0, size.1],
        "fov_deg": FOV_DEG,
        "orbit": [0.0, PITCH_DEG],
        "distance_radii": DISTANCE,
        "light": LIGHT,
        "light_intensity": LIGHT_INTENSITY,
        "aniso": ANISO,
        "kd": surface.kd,
        "specular": surface.ks,
        "f0": surface.f0,
        "spp": REFERENCE_SPP,
    });
    let intro = vec![
        "mipfit demo: the floor. The demo's stripes as GGX lobes on a 16 × 48 unit floor (one texture repeat per unit), seen at a grazing angle so that one frame reads every MIP level; a light just above the horizon puts the highlight in the far half.".to_string(),
        "Side by side as an engine samples each chain (anisotropic filtering ×16, shaded per pixel): linear mips (box-filtered normals and perceptual roughness), vMF (α'² = α² + 2/κ), mipfit's fitted chain and the same chain with anisotropic lobes (KHR_materials_anisotropy), scored against the supersampled Cook–Torrance reference over a sub-pixel pan (shimmer). close-ups.png magnifies the band below the horizon.".to_string(),
        "The reference is the measure here. The figures against the shade-then-filter truth (RMSE/truth in the summary, truth_rmse and truth_shimmer in metrics.json) are not: that truth is texture-space lighting at level 0, and every tile of the floor shares the same texels, so each texel is lit for one tile's view and light only.".to_string(),
    ];
    let files = write_comparison(
        dir,
        &c,
        "mipfit demo: the floor (GGX)",
        intro,
        &description,
        Animation::Gif,
        true,
    )?;
    let close = close_ups(&c, ZOOM);
    mipfit_report::output::write_image(&dir.join("close-ups.png"), &close, true)?;
    mipfit_io::write_atomic(&dir.join("summary.txt"), summary_table(&c).as_bytes(), true)?;
    note(
        quiet,
        &format!("demo: floor report written to {}", files[3].display()),
    );
    Ok(c)
}

/// The far band of the first frame of every variant: from the horizon (the first row whose
/// middle half the floor covers) down an eighth of the image, the middle half of the columns,
/// magnified `zoom` times (nearest neighbour), labelled side by side.
pub fn close_ups(c: &Comparison, zoom: u32) -> Image {
    let frames = &c.frames[0];
    let reference = &frames[0][0];
    let (w, h) = (reference.width, reference.height);
    let (x0, cw) = (w / 4, (w / 2).max(1));
    let ch = (h / 8).max(1);
    let lit = |y: u32| {
        (x0..x0 + cw)
            .filter(|&x| reference.pixels[(y * w + x) as usize] != [0.0; 3])
            .count() as u32
    };
    let y0 = (0..h).find(|&y| 2 * lit(y) > cw).unwrap_or(0).min(h - ch);
    let crops: Vec<Image> = frames
        .iter()
        .map(|seq| {
            let img = &seq[0];
            let mut out = Image::filled(cw * zoom, ch * zoom, [0.0; 3]);
            for y in 0..ch * zoom {
                for x in 0..cw * zoom {
                    let src = (y0 + y / zoom) * w + x0 + x / zoom;
                    out.pixels[(y * cw * zoom + x) as usize] = img.pixels[src as usize];
                }
            }
            out
        })
        .collect();
    let panels: Vec<(&str, &Image)> = c
        .variants
        .iter()
        .zip(&crops)
        .map(|(v, i)| (v.label.as_str(), i))
        .collect();
    mipfit_report::output::side_by_side(&panels, 2)
}
