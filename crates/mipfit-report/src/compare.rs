//! `mipfit compare`: every mode on one camera path — a dolly from near to far with a sub-pixel
//! pan at each stop — scored against `reference`: error, shimmer and cost against distance.
//!
//! Each variant is also scored against the **shade-then-filter truth** of SPEC §8: level 0 lit
//! in texture space and MIP-mapped with the box filter, sampled with *that variant's* sampler
//! (`tsl-full` with the variant's filter; [`truth_options`]). Its difference from a variant is
//! only the non-linearity MIP fitting is about; the box-supersampled `reference` also differs
//! from every sampler by the reconstruction filter, which no chain can fix.
//!
//! Metrics are taken over the pixels that every frame of the stop covers fully (all
//! `reference` sub-samples see the mesh, and the screen modes' pixel centres do): silhouette
//! anti-aliasing, which no mode is about, does not count. Outside that mask both images are set
//! to black, and each mean is taken over the masked pixels only (`mean_all · N_all / N_mask`,
//! exact for RMSE and shimmer, whose masked-out terms are zero; for FLIP, whose filters reach a
//! few pixels across the mask's border, it is the same normalization).

use crate::metrics::{flip, rmse, shimmer, temporal_change};
use mipfit_core::Named;
use mipfit_render::camera::Camera;
use mipfit_render::image::Image;
use mipfit_render::render::{Frame, Mode, RenderOptions, Scene};

/// The camera path of a comparison.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraPath {
    /// Stops, in bounding-sphere radii from the centre.
    pub distances: Vec<f32>,
    /// Frames per stop (≥ 2 for shimmer).
    pub frames: u32,
    /// Image shift between consecutive frames, pixels.
    pub pan_step: [f32; 2],
    /// Pan of the first frame, pixels.
    pub pan: [f32; 2],
    /// Camera orbit `[yaw, pitch]` in degrees ([`Camera::orbiting`]).
    pub orbit: [f32; 2],
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
}

/// A geometric dolly of `stops` distances from `near` to `far`.
pub fn dolly(near: f32, far: f32, stops: u32) -> Vec<f32> {
    if stops <= 1 {
        return vec![near];
    }
    (0..stops)
        .map(|i| near * (far / near).powf(i as f32 / (stops - 1) as f32))
        .collect()
}

/// One renderer configuration of a comparison: a label, its options and which of the
/// comparison's scenes it renders (the scenes share the mesh and camera path and differ in the
/// material, e.g. a baseline's chain rendered as `screen-fitted`).
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub label: String,
    pub options: RenderOptions,
    /// Index into the scenes given to [`run_comparison`] (0: the first).
    pub scene: usize,
}

impl Variant {
    /// The variant of `mode` with `base` options, labelled by the mode's name.
    pub fn of(mode: Mode, base: &RenderOptions) -> Variant {
        Variant {
            label: mode.name().to_string(),
            options: RenderOptions { mode, ..*base },
            scene: 0,
        }
    }
}

/// One variant at one stop.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StopResult {
    pub label: String,
    pub mode: Mode,
    pub distance: f32,
    /// What was rendered (`tsl` reports `screen-fitted` past the distant level).
    pub shaded_as: Mode,
    pub level_m: u32,
    pub lit_level: Option<u32>,
    pub distant_level: u32,
    pub finest_level_read: Option<u32>,
    /// Mean over the stop's frames, masked (module doc).
    pub rmse: f64,
    #[serde(serialize_with = "crate::metrics::serialize_finite")]
    pub psnr: f64,
    pub flip: f64,
    /// [`crate::metrics::shimmer`] against the reference sequence, masked.
    pub shimmer: f64,
    /// RMSE against the shade-then-filter truth of this variant's sampler (module doc),
    /// masked like [`StopResult::rmse`].
    pub truth_rmse: f64,
    /// [`crate::metrics::shimmer`] against the truth's sequence, masked.
    pub truth_shimmer: f64,
    /// [`crate::metrics::temporal_change`] of this mode's sequence, masked.
    pub temporal_change: f64,
    /// Mean per frame.
    pub texels_shaded: f64,
    pub pixels_covered: f64,
    /// `texels_shaded / pixels_covered`.
    pub texels_per_pixel: f64,
    /// BRDF evaluations on screen per covered pixel.
    pub screen_shades_per_pixel: f64,
    pub seconds: f64,
    /// Pixels in the metric mask.
    pub mask_pixels: u64,
}

