//! The quality table: `fit` against the closed-form baselines of its lobe model (Blinn-Phong:
//! linear, Toksvig, vMF; GGX: linear, vMF and the constants engines use, SPEC §7) on every
//! normal map in `../shared/data` and on procedural maps: per level on the same independent
//! error (eq. 4), and per map on the image measure of SPEC §8 in both modes.
//!
//! Each map is decoded whole and a fixed crop of [`CROP_W`]×[`CROP_H`] texels at its centre is
//! fitted (non-square and non-power-of-two on purpose: levels 10×7 and 5×3 of the crop do not
//! nest, so both aggregation paths are exercised). Regenerate with
//! `cargo run --release -p mipfit-cli --example quality_table` (writes `docs/quality.md` and
//! `crates/mipfit-cli/tests/quality_table.json`); `tests/quality.rs` recomputes and checks it.

use crate::scores::{baseline_chains, score_chains};
use crate::table::{RatioRow, RatioTable};
use mipfit_core::aniso::{fit_anisotropy, AnisoOptions};
use mipfit_core::eval::EvalOptions;
use mipfit_core::fit::{Method, Objective};
use mipfit_core::procedural::{lobe_map, standard_patterns};
use mipfit_core::{build_chain, Brdf, FitOptions, Lobe, LobeMap, Named, ParamChain};
use mipfit_io::{load_lobes, MapChannel, MapSize, NormalReadOptions, NormalY, PowerSource};
use mipfit_render::image_measure::{
    measure_chains, ImageMode, ImageOptions, MeasuredChain, Storage,
};
use std::path::{Path, PathBuf};

pub const CROP_W: u32 = 160;
pub const CROP_H: u32 = 120;
/// Constant power used for maps without their own roughness map (for GGX the same lobe
/// sharpness: α = sqrt(2/(p + 2)) ≈ 0.174, perceptual roughness ≈ 0.417).
pub const POWER: f32 = 64.0;

/// The lobe models of the table, in section order.
pub const BRDFS: [Brdf; 2] = [Brdf::BlinnPhong, Brdf::Ggx];

/// The methods compared for `brdf`, in column order: the fit, then the model's baselines
/// ([`Brdf::baselines`]).
pub fn methods(brdf: Brdf) -> Vec<Method> {
    brdf.baselines().to_vec()
}

/// The column of the fit made with `--objective texel` (the patent's per-texel optimum).
pub const FIT_TEXEL: &str = "fit-texel";

/// The table's columns under `brdf`: `fit` (the default objective, what a GPU's sampler
/// shows), [`FIT_TEXEL`], then the baselines of [`methods`].
pub fn columns(brdf: Brdf) -> Vec<String> {
    ["fit", FIT_TEXEL]
        .into_iter()
        .map(String::from)
        .chain(methods(brdf).iter().map(|m| m.name().to_string()))
        .collect()
}

/// Index of the first baseline in [`columns`].
pub const FIRST_BASELINE: usize = 2;

