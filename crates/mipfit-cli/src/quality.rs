//! The quality table: `fit` against linear, Toksvig and vMF on every normal map in
//! `../shared/data` and on procedural maps, per level, on the same independent error.
//!
//! Each map is decoded whole and a fixed crop of [`CROP_W`]×[`CROP_H`] texels at its centre is
//! fitted (non-square and non-power-of-two on purpose: levels 10×7 and 5×3 of the crop do not
//! nest, so both aggregation paths are exercised). Regenerate with
//! `cargo run --release -p mipfit-cli --example quality_table` (writes `docs/quality.md` and
//! `crates/mipfit-cli/tests/quality_table.json`); `tests/quality.rs` recomputes and checks it.

use crate::scores::score_with_baselines;
use crate::table::{RatioRow, RatioTable};
use mipfit_core::eval::EvalOptions;
use mipfit_core::fit::Method;
use mipfit_core::procedural::{lobe_map, standard_patterns};
use mipfit_core::Named;
use mipfit_core::{build_chain, FitOptions, Lobe, LobeMap};
use mipfit_io::{load_lobes, MapChannel, NormalReadOptions, NormalY, PowerSource};
use std::path::{Path, PathBuf};

pub const CROP_W: u32 = 160;
pub const CROP_H: u32 = 120;
/// Constant power used for maps without their own roughness map.
pub const POWER: f32 = 64.0;

/// The methods compared, in column order.
pub const METHODS: [Method; 4] = [Method::Fit, Method::Linear, Method::Toksvig, Method::Vmf];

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
    };
    let power = match e.roughness {
        Some((path, channel)) => PowerSource::RoughnessMap {
            path: data.join(path),
            channel,
        },
        None => PowerSource::Constant(POWER),
    };
    let (m, _, _) =
        load_lobes(&data.join(normal), &opts, &power, 1.0).map_err(|e| e.to_string())?;
    Ok(crop(&m, CROP_W, CROP_H))
}

/// Evaluation options of the table (fewer texels than `mipfit eval`'s default, to keep the
/// test quick).
pub fn eval_options() -> EvalOptions {
    EvalOptions {
        max_texels: 24,
        ..EvalOptions::default()
    }
}

/// One row: per level, the mean e/∫T² of each method in [`METHODS`] order.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub name: String,
    pub levels: Vec<[f64; 4]>,
}

/// Computes the row of one entry: the fit scored beside the baselines
/// ([`crate::scores::score_with_baselines`]).
pub fn row(e: &Entry, data: &Path) -> Result<Row, String> {
    let l0 = level0(e, data)?;
    let fit = build_chain(&l0, &FitOptions::default(), &|_| {}).0;
    let scores = score_with_baselines(&l0, &fit.levels, &eval_options());
    Ok(Row {
        name: e.name.clone(),
        levels: scores
            .iter()
            .map(|s| {
                [
                    s.mean_relative_error[0],
                    s.mean_relative_error[1],
                    s.mean_relative_error[2],
                    s.mean_relative_error[3],
                ]
            })
            .collect(),
    })
}

/// The table as JSON (what the test compares against).
pub fn to_json(rows: &[Row]) -> serde_json::Value {
    serde_json::json!({
        "crop": [CROP_W, CROP_H],
        "power": POWER,
        "columns": METHODS.iter().map(|m| m.name()).collect::<Vec<_>>(),
        "rows": rows.iter().map(|r| serde_json::json!({"name": r.name, "levels": r.levels})).collect::<Vec<_>>(),
    })
}

/// Parses [`to_json`]'s output.
pub fn from_json(v: &serde_json::Value) -> Option<Vec<Row>> {
    v["rows"]
        .as_array()?
        .iter()
        .map(|r| {
            let levels = r["levels"]
                .as_array()?
                .iter()
                .map(|l| {
                    let a = l.as_array()?;
                    Some([
                        a.first()?.as_f64()?,
                        a.get(1)?.as_f64()?,
                        a.get(2)?.as_f64()?,
                        a.get(3)?.as_f64()?,
                    ])
                })
                .collect::<Option<Vec<_>>>()?;
            Some(Row {
                name: r["name"].as_str()?.to_string(),
                levels,
            })
        })
        .collect()
}

/// The table as Markdown, with its do-not-edit header.
pub fn to_markdown(rows: &[Row]) -> String {
    let mut s = String::new();
    s.push_str("<!-- DO NOT EDIT: generated by `cargo run --release -p mipfit-cli --example quality_table`; checked by crates/mipfit-cli/tests/quality.rs -->\n");
    s.push_str("# Quality table\n\n");
    s.push_str(&format!(
        "Mean error `e/∫T²` (eq. 4, relative to the target's energy; lower is better) of each method per MIP level, \
         measured by the independent estimator of `mipfit_core::eval` (24 texels per level, evenly spread) against the \
         level-0 truth. Inputs: a {CROP_W}×{CROP_H} centre crop of every normal map in `../shared/data` at constant \
         power p = {POWER} (DirectX maps decoded with `--normal-y down`), three maps with their own roughness maps, \
         and the procedural patterns. Ratios are fit ÷ baseline (below 1: the fit is better).\n\n"
    ));
    let table = RatioTable {
        columns: METHODS.iter().map(|m| m.name().to_string()).collect(),
        rows: rows
            .iter()
            .flat_map(|r| {
                r.levels.iter().enumerate().map(|(i, l)| RatioRow {
                    group: if i == 0 {
                        r.name.clone()
                    } else {
                        String::new()
                    },
                    level: i as u32 + 1,
                    size: (0, 0),
                    values: l.to_vec(),
                })
            })
            .collect(),
    };
    s.push_str(&table.to_markdown());
    let all: Vec<&[f64; 4]> = rows.iter().flat_map(|r| r.levels.iter()).collect();
    let worst = |j: usize| {
        all.iter()
            .map(|l| if l[j] > 0.0 { l[0] / l[j] } else { 0.0 })
            .fold(0.0, f64::max)
    };
    let geo = |j: usize| {
        let v: Vec<f64> = all
            .iter()
            .filter(|l| l[j] > 0.0 && l[0] > 0.0)
            .map(|l| (l[0] / l[j]).ln())
            .collect();
        (v.iter().sum::<f64>() / v.len().max(1) as f64).exp()
    };
    s.push_str(&format!(
        "\nSummary over {} (map, level) cells: fit ÷ toksvig is at most {:.3} (geometric mean {:.3}); fit ÷ vmf at most {:.3} (geometric mean {:.3}); fit ÷ linear geometric mean {:.3}.\n",
        all.len(),
        worst(2),
        geo(2),
        worst(3),
        geo(3),
        geo(1)
    ));
    s
}