/// A whole comparison.
#[derive(Clone, Debug)]
pub struct Comparison {
    pub variants: Vec<Variant>,
    pub path: CameraPath,
    /// `results[stop][variant]`.
    pub results: Vec<Vec<StopResult>>,
    /// `frames[stop][variant]`: every frame of the stop.
    pub frames: Vec<Vec<Vec<Image>>>,
}

/// The camera of frame `t` at stop `distance`.
pub fn path_camera(
    scene: &Scene,
    path: &CameraPath,
    distance: f32,
    t: u32,
    size: (u32, u32),
) -> Camera {
    let (c, r) = scene.mesh.bounding_sphere();
    let mut cam = Camera::orbiting(c, r, distance, path.orbit, size.0, size.1);
    cam.fov_y_deg = path.fov_y_deg;
    cam.pan = [
        path.pan[0] + path.pan_step[0] * t as f32,
        path.pan[1] + path.pan_step[1] * t as f32,
    ];
    cam
}

fn masked(img: &Image, mask: &[bool]) -> Image {
    Image {
        width: img.width,
        height: img.height,
        pixels: img
            .pixels
            .iter()
            .zip(mask)
            .map(|(p, &m)| if m { *p } else { [0.0; 3] })
            .collect(),
    }
}

/// The options of the shade-then-filter truth for a variant rendered with `o`: `tsl-full` (level
/// 0 lit, box-filtered, sampled) with the variant's sampler.
pub fn truth_options(o: &RenderOptions) -> RenderOptions {
    RenderOptions {
        mode: Mode::TslFull,
        distant_override: None,
        ..*o
    }
}