/// One input of the table.
#[derive(Clone, Debug)]
pub struct Entry {
    pub name: String,
    /// Relative to the shared data folder, or `None` for a procedural map.
    pub normal: Option<&'static str>,
    pub y_down: bool,
    /// Roughness map and channel, when the entry uses it.
    pub roughness: Option<(&'static str, MapChannel)>,
}

/// Every normal map of `../shared/data` (README "Every file"), the DirectX ones decoded with
/// Y down, three with their own roughness maps, and the procedural patterns.
pub fn entries() -> Vec<Entry> {
    let m = |name: &str, normal: &'static str, y_down: bool| Entry {
        name: name.into(),
        normal: Some(normal),
        y_down,
        roughness: None,
    };
    let mut v = vec![
        m(
            "bricks102-gl",
            "ambientcg-renderer-rs/Bricks102_1K-JPG/Bricks102_1K-JPG_NormalGL.jpg",
            false,
        ),
        m(
            "bricks102-dx",
            "ambientcg-renderer-rs/Bricks102_1K-JPG/Bricks102_1K-JPG_NormalDX.jpg",
            true,
        ),
        m("bark", "ambientcg-simonwadsack/bark/normal.jpg", false),
        m("rock", "ambientcg-simonwadsack/rock/normal.jpg", false),
        m(
            "mirror-test",
            "forge-gpu/NormalTangentMirrorTest/NormalTangentMirrorTest_Normal.png",
            false,
        ),
        m(
            "lantern",
            "gltf-sample-models/Lantern/glTF/Lantern_normal.png",
            false,
        ),
        m(
            "normal-tangent-test",
            "gltf-sample-models/NormalTangentTest/glTF/NormalTangentTest_Normal.png",
            false,
        ),
        m(
            "two-sided-plane",
            "gltf-sample-models/TwoSidedPlane/glTF/TwoSidedPlane_Normal.png",
            false,
        ),
        m(
            "aluminium",
            "godot-material-testers/aluminium_normal.png",
            false,
        ),
        m("sand-dx", "godot-material-testers/sand_normal.jpg", true),
        m(
            "godot-bricks",
            "godot-material-testers/texture_bricks_normal.jpg",
            false,
        ),
        m(
            "cheese",
            "godot-material-testers/texture_cheese_normal.png",
            false,
        ),
        m("wool", "godot-material-testers/wool_normal.png", false),
        m(
            "rosewood-16bit",
            "polyhaven-drake/rosewood_veneer1_nor_gl_1k.png",
            false,
        ),
        m(
            "fabric",
            "polyhaven-godot/fabric_pattern_07_nor_gl_1k.jpg",
            false,
        ),
        m(
            "tile-facade",
            "polyhaven-liminal/exterior_concrete_tile_facade_nor_gl_1k.jpg",
            false,
        ),
        m(
            "long-white-tiles",
            "polyhaven-liminal/floor_long_white_tiles_nor_gl_1k.jpg",
            false,
        ),
        m(
            "concrete-wall",
            "polyhaven-liminal/interior_concrete_wall_001_nor_gl_1k.jpg",
            false,
        ),
    ];
    let r = |name: &str, normal: &'static str, rough: &'static str, ch: MapChannel| Entry {
        name: name.into(),
        normal: Some(normal),
        y_down: false,
        roughness: Some((rough, ch)),
    };
    v.push(r(
        "bricks102+roughness",
        "ambientcg-renderer-rs/Bricks102_1K-JPG/Bricks102_1K-JPG_NormalGL.jpg",
        "ambientcg-renderer-rs/Bricks102_1K-JPG/Bricks102_1K-JPG_Roughness.jpg",
        MapChannel::Auto,
    ));
    v.push(r(
        "lantern+roughness",
        "gltf-sample-models/Lantern/glTF/Lantern_normal.png",
        "gltf-sample-models/Lantern/glTF/Lantern_roughnessMetallic.png",
        MapChannel::G,
    ));
    v.push(r(
        "rock+roughness",
        "ambientcg-simonwadsack/rock/normal.jpg",
        "ambientcg-simonwadsack/rock/roughness.jpg",
        MapChannel::Auto,
    ));
    for p in standard_patterns() {
        v.push(Entry {
            name: format!("procedural-{}", p.name()),
            normal: None,
            y_down: false,
            roughness: None,
        });
    }
    v
}

/// The shared data folder: `MIPFIT_DATA`, else `../shared/data` beside the workspace.
pub fn data_dir() -> PathBuf {
    if let Ok(d) = std::env::var("MIPFIT_DATA") {
        return PathBuf::from(d);
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data")
}

fn crop(m: &LobeMap, w: u32, h: u32) -> LobeMap {
    let (w, h) = (w.min(m.width), h.min(m.height));
    let (x0, y0) = ((m.width - w) / 2, (m.height - h) / 2);
    let mut lobes: Vec<Lobe> = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            lobes.push(m.get(x0 + x, y0 + y));
        }
    }
    LobeMap {
        width: w,
        height: h,
        lobes,
    }
}

