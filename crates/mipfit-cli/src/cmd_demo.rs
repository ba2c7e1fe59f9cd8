//! `mipfit demo`: the whole job on a built-in procedural map — vertical stripes, as the
//! patent's FIG. 1B — writing `./mipfit-demo/` (chain, previews, eval table, the comparison
//! report of every renderer on the Stanford bunny, as FIG. 1, 2 and 4, and on Spot, a unique
//! UV layout; and the GGX floor, [`crate::demo_floor`]) and saying where.

use crate::args::OutputArgs;
use crate::cmd_fit::{fit_with_progress, report_table};
use crate::exit::Fail;
use crate::output::print;
use crate::progress::note;
use crate::Context;
use clap::Args;
use mipfit_cli::scores::score_with_baselines;
use mipfit_core::aniso::{fit_anisotropy, AnisoOptions, LobeShape};
use mipfit_core::eval::EvalOptions;
use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::{Brdf, FitOptions, Named};
use mipfit_jobs::eval::{implied_vmf_constant, scores_json, table, vmf_constant_line};
use mipfit_mesh::MeshLimits;
use mipfit_render::render::{Mode, RenderOptions};
use mipfit_render::setup::{MaterialSource, MeshSource, SceneSetup, View};
use mipfit_render::shading::{default_ks, Surface, DEFAULT_KD};
use std::path::Path;

#[derive(Args, Debug)]
#[command(mut_arg("output", |a| a
    .help("Output directory (created; the demo's own files in it are replaced)")
    .value_name("DIR")
    .required(false)
    .default_value("mipfit-demo")))]
#[command(mut_arg("force", |a| a.hide(true)))]
pub struct DemoArgs {
    #[command(flatten)]
    pub out: OutputArgs,
    /// Size of the procedural map (square).
    #[arg(long, value_name = "N", default_value_t = 256)]
    pub size: u32,
    /// Specular power of the map.
    #[arg(
        long,
        value_name = "P",
        default_value_t = 128.0,
        allow_negative_numbers = true
    )]
    pub power: f32,
    /// Image size of the rendered comparison.
    #[arg(long, value_name = "WxH", default_value = "256x256", value_parser = crate::scene_args::parse_size)]
    pub image: (u32, u32),
    /// Lobe model of the chain, its baselines and the renders (ggx: Cook–Torrance, SPEC §7).
    #[arg(long, value_parser = crate::args::named::<Brdf>(), default_value = "blinn-phong")]
    pub brdf: Brdf,
    /// Skip the rendered comparison (chain and eval only).
    #[arg(long)]
    pub no_render: bool,
    /// Skip the web page (OUT/web/: three.js, linear mips beside mipfit's).
    #[arg(long)]
    pub no_web: bool,
}