/// Renders every variant (the first must be a [`Mode::Reference`]) along `path` with
/// `render_frame` (the CPU [`mipfit_render::render::render`], or a GPU renderer), each in its
/// scene of `scenes` (the first sets the camera path), and scores them against the first.
/// `progress(done, total)` is called after every frame.
///
/// # Panics
/// If the first variant is not a reference or a variant's scene is not in `scenes`.
pub fn run_comparison<E>(
    scenes: &[&Scene],
    variants: &[Variant],
    path: &CameraPath,
    size: (u32, u32),
    render_frame: &mut dyn FnMut(&Scene, &Camera, &RenderOptions) -> Result<Frame, E>,
    progress: &dyn Fn(u64, u64),
) -> Result<Comparison, E> {
    assert_eq!(
        variants.first().map(|v| v.options.mode),
        Some(Mode::Reference),
        "the first variant is the reference"
    );
    assert!(
        variants.iter().all(|v| v.scene < scenes.len()),
        "every variant's scene is given"
    );
    let scene = scenes[0];
    // The truths: one per distinct (scene, sampler), taken from a variant that renders exactly
    // that, else rendered besides (`extra`).
    let mut truths: Vec<(usize, RenderOptions)> = Vec::new();
    let truth_of: Vec<usize> = variants
        .iter()
        .map(|v| {
            let key = (v.scene, truth_options(&v.options));
            truths.iter().position(|t| *t == key).unwrap_or_else(|| {
                truths.push(key);
                truths.len() - 1
            })
        })
        .collect();
    let rendered_by: Vec<Option<usize>> = truths
        .iter()
        .map(|t| variants.iter().position(|v| (v.scene, v.options) == *t))
        .collect();
    let extra = rendered_by.iter().filter(|r| r.is_none()).count();
    let total = (path.distances.len() * (variants.len() + extra)) as u64 * path.frames as u64;
    let mut done = 0;
    let mut results = Vec::new();
    let mut all_frames = Vec::new();
    for &distance in &path.distances {
        let mut frames: Vec<Vec<Frame>> = Vec::new();
        for variant in variants {
            let mut seq = Vec::new();
            for t in 0..path.frames {
                let cam = path_camera(scene, path, distance, t, size);
                seq.push(render_frame(scenes[variant.scene], &cam, &variant.options)?);
                done += 1;
                progress(done, total);
            }
            frames.push(seq);
        }
        // The truths no variant rendered, after the variants' frames.
        let mut truth_seq: Vec<usize> = Vec::with_capacity(truths.len());
        for (t, by) in truths.iter().zip(&rendered_by) {
            match by {
                Some(v) => truth_seq.push(*v),
                None => {
                    let mut seq = Vec::new();
                    for f in 0..path.frames {
                        let cam = path_camera(scene, path, distance, f, size);
                        seq.push(render_frame(scenes[t.0], &cam, &t.1)?);
                        done += 1;
                        progress(done, total);
                    }
                    truth_seq.push(frames.len());
                    frames.push(seq);
                }
            }
        }
        // The mask: covered fully in every frame of every mode and truth.
        let n = (size.0 * size.1) as usize;
        let mask: Vec<bool> = (0..n)
            .map(|p| frames.iter().all(|seq| seq.iter().all(|f| f.covered[p])))
            .collect();
        let mask_pixels = mask.iter().filter(|&&m| m).count() as u64;
        let scale = if mask_pixels > 0 {
            n as f64 / mask_pixels as f64
        } else {
            0.0
        };
        let images: Vec<Vec<Image>> = frames
            .iter()
            .map(|seq| seq.iter().map(|f| masked(&f.image, &mask)).collect())
            .collect();
        let reference = &images[0];
        let mut stop = Vec::new();
        for (mi, variant) in variants.iter().enumerate() {
            let seq = &frames[mi];
            let imgs = &images[mi];
            let truth = &images[truth_seq[truth_of[mi]]];
            let k = seq.len() as f64;
            let mse_against = |r: &[Image]| {
                imgs.iter()
                    .zip(r)
                    .map(|(a, r)| rmse(r, a).powi(2) * scale)
                    .sum::<f64>()
                    / k
            };
            let mse = mse_against(reference);
            let truth_mse = mse_against(truth);
            let truth_shimmer = if seq.len() >= 2 {
                shimmer(imgs, truth) * scale
            } else {
                0.0
            };
            let flip_mean: f64 = imgs
                .iter()
                .zip(reference)
                .map(|(a, r)| flip(r, a) * scale)
                .sum::<f64>()
                / k;
            let (sh, tc) = if seq.len() >= 2 {
                (
                    shimmer(imgs, reference) * scale,
                    temporal_change(imgs) * scale,
                )
            } else {
                (0.0, 0.0)
            };
            let mean = |f: &dyn Fn(&Frame) -> f64| seq.iter().map(f).sum::<f64>() / k;
            let texels = mean(&|f| f.stats.texels_shaded as f64);
            let pixels = mean(&|f| f.stats.pixels_covered as f64);
            let s0 = &seq[0].stats;
            stop.push(StopResult {
                label: variant.label.clone(),
                mode: variant.options.mode,
                distance,
                shaded_as: s0.shaded_as,
                level_m: s0.level_m,
                lit_level: s0.lit_level,
                distant_level: s0.distant_level,
                finest_level_read: seq.iter().filter_map(|f| f.stats.finest_level_read).min(),
                rmse: mse.sqrt(),
                psnr: crate::metrics::psnr_from_rmse(mse.sqrt()),
                flip: flip_mean,
                shimmer: sh,
                truth_rmse: truth_mse.sqrt(),
                truth_shimmer,
                temporal_change: tc,
                texels_shaded: texels,
                pixels_covered: pixels,
                texels_per_pixel: if pixels > 0.0 { texels / pixels } else { 0.0 },
                screen_shades_per_pixel: if pixels > 0.0 {
                    mean(&|f| f.stats.screen_shades as f64) / pixels
                } else {
                    0.0
                },
                seconds: mean(&|f| f.stats.seconds),
                mask_pixels,
            });
        }
        results.push(stop);
        frames.truncate(variants.len());
        all_frames.push(
            frames
                .into_iter()
                .map(|seq| seq.into_iter().map(|f| f.image).collect())
                .collect(),
        );
    }
    Ok(Comparison {
        variants: variants.to_vec(),
        path: path.clone(),
        results,
        frames: all_frames,
    })
}

/// The files a comparison writes into its output directory.
pub const SIDE_BY_SIDE: &str = "side-by-side.png";
pub const SEQUENCE_GIF: &str = "sequence.gif";
pub const SEQUENCE_APNG: &str = "sequence.apng";