/// The level-0 lobes of an entry (cropped).
pub fn level0(e: &Entry, data: &Path) -> Result<LobeMap, String> {
    let Some(normal) = e.normal else {
        let name = e.name.trim_start_matches("procedural-");
        let p = standard_patterns()
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or("unknown pattern")?;
        return Ok(lobe_map(&p, CROP_W, CROP_H, POWER, 1.0));
    };
    let opts = NormalReadOptions {
        y: if e.y_down { NormalY::Down } else { NormalY::Up },
        fix_invalid: true,
        ..NormalReadOptions::DEFAULT
    };
    let power = match e.roughness {
        Some((path, channel)) => PowerSource::RoughnessMap {
            path: data.join(path),
            channel,
            factor: 1.0,
        },
        None => PowerSource::Constant(POWER),
    };
    let (m, _, _) = load_lobes(&data.join(normal), &opts, &power, 1.0, MapSize::Exact)
        .map_err(|e| e.to_string())?;
    Ok(crop(&m, CROP_W, CROP_H))
}

/// Evaluation options of the table (fewer texels than `mipfit eval`'s default, to keep the
/// test quick).
pub fn eval_options(brdf: Brdf) -> EvalOptions {
    EvalOptions {
        brdf,
        max_texels: 24,
        ..EvalOptions::default()
    }
}

/// Image-measure options of the table: `mipfit eval --image`'s configurations, the chains as
/// written (float storage).
pub fn image_options(brdf: Brdf) -> ImageOptions {
    ImageOptions {
        storages: vec![Storage::Float, Storage::Unorm8],
        ..ImageOptions::for_brdf(brdf)
    }
}

/// The image RMSE of one chain in detail: per mode (sampled, then tsl) the float storage at
/// each footprint of [`ImageOptions::default`] (isotropic, 4:1, 16:1), then 8-bit storage
/// over every footprint.
pub type DetailCells = [f64; 8];

/// The names of [`DetailCells`], in order.
pub const DETAIL_COLUMNS: [&str; 8] = [
    "sampled 1:1",
    "sampled 4:1",
    "sampled 16:1",
    "sampled 8-bit",
    "tsl 1:1",
    "tsl 4:1",
    "tsl 16:1",
    "tsl 8-bit",
];

fn detail_cells(c: &mipfit_render::image_measure::ChainImage) -> DetailCells {
    let mut d = [0.0; 8];
    for (k, mode) in [ImageMode::Sampled, ImageMode::Tsl].into_iter().enumerate() {
        for f in 0..3 {
            d[4 * k + f] = c.by_footprint[f][0][mode as usize].figures().rmse;
        }
        d[4 * k + 3] = c.figures(1, mode).rmse;
    }
    d
}

/// The image figures of one chain: relative RMSE and shimmer, sampled then tsl
/// (SPEC §8, float storage).
pub type ImageCells = [f64; 4];

/// The anisotropic columns of a GGX row (`--lobe aniso`), in order: [`ANISO_COLUMNS`].
pub const ANISO_COLUMNS: [&str; 2] = ["fit-aniso", "aniso-moments"];

/// One row: one map under one lobe model.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub name: String,
    pub brdf: Brdf,
    /// Per level 1.., the mean e/∫T² of each method of [`methods`]`(brdf)`, in order.
    pub levels: Vec<Vec<f64>>,
    /// Per method of [`methods`]`(brdf)`: [`ImageCells`].
    pub image: Vec<ImageCells>,
    /// Per method of [`methods`]`(brdf)`: [`DetailCells`].
    pub detail: Vec<DetailCells>,
    /// GGX: the anisotropic chains of [`ANISO_COLUMNS`] (the default fit with `--lobe aniso`,
    /// and the closed form of LEAN's moments on the linear normals), per level and in images.
    pub aniso: Option<AnisoRow>,
}