pub fn run(a: &DemoArgs, ctx: &Context) -> Result<(), Fail> {
    let quiet = ctx.quiet;
    let out = a.out.path();
    if a.size == 0 || a.size > 8192 {
        return Err(Fail::Usage(format!(
            "--size must be in 1..=8192 (got {})",
            a.size
        )));
    }
    crate::exit::require_positive("--power", a.power)?;
    let pattern = Pattern::Stripes {
        period: 16.0,
        tilt_deg: 30.0,
    };
    let level0 = lobe_map(&pattern, a.size, a.size, a.power, 1.0);
    note(
        quiet,
        &format!(
            "demo: {0}x{0} vertical stripes (period 16 texels, ±30°), p = {1}, {2} lobes",
            a.size,
            a.power,
            a.brdf.name()
        ),
    );
    let fit_options = FitOptions {
        brdf: a.brdf,
        ..FitOptions::default()
    };
    let (mut chain, reports, _, secs) =
        fit_with_progress(level0, &fit_options, LobeShape::Iso, quiet);
    chain.info.input_convention = "normal-y=up".into();
    chain.info.power_source = format!("power={} (procedural stripes)", a.power);
    std::fs::create_dir_all(out)
        .map_err(|e| Fail::Io(format!("{}: cannot create directory: {e}", out.display())))?;
    let chain_path = out.join("stripes.ktx2");
    mipfit_io::write_chain(&chain_path, &chain, true)?;
    let previews = out.join("previews");
    mipfit_io::write_previews(&previews, &chain, true)?;

    note(quiet, "demo: scoring the chain against the level-0 truth…");
    let eval = EvalOptions {
        brdf: a.brdf,
        ..EvalOptions::default()
    };
    let scores = score_with_baselines(&chain.levels[0], &chain.levels, &eval);
    let mut text = format!(
        "mipfit demo: {0}x{0} vertical stripes, p = {1}, fitted in {secs:.2} s\n\n",
        a.size, a.power
    );
    text.push_str(&report_table(&reports, mipfit_core::fit::Method::Fit));
    text.push('\n');
    text.push_str(&table("fit", &scores, &eval));
    let implied = (a.brdf == Brdf::BlinnPhong)
        .then(|| implied_vmf_constant(&chain.levels[0], &chain))
        .flatten();
    if let Some(c) = implied {
        text.push_str(&vmf_constant_line(c, "the fit"));
    }
    mipfit_io::write_atomic(&out.join("eval.txt"), text.as_bytes(), true)?;
    let json = serde_json::json!({
        "pattern": "stripes", "size": a.size, "power": a.power, "brdf": a.brdf.name(), "fit_seconds": secs,
        "chain": chain_path.display().to_string(),
        "levels": scores_json("fit", &scores, &eval),
    });
    mipfit_io::write_atomic(
        &out.join("eval.json"),
        serde_json::to_string_pretty(&json)
            .unwrap_or_default()
            .as_bytes(),
        true,
    )?;
    if a.out.json() {
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&json).unwrap_or_default()
        ))?;
    } else {
        print(&text)?;
    }
    // The floor and the web page show GGX lobes: the demo's chain when it is GGX, else the
    // GGX fit of the same map, made once for both.
    let ggx = if a.brdf == Brdf::Ggx || (a.no_render && a.no_web) {
        None
    } else {
        note(
            quiet,
            "demo: fitting the GGX chain of the same map (floor, web page)…",
        );
        let opts = FitOptions {
            brdf: Brdf::Ggx,
            ..FitOptions::default()
        };
        Some(fit_with_progress(chain.levels[0].clone(), &opts, LobeShape::Iso, quiet).0)
    };
    let ggx = ggx.as_ref().unwrap_or(&chain);
    // The same chain with anisotropic lobes (KHR_materials_anisotropy), for both as well.
    let aniso = (!(a.no_render && a.no_web)).then(|| {
        note(
            quiet,
            "demo: fitting the anisotropic lobes of the GGX chain (floor, web page)…",
        );
        let mut an = ggx.clone();
        fit_anisotropy(&mut an, &AnisoOptions::default(), &|_| {});
        an
    });
    if !a.no_render {
        render_report(a, &chain_path, ctx)?;
        let floor = crate::demo_floor::render_floor(
            &out.join("report-floor"),
            ggx,
            aniso.as_ref().expect("fitted for the floor"),
            (a.image.0 * 3 / 2, (a.image.0 * 3 / 4).max(1)),
            quiet,
        )?;
        note(
            quiet,
            &format!(
                "demo: the floor (GGX):\n{}",
                crate::cmd_compare::summary_table(&floor)
            ),
        );
    }
    if !a.no_web {
        crate::demo_web::write(out, ggx, aniso.as_ref().expect("fitted for the page"), ctx)?;
    }
    note(
        quiet,
        &format!(
            "demo: wrote {} (chain), {}/ (per-level previews; level-00-normal.png is the input), {} and {}",
            chain_path.display(),
            previews.display(),
            out.join("eval.txt").display(),
            out.join("eval.json").display()
        ),
    );
    Ok(())
}