/// The animation format of a comparison's sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Animation {
    /// GIF: plays everywhere; one 256-colour palette for all frames.
    Gif,
    /// APNG: exact 8-bit sRGB frames, larger files.
    Apng,
}

impl Animation {
    fn file_name(self) -> &'static str {
        match self {
            Animation::Gif => SEQUENCE_GIF,
            Animation::Apng => SEQUENCE_APNG,
        }
    }

    fn mime(self) -> &'static str {
        match self {
            Animation::Gif => "image/gif",
            Animation::Apng => "image/apng",
        }
    }

    fn encode(self, frames: &[Image], delay_ms: u16) -> Vec<u8> {
        match self {
            Animation::Gif => crate::output::encode_gif(frames, delay_ms),
            Animation::Apng => crate::output::encode_apng(frames, delay_ms),
        }
    }
}
pub const METRICS_JSON: &str = "metrics.json";
pub const REPORT_HTML: &str = "report.html";

/// The metrics of a comparison as JSON: the path, the scene description and every stop's
/// results.
pub fn metrics_json(c: &Comparison, description: &serde_json::Value) -> serde_json::Value {
    serde_json::json!({
        "scene": description,
        "path": {
            "distances": c.path.distances,
            "frames_per_stop": c.path.frames,
            "pan_step_px": c.path.pan_step,
        },
        "variants": c.variants.iter().map(|v| v.label.clone()).collect::<Vec<_>>(),
        "stops": c.results,
    })
}

/// One labelled side-by-side row per stop (first frame of each variant).
pub fn side_by_side_image(c: &Comparison) -> Image {
    let mut panels: Vec<(String, &Image)> = Vec::new();
    for (si, stop) in c.frames.iter().enumerate() {
        for (vi, seq) in stop.iter().enumerate() {
            let r = &c.results[si][vi];
            let label = if r.shaded_as != r.mode {
                format!("{} d={:.1} ({})", r.label, r.distance, r.shaded_as)
            } else {
                format!("{} d={:.1}", r.label, r.distance)
            };
            panels.push((label, &seq[0]));
        }
    }
    let refs: Vec<(&str, &Image)> = panels.iter().map(|(l, i)| (l.as_str(), *i)).collect();
    crate::output::side_by_side(&refs, c.variants.len())
}

/// The animation: every frame of the path, all variants side by side.
pub fn sequence_frames(c: &Comparison) -> Vec<Image> {
    let mut out = Vec::new();
    for stop in &c.frames {
        for t in 0..c.path.frames as usize {
            let panels: Vec<(&str, &Image)> = c
                .variants
                .iter()
                .zip(stop)
                .map(|(v, seq)| (v.label.as_str(), &seq[t]))
                .collect();
            out.push(crate::output::side_by_side(&panels, c.variants.len()));
        }
    }
    out
}

fn series(
    c: &Comparison,
    f: &dyn Fn(&StopResult) -> f64,
    skip_reference: bool,
) -> Vec<crate::report::Series> {
    c.variants
        .iter()
        .enumerate()
        .filter(|(_, v)| !(skip_reference && v.options.mode == Mode::Reference))
        .map(|(vi, v)| crate::report::Series {
            name: v.label.clone(),
            points: c
                .results
                .iter()
                .map(|stop| (stop[vi].distance as f64, f(&stop[vi])))
                .collect(),
        })
        // A series with nothing to show (no texels shaded by a screen mode) stays out of the
        // legend.
        .filter(|s| s.points.iter().any(|p| p.1 > 0.0))
        .collect()
}