/// The anisotropic figures of one GGX map: per level 1.. the mean e/∫T² of each of
/// [`ANISO_COLUMNS`], and their [`ImageCells`].
#[derive(Clone, Debug, PartialEq)]
pub struct AnisoRow {
    pub levels: Vec<Vec<f64>>,
    pub image: Vec<ImageCells>,
}

/// Computes the row of one entry under `brdf`: the fit scored beside the baselines on the
/// estimator ([`crate::scores::score_beside`]) and on the image measure.
pub fn row(e: &Entry, data: &Path, brdf: Brdf) -> Result<Row, String> {
    let l0 = level0(e, data)?;
    let opts = FitOptions {
        brdf,
        ..FitOptions::default()
    };
    let fit = build_chain(&l0, &opts, &|_| {}).0;
    let texel = FitOptions {
        objective: Objective::Texel,
        ..opts
    };
    // The per-texel fit is scored as the first column beside the default fit.
    let mut baselines = vec![(Method::Fit, build_chain(&l0, &texel, &|_| {}).0)];
    baselines.extend(baseline_chains(&l0, brdf));
    // GGX: the default fit with anisotropic lobes, and the anisotropic closed form on the
    // linear chain's normals (the box-filtered normal, which the fit holds too).
    let aniso: Vec<ParamChain> = if brdf == Brdf::Ggx {
        let mut an = fit.clone();
        fit_anisotropy(&mut an, &AnisoOptions::default(), &|_| {});
        let mut moments = baselines
            .iter()
            .find(|(m, _)| *m == Method::Linear)
            .expect("GGX has a linear baseline")
            .1
            .clone();
        let cf = AnisoOptions {
            closed_form: true,
            ..AnisoOptions::default()
        };
        fit_anisotropy(&mut moments, &cf, &|_| {});
        vec![an, moments]
    } else {
        Vec::new()
    };
    // Every chain scored in one call, on the same directions (the estimator samples each
    // scored lobe, so a chain scored in another set would see other directions).
    let mut scored: Vec<&ParamChain> = vec![&fit];
    scored.extend(baselines.iter().map(|(_, c)| c));
    scored.extend(aniso.iter());
    let scores = score_chains(&l0, &scored, &eval_options(brdf));
    let n_main = scored.len() - aniso.len();
    let mut chains = vec![MeasuredChain::of(&fit)];
    chains.extend(baselines.iter().map(|(_, c)| MeasuredChain::of(c)));
    chains.extend(aniso.iter().map(MeasuredChain::of));
    let report = measure_chains(&l0, &chains, &image_options(brdf));
    let mut image: Vec<ImageCells> = report
        .chains
        .iter()
        .map(|c| {
            let s = c.figures(0, ImageMode::Sampled);
            let t = c.figures(0, ImageMode::Tsl);
            [s.rmse, s.shimmer, t.rmse, t.shimmer]
        })
        .collect();
    let mut detail: Vec<DetailCells> = report.chains.iter().map(detail_cells).collect();
    detail.truncate(image.len() - aniso.len());
    let aniso = (!aniso.is_empty()).then(|| AnisoRow {
        levels: scores
            .iter()
            .map(|s| s.mean_relative_error[n_main..].to_vec())
            .collect(),
        image: image.split_off(image.len() - ANISO_COLUMNS.len()),
    });
    Ok(Row {
        name: e.name.clone(),
        brdf,
        levels: scores
            .iter()
            .map(|s| s.mean_relative_error[..n_main].to_vec())
            .collect(),
        image,
        detail,
        aniso,
    })
}

/// The table as JSON (what the test compares against).
pub fn to_json(rows: &[Row]) -> serde_json::Value {
    serde_json::json!({
        "crop": [CROP_W, CROP_H],
        "power": POWER,
        "columns": BRDFS.iter().map(|&b| (b.name().to_string(), columns(b).into())).collect::<serde_json::Map<String, serde_json::Value>>(),
        "image_columns": ["sampled_rmse", "sampled_shimmer", "tsl_rmse", "tsl_shimmer"],
        "detail_columns": DETAIL_COLUMNS,
        "aniso_columns": ANISO_COLUMNS,
        "rows": rows.iter().map(|r| {
            let mut v = serde_json::json!({"name": r.name, "brdf": r.brdf.name(), "levels": r.levels, "image": r.image, "detail": r.detail});
            if let Some(a) = &r.aniso {
                v["aniso"] = serde_json::json!({"levels": a.levels, "image": a.image});
            }
            v
        }).collect::<Vec<_>>(),
    })
}