/// The demo's two comparisons of every renderer: the bunny (`OUT/report/`, the patent's
/// figures) and Keenan Crane's Spot (`OUT/report-spot/`, a unique UV layout, where
/// texture-space lighting has no overlapping texels).
fn render_report(a: &DemoArgs, chain_path: &Path, ctx: &Context) -> Result<(), Fail> {
    let bunny = "the Stanford bunny with vertical stripes (the patent's FIG. 1, 2 and 4; cylindrical UVs, which overlap at the ears and stretch on horizontal surfaces)";
    let spot = "Keenan Crane's Spot with the same stripes (its own unique UV layout: no overlaps)";
    render_one(a, chain_path, "bunny", [0.0, 0.0], bunny, "report", ctx)?;
    // Spot faces −Z: seen from the front right and a little above.
    render_one(
        a,
        chain_path,
        "spot",
        [135.0, 15.0],
        spot,
        "report-spot",
        ctx,
    )
}

fn render_one(
    a: &DemoArgs,
    chain_path: &Path,
    mesh: &str,
    orbit: [f32; 2],
    what: &str,
    folder: &str,
    ctx: &Context,
) -> Result<(), Fail> {
    let quiet = ctx.quiet;
    let setup = SceneSetup {
        mesh: MeshSource::Builtin(mesh.to_string()),
        material: MaterialSource::Chain(chain_path.to_path_buf()),
        lights_view: Vec::new(),
        light_intensity: 1.0,
        orbit,
        surface: Surface {
            kd: DEFAULT_KD,
            ks: default_ks(a.brdf),
            ..Surface::default()
        },
        explicit_kd: false,
        distant_tolerance: mipfit_core::distant::DEFAULT_TOLERANCE,
        mesh_limits: MeshLimits::default(),
    };
    let view = View {
        distance: 3.0,
        size: a.image,
        fov_y_deg: 40.0,
        orbit: setup.orbit,
        pan: [0.0, 0.0],
    };
    let options = RenderOptions {
        mode: Mode::Tsl,
        spp: 64,
        ..RenderOptions::default()
    };
    let scene = setup
        .load(&mut |_, _| unreachable!("the demo's material is a chain"))?
        .scene;
    let path = mipfit_report::compare::CameraPath {
        distances: mipfit_report::compare::dolly(3.0, 32.0, 5),
        frames: 4,
        pan_step: [0.25, 0.125],
        pan: view.pan,
        orbit: view.orbit,
        fov_y_deg: view.fov_y_deg,
    };
    let vars = crate::cmd_compare::variants(&options, true);
    note(
        quiet,
        &format!("demo: rendering every mode along a dolly: {what}…"),
    );
    let c = crate::cmd_compare::compare_with_progress(
        &[&scene],
        &vars,
        &path,
        view.size,
        false,
        quiet,
    )?;
    let dir = a.out.path().join(folder);
    let description = crate::cmd_compare::describe(&setup, &view, &options, &scene);
    let mut intro = vec![format!(
        "mipfit demo: {what}, every renderer along a dolly from near to far with a sub-pixel pan at each stop, scored against the supersampled reference (eq. 1)."
    )];
    intro.extend(crate::cmd_compare::intro(&setup, &view, &options, &scene));
    let files = mipfit_report::compare::write_comparison(
        &dir,
        &c,
        &format!("mipfit demo: texture-space lighting on the {mesh}"),
        intro,
        &description,
        mipfit_report::compare::Animation::Gif,
        true,
    )?;
    // stdout stays the eval table (eval.txt); the comparison's table goes beside its report.
    mipfit_io::write_atomic(
        &dir.join("summary.txt"),
        crate::cmd_compare::summary_table(&c).as_bytes(),
        true,
    )?;
    note(
        quiet,
        &format!("demo: report written to {}", files[3].display()),
    );
    Ok(())
}