/// The self-contained HTML report of a comparison: images, animation, plots of error, FLIP,
/// shimmer and cost against distance, and the table of every number.
pub fn comparison_report(
    c: &Comparison,
    title: &str,
    intro: Vec<String>,
    side_png: Vec<u8>,
    animation: (Vec<u8>, &'static str),
) -> crate::report::Report {
    use crate::report::{Item, Plot, Report, Section, Table};
    let plot =
        |title: &str, y: &str, log_y: bool, f: &dyn Fn(&StopResult) -> f64, skip_ref: bool| {
            Item::Plot(Plot {
                title: title.into(),
                x_label: "distance (bounding-sphere radii)".into(),
                y_label: y.into(),
                log_y,
                series: series(c, f, skip_ref),
            })
        };
    let mut rows = Vec::new();
    for stop in &c.results {
        for r in stop {
            rows.push(vec![
                format!("{:.2}", r.distance),
                r.label.clone(),
                r.shaded_as.to_string(),
                r.level_m.to_string(),
                r.lit_level.map_or("–".into(), |l| l.to_string()),
                r.distant_level.to_string(),
                r.finest_level_read.map_or("–".into(), |l| l.to_string()),
                format!("{:.5}", r.rmse),
                if r.psnr.is_finite() {
                    format!("{:.2}", r.psnr)
                } else {
                    "∞".into()
                },
                format!("{:.4}", r.flip),
                format!("{:.5}", r.shimmer),
                format!("{:.5}", r.truth_rmse),
                format!("{:.5}", r.truth_shimmer),
                format!("{:.0}", r.texels_shaded),
                format!("{:.0}", r.pixels_covered),
                format!("{:.2}", r.texels_per_pixel),
                format!("{:.3}", r.seconds),
            ]);
        }
    }
    Report {
        title: title.into(),
        intro,
        sections: vec![
            Section {
                heading: "Images".into(),
                text: vec!["First frame of every stop, every renderer side by side (columns); rows go from near to far.".into()],
                items: vec![
                    Item::Image { caption: "side by side".into(), png: side_png },
                    Item::Animation { caption: "the camera path: dolly from near to far, sub-pixel pan at each stop".into(), bytes: animation.0, mime: animation.1 },
                ],
            },
            Section {
                heading: "Error against the reference".into(),
                text: vec!["RMSE of linear radiance clamped to [0, 1] and mean FLIP (LDR) over the pixels every frame covers fully; the reference is eq. 1 by stratified supersampling.".into()],
                items: vec![
                    plot("RMSE against distance", "RMSE", true, &|r| r.rmse, true),
                    plot("mean FLIP against distance", "FLIP", true, &|r| r.flip, true),
                ],
            },
            Section {
                heading: "Error against the shade-then-filter truth".into(),
                text: vec!["RMSE against level 0 lit in texture space, box-filtered and sampled with each renderer's own sampler (SPEC §8): what is left is the error of the chain, not of the reconstruction filter. A tsl-full renderer is its own truth (0).".into()],
                items: vec![
                    plot("RMSE against the truth", "RMSE", true, &|r| r.truth_rmse, false),
                    plot("shimmer against the truth", "shimmer", true, &|r| r.truth_shimmer, false),
                ],
            },
            Section {
                heading: "Shimmer".into(),
                text: vec!["Mean absolute frame-to-frame change under a sub-pixel pan that the reference sequence does not have (metrics::shimmer); the reference's own frame-to-frame change is plotted as temporal change.".into()],
                items: vec![
                    plot("shimmer against distance", "shimmer", true, &|r| r.shimmer, true),
                    plot("temporal change against distance", "mean |I(t+1) − I(t)|", true, &|r| r.temporal_change, false),
                ],
            },
            Section {
                heading: "Cost".into(),
                text: vec!["Texels shaded in texture space per covered pixel (texture-space lighting at the selected level m, and at level 0), and BRDF evaluations on screen per covered pixel.".into()],
                items: vec![
                    plot("texels shaded per covered pixel", "texels / pixel", true, &|r| r.texels_per_pixel, true),
                    plot("screen BRDF evaluations per covered pixel", "shades / pixel", true, &|r| r.screen_shades_per_pixel, false),
                ],
            },
            Section {
                heading: "All numbers".into(),
                text: vec![],
                items: vec![Item::Table(Table {
                    caption: "per stop and renderer (means over the stop's frames)".into(),
                    header: ["distance", "renderer", "shaded as", "m", "lit level", "D", "finest read", "RMSE", "PSNR dB", "FLIP", "shimmer", "RMSE vs truth", "shimmer vs truth", "texels", "pixels", "texels/pixel", "seconds"].map(String::from).to_vec(),
                    rows,
                })],
            },
        ],
    }
}

/// Writes `side-by-side.png`, `sequence.gif` (or `.apng`), `metrics.json` and `report.html`
/// into `dir` (created), each atomically; files of an earlier run are replaced only when
/// `force` ([`mipfit_io::IoError::OutputExists`] otherwise, and nothing is written). Returns the
/// paths written, the report last.
pub fn write_comparison(
    dir: &std::path::Path,
    c: &Comparison,
    title: &str,
    intro: Vec<String>,
    description: &serde_json::Value,
    animation: Animation,
    force: bool,
) -> Result<Vec<std::path::PathBuf>, mipfit_io::IoError> {
    std::fs::create_dir_all(dir).map_err(|e| mipfit_io::IoError::Io {
        path: dir.to_path_buf(),
        op: "create directory",
        error: e,
    })?;
    let side = side_by_side_image(c);
    let side_png = crate::output::encode_png_srgb8(&side);
    let anim = animation.encode(&sequence_frames(c), 250);
    let json = serde_json::to_string_pretty(&metrics_json(c, description)).unwrap_or_default();
    let html = crate::report::render_html(&comparison_report(
        c,
        title,
        intro,
        side_png.clone(),
        (anim.clone(), animation.mime()),
    ));
    let files = [
        (dir.join(SIDE_BY_SIDE), side_png),
        (dir.join(animation.file_name()), anim),
        (dir.join(METRICS_JSON), json.into_bytes()),
        (dir.join(REPORT_HTML), html.into_bytes()),
    ];
    let refs: Vec<(&std::path::Path, &[u8])> = files
        .iter()
        .map(|(p, b)| (p.as_path(), b.as_slice()))
        .collect();
    mipfit_io::write_files_atomic(&refs, force)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use mipfit_core::procedural::{lobe_map, Pattern};
    use mipfit_core::{build_chain, FitOptions};
    use mipfit_render::render::{render, Material};
    use mipfit_render::shading::{Light, Surface};
    use mipfit_render::texture::Filter;

    fn scene() -> Scene {
        let level0 = lobe_map(
            &Pattern::Stripes {
                period: 4.0,
                tilt_deg: 30.0,
            },
            32,
            32,
            64.0,
            1.0,
        );
        let chain = build_chain(&level0, &FitOptions::default(), &|_| {}).0;
        Scene::new(
            mipfit_mesh::builtin::builtin_mesh("plane").expect("plane"),
            Material::new(&chain, mipfit_core::distant::DEFAULT_TOLERANCE),
            vec![Light {
                direction: glam::Vec3::new(0.3, 0.4, 1.0).normalize(),
                intensity: 1.0,
            }],
            Surface::default(),
        )
    }

    /// The truth of a variant is `tsl-full` with its own sampler: rendered besides when no
    /// variant is that (and left out of the frames), taken from the variant that is; a
    /// `tsl-full` variant is its own truth, and the box-supersampled reference is not.
    #[test]
    fn every_variant_is_scored_against_tsl_full_with_its_own_sampler() {
        let scene = scene();
        let base = RenderOptions {
            spp: 4,
            filter: Filter::Anisotropic(4),
            ..RenderOptions::default()
        };
        let path = CameraPath {
            distances: vec![1.5, 4.0],
            frames: 2,
            pan_step: [0.25, 0.125],
            pan: [0.0, 0.0],
            orbit: [0.0, 30.0],
            fov_y_deg: 40.0,
        };
        let run = |modes: &[Mode]| {
            let variants: Vec<Variant> = modes.iter().map(|&m| Variant::of(m, &base)).collect();
            run_comparison(
                &[&scene],
                &variants,
                &path,
                (48, 48),
                &mut |s, c, o| render(s, c, o),
                &|_, _| {},
            )
            .expect("renders")
        };
        let without = run(&[Mode::Reference, Mode::ScreenFitted]);
        let with = run(&[Mode::Reference, Mode::ScreenFitted, Mode::TslFull]);
        assert!(without.frames.iter().all(|stop| stop.len() == 2));
        for (a, b) in without.results.iter().zip(&with.results) {
            let (reference, fitted, full) = (&b[0], &b[1], &b[2]);
            assert_eq!(a[1].truth_rmse, fitted.truth_rmse);
            assert_eq!(a[1].truth_shimmer, fitted.truth_shimmer);
            assert!(fitted.truth_rmse > 0.0, "{fitted:?}");
            assert_eq!((full.truth_rmse, full.truth_shimmer), (0.0, 0.0));
            assert!(
                full.rmse > 0.0 && reference.truth_rmse > 0.0,
                "{full:?} {reference:?}"
            );
        }
    }
}