fn numbers(v: &serde_json::Value) -> Option<Vec<f64>> {
    v.as_array()?
        .iter()
        .map(serde_json::Value::as_f64)
        .collect()
}

/// Parses [`to_json`]'s output.
pub fn from_json(v: &serde_json::Value) -> Option<Vec<Row>> {
    v["rows"]
        .as_array()?
        .iter()
        .map(|r| {
            let brdf = Brdf::from_name(r["brdf"].as_str()?)?;
            let n = columns(brdf).len();
            let levels = r["levels"]
                .as_array()?
                .iter()
                .map(|l| numbers(l).filter(|l| l.len() == n))
                .collect::<Option<Vec<_>>>()?;
            let image = r["image"]
                .as_array()?
                .iter()
                .map(|c| numbers(c)?.try_into().ok())
                .collect::<Option<Vec<ImageCells>>>()?;
            (image.len() == n).then_some(())?;
            let detail = r["detail"]
                .as_array()?
                .iter()
                .map(|c| numbers(c)?.try_into().ok())
                .collect::<Option<Vec<DetailCells>>>()?;
            (detail.len() == n).then_some(())?;
            let aniso = match r.get("aniso") {
                None => None,
                Some(a) => {
                    let m = ANISO_COLUMNS.len();
                    let levels = a["levels"]
                        .as_array()?
                        .iter()
                        .map(|l| numbers(l).filter(|l| l.len() == m))
                        .collect::<Option<Vec<_>>>()?;
                    let image = a["image"]
                        .as_array()?
                        .iter()
                        .map(|c| numbers(c)?.try_into().ok())
                        .collect::<Option<Vec<ImageCells>>>()?;
                    (image.len() == m).then_some(())?;
                    Some(AnisoRow { levels, image })
                }
            };
            Some(Row {
                name: r["name"].as_str()?.to_string(),
                brdf,
                levels,
                image,
                detail,
                aniso,
            })
        })
        .collect()
}

/// The best closed form of a row's columns: the least value of the baselines other than
/// linear (which no engine ships as a fix; it is what they do without one).
pub fn best_closed_form(brdf: Brdf, values: &[f64]) -> f64 {
    methods(brdf)
        .iter()
        .zip(&values[FIRST_BASELINE..])
        .filter(|(m, _)| **m != Method::Linear)
        .map(|(_, &v)| v)
        .fold(f64::INFINITY, f64::min)
}

/// A lobe model as section titles spell it.
fn title(brdf: Brdf) -> &'static str {
    match brdf {
        Brdf::BlinnPhong => "Blinn-Phong",
        Brdf::Ggx => "GGX",
    }
}

/// Largest and geometric mean of `num ÷ den` over the pairs with both positive.
fn ratio_summary(pairs: impl Iterator<Item = (f64, f64)>) -> (f64, f64, usize) {
    let logs: Vec<f64> = pairs
        .filter(|&(a, b)| a > 0.0 && b > 0.0)
        .map(|(a, b)| (a / b).ln())
        .collect();
    let worst = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max).exp();
    let geo = (logs.iter().sum::<f64>() / logs.len().max(1) as f64).exp();
    (worst, geo, logs.len())
}

/// The table as Markdown, with its do-not-edit header: per lobe model, the per-level table
/// and the image tables.
pub fn to_markdown(rows: &[Row]) -> String {
    let mut s = String::new();
    s.push_str("<!-- DO NOT EDIT: generated by `cargo run --release -p mipfit-cli --example quality_table`; checked by crates/mipfit-cli/tests/quality.rs -->\n");
    s.push_str("# Quality table\n\n");
    s.push_str(&format!(
        "Inputs: a {CROP_W}×{CROP_H} centre crop of every normal map in `../shared/data` at constant \
         power p = {POWER} (for GGX the same sharpness, α ≈ 0.174; DirectX maps decoded with `--normal-y down`), \
         three maps with their own roughness maps, and the procedural patterns. Each map is fitted under both lobe \
         models and scored beside that model's closed-form baselines (SPEC §7). `fit` is the default objective \
         (`--objective sampled`: the box-filtered normal, the sharpness fitted), `{FIT_TEXEL}` the patent's \
         per-texel optimum (`--objective texel`). Ratios are fit ÷ each other column (below 1: the fit is \
         better).\n\n\
         - **Per texel**: mean error `e/∫T²` (eq. 4, relative to the target's energy; lower is better) per MIP level, \
         measured by the independent estimator of `mipfit_core::eval` (24 texels per level, evenly spread) against \
         the level-0 truth.\n\
         - **Image** (SPEC §8, `mipfit eval --image`): relative RMSE of what a viewer sees against shade-then-filter \
         truth, the chain as written (float; 8-bit storage in its own table), over λ = 1…4.5, three footprints and 128 light/view pairs; \
         *sampled* filters the parameters and shades per pixel (every engine), *tsl* shades level ⌊λ⌋ and filters \
         the radiance (the patent). Blinn-Phong at ks = 0.01, GGX Cook–Torrance at ks = 1, F0 = 0.04, kd = 0.1.\n"
    ));
    for brdf in BRDFS {
        let rows: Vec<&Row> = rows.iter().filter(|r| r.brdf == brdf).collect();
        if rows.is_empty() {
            continue;
        }
        let columns = columns(brdf);
        s.push_str(&format!("\n## {}: per texel\n\n", title(brdf)));
        let table = RatioTable {
            columns: columns.clone(),
            key: "level".into(),
            rows: rows
                .iter()
                .flat_map(|r| {
                    r.levels.iter().enumerate().map(|(i, l)| RatioRow {
                        group: if i == 0 {
                            r.name.clone()
                        } else {
                            String::new()
                        },
                        key: (i + 1).to_string(),
                        size: (0, 0),
                        values: l.clone(),
                    })
                })
                .collect(),
        };
        s.push_str(&table.to_markdown());
        let cells: Vec<&Vec<f64>> = rows.iter().flat_map(|r| r.levels.iter()).collect();
        let mut line = format!("\nSummary over {} (map, level) cells:", cells.len());
        for (j, name) in columns.iter().enumerate().skip(1) {
            let (worst, geo, _) = ratio_summary(cells.iter().map(|l| (l[0], l[j])));
            line.push_str(&format!(
                " fit ÷ {name} at most {worst:.3} (geometric mean {geo:.3});"
            ));
        }
        line.pop();
        s.push_str(&line);
        s.push_str(".\n");
        let (worst, geo, _) = ratio_summary(cells.iter().map(|l| {
            let best = l[FIRST_BASELINE..]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            (l[1], best)
        }));
        s.push_str(&format!(
            "\n{FIT_TEXEL} (the patent's per-texel optimum, `--objective texel`) ÷ the best baseline of \
             each cell: at most {worst:.3} (geometric mean {geo:.3}).\n"
        ));
        for (mode, col) in [("sampled", 0), ("tsl", 2)] {
            s.push_str(&format!("\n## {}: image RMSE, {mode}\n\n", title(brdf)));
            let table = RatioTable {
                columns: columns.clone(),
                key: "mode".into(),
                rows: rows
                    .iter()
                    .map(|r| RatioRow {
                        group: r.name.clone(),
                        key: mode.into(),
                        size: (0, 0),
                        values: r.image.iter().map(|c| c[col]).collect(),
                    })
                    .collect(),
            };
            s.push_str(&table.to_markdown());
            let best = |r: &&Row, c: usize| {
                let v: Vec<f64> = r.image.iter().map(|x| x[c]).collect();
                (v[0], best_closed_form(brdf, &v))
            };
            let (worst, geo, n) = ratio_summary(rows.iter().map(|r| best(r, col)));
            let above = rows
                .iter()
                .filter(|r| {
                    let (f, b) = best(r, col);
                    f > b
                })
                .map(|r| r.name.as_str())
                .collect::<Vec<_>>();
            let (sworst, sgeo, _) = ratio_summary(rows.iter().map(|r| best(r, col + 1)));
            let texel = |r: &&Row, c: usize| {
                let v: Vec<f64> = r.image.iter().map(|x| x[c]).collect();
                (v[1], best_closed_form(brdf, &v))
            };
            let (tworst, tgeo, _) = ratio_summary(rows.iter().map(|r| texel(r, col)));
            let tabove = rows
                .iter()
                .filter(|r| {
                    let (f, b) = texel(r, col);
                    f > b
                })
                .count();
            let (dworst, dgeo, _) =
                ratio_summary(rows.iter().map(|r| (r.image[0][col], r.image[1][col])));
            s.push_str(&format!(
                "\nOver {n} maps: fit ÷ the best closed form (the least of the baselines but linear) is at most {worst:.3} \
                 (geometric mean {geo:.3}); the fit is above it on {}{}. Shimmer, fit ÷ the best closed form: at most \
                 {sworst:.3} (geometric mean {sgeo:.3}). {FIT_TEXEL} ÷ the best closed form: at most {tworst:.3} \
                 (geometric mean {tgeo:.3}), above it on {tabove} map(s); fit ÷ {FIT_TEXEL}: at most {dworst:.3} \
                 (geometric mean {dgeo:.3}).\n",
                if above.is_empty() { "no map".to_string() } else { format!("{} map(s): ", above.len()) },
                above.join(", ")
            ));
        }
        s.push_str(&detail_markdown(brdf, &rows));
        if rows.iter().any(|r| r.aniso.is_some()) {
            s.push_str(&aniso_markdown(brdf, &rows));
        }
    }
    s
}

/// The image RMSE by footprint and storage: fit ÷ the best closed form of each cell.
fn detail_markdown(brdf: Brdf, rows: &[&Row]) -> String {
    let mut s = format!(
        "\n## {}: image RMSE by footprint and storage, fit ÷ the best closed form\n\n\
         Float storage at each footprint (isotropic, 4:1 at 30°, 16:1 at 120°), and 8-bit storage (RGB8 \
         normals, 8-bit perceptual roughness) over all three; below 1 the fit is better.\n\n| map |",
        title(brdf)
    );
    for c in DETAIL_COLUMNS {
        s.push_str(&format!(" {c} |"));
    }
    s.push_str("\n|---|");
    s.push_str(&"---:|".repeat(DETAIL_COLUMNS.len()));
    s.push('\n');
    let mut all: Vec<Vec<(f64, f64)>> = vec![Vec::new(); DETAIL_COLUMNS.len()];
    for r in rows {
        s.push_str(&format!("| {} |", r.name));
        for (c, cells) in all.iter_mut().enumerate() {
            let v: Vec<f64> = r.detail.iter().map(|d| d[c]).collect();
            let b = best_closed_form(brdf, &v);
            s.push_str(&format!(" {:.3} |", v[0] / b));
            cells.push((v[0], b));
        }
        s.push('\n');
    }
    s.push_str("| **geometric mean** |");
    for cells in &all {
        let (_, geo, _) = ratio_summary(cells.iter().copied());
        s.push_str(&format!(" {geo:.3} |"));
    }
    s.push_str("\n| **maps above 1** |");
    for cells in &all {
        s.push_str(&format!(
            " {} |",
            cells.iter().filter(|(f, b)| f > b).count()
        ));
    }
    s.push('\n');
    s
}

/// The anisotropic section of a GGX table (module doc of [`mipfit_core::aniso`]).
fn aniso_markdown(brdf: Brdf, rows: &[&Row]) -> String {
    let mut s = String::new();
    let [fa, am] = ANISO_COLUMNS;
    s.push_str(&format!(
        "\n## {}: anisotropic lobes (`--lobe aniso`)\n\n\
         `{fa}` is the default fit with anisotropic lobes (KHR_materials_anisotropy: direction, strength; \
         `mipfit_core::aniso`); `{am}` is the anisotropic closed form: LEAN's slope moments of each footprint \
         (Olano & Baker 2010) carried as the same glTF lobe by vMF's rule axis by axis, on the box-filtered \
         normal. *best iso* is the best isotropic closed form (the least of the baselines but linear); *best* \
         is the least of *best iso* and `{am}`. Image RMSE and shimmer as above; *per texel* is the geometric \
         mean over the levels of `{fa}` (or `{am}`) ÷ `fit` (the independent estimator).\n\n\
         | map | per texel {fa} ÷ fit | per texel {am} ÷ fit | sampled {fa} | {am} | fit | best iso | {fa} ÷ best | tsl {fa} | {am} | fit | best iso | {fa} ÷ best | shimmer sampled {fa} ÷ best | shimmer tsl {fa} ÷ best |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
        title(brdf)
    ));
    // Per mode: (fit-aniso, best closed form of linear/toksvig/vmf/… and aniso-moments).
    let best = |r: &Row, c: usize| {
        let a = r.aniso.as_ref().expect("GGX rows have aniso");
        let v: Vec<f64> = r.image.iter().map(|x| x[c]).collect();
        let iso = best_closed_form(brdf, &v);
        (a.image[0][c], iso.min(a.image[1][c]), iso)
    };
    let mut ratios = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    for r in rows {
        let Some(a) = &r.aniso else { continue };
        let (_, geo_texel, _) =
            ratio_summary(a.levels.iter().zip(&r.levels).map(|(x, l)| (x[0], l[0])));
        let (_, geo_moments, _) =
            ratio_summary(a.levels.iter().zip(&r.levels).map(|(x, l)| (x[1], l[0])));
        let mut line = format!("| {} | {geo_texel:.3} | {geo_moments:.3} |", r.name);
        // A black truth (mirror-test in tsl) has no ratio.
        let ratio = |f: f64, b: f64| {
            if b > 0.0 {
                format!("{:.3}", f / b)
            } else {
                "—".to_string()
            }
        };
        for (k, c) in [0usize, 2].into_iter().enumerate() {
            let (f, b, iso) = best(r, c);
            line.push_str(&format!(
                " {:.4} | {:.4} | {:.4} | {iso:.4} | {} |",
                f,
                a.image[1][c],
                r.image[0][c],
                ratio(f, b)
            ));
            if b > 0.0 {
                ratios[k].push((f, b));
            }
        }
        for (k, c) in [1usize, 3].into_iter().enumerate() {
            let (f, b, _) = best(r, c);
            line.push_str(&format!(" {} |", ratio(f, b)));
            if b > 0.0 {
                ratios[2 + k].push((f, b));
            }
        }
        line.push('\n');
        s.push_str(&line);
    }
    let summary = |v: &[(f64, f64)]| {
        let (worst, geo, n) = ratio_summary(v.iter().copied());
        let above = v.iter().filter(|(f, b)| f > b).count();
        let mean = v.iter().map(|(f, b)| f / b).sum::<f64>() / v.len().max(1) as f64;
        format!("mean {mean:.3}, geometric mean {geo:.3}, at most {worst:.3}, above 1 on {above} of {n} maps")
    };
    s.push_str(&format!(
        "\n{fa} ÷ the best closed form (isotropic or `{am}`), image RMSE: sampled {}; tsl {}. Shimmer: sampled {}; tsl {}.\n",
        summary(&ratios[0]),
        summary(&ratios[1]),
        summary(&ratios[2]),
        summary(&ratios[3])
    ));
    s
}
