//! The five rendering modes and the frame statistics every command reports.
//!
//! | mode | what each pixel does |
//! |---|---|
//! | `screen-linear` | trilinearly filtered lobes of the *linear* chain (normalized mean normal, mean power: eq. 2, what games do), shaded once |
//! | `screen-fitted` | trilinearly filtered lobes of the *fitted* chain, shaded once |
//! | `tsl` | the patent: texture-space lighting at the selected level `m` ([`crate::level`]), sampled on screen; past the distant level `D` ([`crate::distant`]), `screen-fitted` |
//! | `tsl-full` | texture-space lighting always at level 0 (the fixed-resolution baseline) |
//! | `reference` | eq. 1: `spp` sub-samples on a fixed stratified pattern, each shading the level-0 lobes with bilinear weights at its own UV |
//!
//! Screen passes sample once per pixel at its centre, with analytic UV derivatives, through the
//! Vulkan-rule sampler of [`crate::texture`] (trilinear, or anisotropic with `--aniso N`).

use crate::appearance::Appearance;
use crate::camera::Camera;
use crate::image::Image;
use crate::level::{LevelRule, TexelRates};
use crate::plan::{DirectChain, Feedback, FramePlan, LitPlan, ReadSet};
use crate::raster::{
    perspective_barycentrics, rasterize, uv_derivatives, Hit, ProjectError, Projected, PIXEL_CENTRE,
};
use crate::shading::{shade_point, Light, Surface};
use crate::texture::{
    lobe_chain, lod, sample_filtered, Filter, LobeChain, MipChain, UvDerivatives,
};
use crate::tsl::{shade_texture_space, surface_at};
use mipfit_core::distant::{distant_level, DistantLevel};
use mipfit_core::{build_chain, Brdf, FitOptions, Method, Named, ParamChain};
use mipfit_mesh::Mesh;
use rayon::prelude::*;
use std::time::Instant;

/// A rendering mode (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mode {
    ScreenLinear,
    ScreenFitted,
    Tsl,
    TslFull,
    Reference,
}

impl Named for Mode {
    /// Every mode, in the order reports list them.
    const ALL: &'static [Mode] = &[
        Mode::Reference,
        Mode::ScreenLinear,
        Mode::ScreenFitted,
        Mode::Tsl,
        Mode::TslFull,
    ];

    fn name(self) -> &'static str {
        match self {
            Mode::ScreenLinear => "screen-linear",
            Mode::ScreenFitted => "screen-fitted",
            Mode::Tsl => "tsl",
            Mode::TslFull => "tsl-full",
            Mode::Reference => "reference",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Mode::ScreenLinear => "per-pixel shading of trilinearly filtered normals and power (eq. 2; what games do)",
            Mode::ScreenFitted => "per-pixel shading of the trilinearly filtered fitted chain",
            Mode::Tsl => "texture-space lighting at the selected level m; screen-fitted past the distant level",
            Mode::TslFull => "texture-space lighting always at level 0",
            Mode::Reference => "eq. 1 ground truth by stratified supersampling",
        }
    }
}

/// Shown by [`Named::name`].
impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Serialized by [`Named::name`].
impl serde::Serialize for Mode {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// A material ready to render: the fitted chain, the linear chain of the same level 0, the
/// distant level, and the base colour and metallic where a glTF material gives them.
#[derive(Clone, Debug)]
pub struct Material {
    /// The lobe model of both chains (from the chain's metadata).
    pub brdf: Brdf,
    /// The fitted chain, with its anisotropy where it has one ([`lobe_chain`]).
    pub fitted: LobeChain,
    /// The linear chain (isotropic).
    pub linear: LobeChain,
    pub distant: DistantLevel,
    /// Per-texel `kd` and `F0` ([`Appearance`], the chains' sizes); `None`: the scene's
    /// [`Surface`] everywhere.
    pub appearance: Option<Appearance>,
}

impl Material {
    /// Prepares a material from a fitted parameter chain: builds its linear chain (eq. 2; for
    /// GGX the linear baseline of SPEC §7) from level 0 and takes the distant level for tolerance `tolerance` from the chain's metadata
    /// ([`mipfit_core::distant::from_metadata`]) or computes it.
    pub fn new(chain: &ParamChain, tolerance: f64) -> Material {
        // The linear chain of the chain's own model: for GGX, box-filtered normals and
        // perceptual roughness (what engines do by default), not Blinn-Phong power.
        let linear_opts = FitOptions {
            brdf: chain.info.brdf,
            method: Method::Linear,
            ..FitOptions::default()
        };
        let (linear, _) = build_chain(&chain.levels[0], &linear_opts, &|_| {});
        let fitted = lobe_chain(chain);
        // The distant level `mipfit fit` stored, when it used this tolerance; else computed
        // on the isotropic lobes (the distant-level measure compares `N, k` and the shape).
        let distant =
            mipfit_core::distant::from_metadata(&chain.info.extra, fitted.levels.len(), tolerance)
                .unwrap_or_else(|| {
                    let iso = mipfit_core::mip::lobe_chain(chain);
                    distant_level(chain.info.brdf, &iso, tolerance)
                });
        Material {
            brdf: chain.info.brdf,
            fitted,
            linear: lobe_chain(&linear),
            distant,
            appearance: None,
        }
    }

    /// The surface at a screen sample: the scene's, or the appearance's filtered at `uv` with
    /// the lobes' sampler ([`sample_filtered`], the same LOD, probes and taps).
    #[inline]
    pub fn surface_at(
        &self,
        scene: &Surface,
        uv: [f32; 2],
        d: &UvDerivatives,
        filter: Filter,
    ) -> Surface {
        match &self.appearance {
            Some(a) => a.surface(scene, sample_filtered(&a.levels, uv, d, filter).0),
            None => *scene,
        }
    }

    /// The surface at texel `(x, y)` of level `level` (`REPEAT`): the scene's, or the
    /// appearance's texel there.
    #[inline]
    pub fn surface_of_texel(&self, scene: &Surface, level: u32, x: i64, y: i64) -> Surface {
        match &self.appearance {
            Some(a) => a.surface(scene, a.levels.level(level).fetch(x, y)),
            None => *scene,
        }
    }

    /// Level-0 size of the material's textures.
    pub fn size(&self) -> (u32, u32) {
        (self.fitted.width0, self.fitted.height0)
    }

    /// Number of levels of the chain.
    pub fn level_count(&self) -> u32 {
        self.fitted.levels.len() as u32
    }
}

/// Everything but the camera: mesh, material, lights, surface scales.
#[derive(Clone, Debug)]
pub struct Scene {
    pub mesh: Mesh,
    pub material: Material,
    /// Least texel movement of every triangle on the material's level-0 size.
    pub rates: TexelRates,
    pub lights: Vec<Light>,
    pub surface: Surface,
}

impl Scene {
    /// Assembles a scene (computes the mesh's texel rates for the material's size).
    pub fn new(mesh: Mesh, material: Material, lights: Vec<Light>, surface: Surface) -> Scene {
        let (w, h) = material.size();
        let rates = TexelRates::new(&mesh, w, h);
        Scene {
            mesh,
            material,
            rates,
            lights,
            surface,
        }
    }
}

/// How to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    pub mode: Mode,
    /// Sub-samples per pixel of `reference` (a perfect square).
    pub spp: u32,
    pub filter: Filter,
    /// Cull back-facing and off-screen triangles from the texture-space pass.
    pub cull: bool,
    /// Replaces the material's distant level (`tsl` only).
    pub distant_override: Option<u32>,
    /// How `tsl` picks its level.
    pub level_rule: LevelRule,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            mode: Mode::Tsl,
            spp: 64,
            filter: Filter::Trilinear,
            cull: true,
            distant_override: None,
            level_rule: LevelRule::Bound,
        }
    }
}

/// What one frame cost and which levels it used.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FrameStats {
    pub mode: Mode,
    /// What was actually rendered: `tsl` becomes `screen-fitted` past the distant level.
    pub shaded_as: Mode,
    /// Level `m` of this frame by the options' rule (computed for every mode, used by `tsl`).
    pub level_m: u32,
    /// The LOD lower bound `m` came from.
    pub lambda_min: f32,
    pub level_rule: LevelRule,
    /// The patent's geometric bound, whatever the rule.
    pub level_bound: u32,
    /// Level at which the texture-space pass ran (`tsl`, `tsl-full`), else `None`.
    pub lit_level: Option<u32>,
    pub distant_level: u32,
    /// Texels shaded by the BRDF in texture space.
    pub texels_shaded: u64,
    pub gutter_texels: u64,
    pub overlapping_texels: u64,
    /// Pixels whose centre sees the mesh.
    pub pixels_covered: u64,
    /// BRDF evaluations on screen (per pixel, per sub-sample tap for `reference`).
    pub screen_shades: u64,
    /// Finest level the screen sampler read (`None` when no pixel was covered).
    pub finest_level_read: Option<u32>,
    /// Smallest `λ` the screen sampler computed (after clamping to the stored levels).
    pub lambda_read_min: Option<f32>,
    pub seconds: f64,
}

/// A rendered frame.
#[derive(Clone, Debug)]
pub struct Frame {
    pub image: Image,
    /// Pixels all of whose `reference` sub-samples see the mesh (for screen modes: the centre
    /// sees it). Metrics are taken over the pixels both frames cover fully.
    pub covered: Vec<bool>,
    pub stats: FrameStats,
}

/// Why a frame cannot be rendered.
#[derive(Clone, Debug, PartialEq)]
pub enum RenderError {
    /// The camera is inside the object (a vertex is not in front of it).
    CameraInside,
    /// `spp` is not a perfect square ≥ 1.
    BadSpp(u32),
    /// Zero image size.
    EmptyImage,
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderError::CameraInside => f.write_str(
                "the camera is inside the object (a vertex is at or behind the camera plane)",
            ),
            RenderError::BadSpp(n) => write!(
                f,
                "sub-samples per pixel must be a perfect square (1, 4, 16, 64, 256, …), got {n}"
            ),
            RenderError::EmptyImage => f.write_str("the image size must be at least 1x1"),
        }
    }
}

impl std::error::Error for RenderError {}

/// The fixed stratified sub-sample pattern of `reference`: an `n × n` grid (`n² = spp`) with
/// one point per cell, jittered by the R2 low-discrepancy sequence (Roberts 2018) — no
/// randomness, so any two renderers (CPU, GPU) agree.
pub fn stratified_pattern(spp: u32) -> Result<Vec<[f32; 2]>, RenderError> {
    let n = (spp as f64).sqrt().round() as u32;
    if spp == 0 || n * n != spp {
        return Err(RenderError::BadSpp(spp));
    }
    const A1: f64 = 0.754_877_666_246_692_7;
    const A2: f64 = 0.569_840_290_998_053_3;
    let mut out = Vec::with_capacity(spp as usize);
    for j in 0..n {
        for i in 0..n {
            let k = (j * n + i) as f64;
            let (r1, r2) = ((0.5 + k * A1).fract(), (0.5 + k * A2).fract());
            out.push([
                ((i as f64 + r1) / n as f64) as f32,
                ((j as f64 + r2) / n as f64) as f32,
            ]);
        }
    }
    if spp == 1 {
        out[0] = [0.5, 0.5];
    }
    Ok(out)
}

/// Renders one frame: plans it ([`FramePlan::new`]), then runs the passes the plan names.
pub fn render(scene: &Scene, cam: &Camera, opts: &RenderOptions) -> Result<Frame, RenderError> {
    let start = Instant::now();
    let material = &scene.material;
    // The screen pass's visibility and LOD: computed first by the feedback rule (which needs
    // its LODs), else after planning; the reference rasterizes its own sub-samples.
    let mut early: Option<(Projected, Vec<Option<PixelSurface>>)> = None;
    let plan = FramePlan::new(scene, cam, opts, |so_far| {
        let projected = project(scene, cam)?;
        let visibility = screen_visibility(scene, &projected);
        let feedback = screen_feedback(scene, &visibility, so_far);
        early = Some((projected, visibility));
        Ok::<Feedback, RenderError>(feedback)
    })?;
    let (projected, visibility) = match early {
        Some(e) => e,
        None => {
            let projected = project(scene, cam)?;
            let visibility = if plan.mode == Mode::Reference {
                Vec::new()
            } else {
                screen_visibility(scene, &projected)
            };
            (projected, visibility)
        }
    };
    let mut stats = plan.stats();
    let (pixels, covered) = match (plan.shaded_as, plan.direct_chain(), &plan.lit) {
        (Mode::Reference, _, _) => {
            render_reference(scene, cam, &projected, &plan.pattern, &mut stats)
        }
        (_, Some(direct), _) => {
            let chain = match direct {
                DirectChain::Linear => &material.linear,
                DirectChain::Fitted => &material.fitted,
            };
            screen_direct(scene, cam, &visibility, chain, plan.filter, &mut stats)
        }
        (_, None, Some(lit)) => screen_tsl(scene, cam, &visibility, lit, plan.filter, &mut stats),
        (mode, None, None) => unreachable!("the plan gives {} a pass", mode.name()),
    };
    if plan.mode != Mode::Reference {
        stats.pixels_covered = covered.iter().filter(|&&c| c).count() as u64;
    }
    stats.seconds = start.elapsed().as_secs_f64();
    Ok(Frame {
        image: Image {
            width: cam.width,
            height: cam.height,
            pixels: pixels.into_iter().map(|v| [v, v, v]).collect(),
        },
        covered,
        stats,
    })
}

/// What the feedback rules of `plan` need from the screen pass's `visibility`: its smallest
/// LOD ([`LevelRule::Feedback`]) or the texels it reads ([`LevelRule::TexelFeedback`]). The GPU
/// renderer calls it too for the per-texel rule, so that both light the same texels.
pub fn screen_feedback(
    scene: &Scene,
    visibility: &[Option<PixelSurface>],
    plan: &FramePlan,
) -> Feedback {
    let material = &scene.material;
    match plan.level_rule {
        LevelRule::TexelFeedback => {
            let samples: Vec<([f32; 2], UvDerivatives)> =
                visibility.iter().flatten().map(|v| (v.uv, v.d)).collect();
            Feedback::Reads(ReadSet::of_samples(&material.fitted, &samples, plan.filter))
        }
        _ => {
            let (w0, h0) = material.size();
            Feedback::MinLod(
                visibility
                    .iter()
                    .flatten()
                    .map(|v| lod(&v.d, w0, h0, plan.filter).lambda)
                    .fold(f32::INFINITY, f32::min),
            )
        }
    }
}

/// The mesh projected by the camera (after planning, which checked the camera).
fn project(scene: &Scene, cam: &Camera) -> Result<Projected, RenderError> {
    Projected::new(&scene.mesh, cam).map_err(|e| match e {
        ProjectError::CameraInside { .. } => RenderError::CameraInside,
    })
}

/// One screen pixel's result: radiance, whether the centre saw the mesh, what the sampler read.
type PixelOut = (f32, bool, Option<(u32, f32)>);

fn collect_screen(out: Vec<PixelOut>, stats: &mut FrameStats) -> (Vec<f32>, Vec<bool>) {
    let mut finest: Option<u32> = None;
    let mut lambda: Option<f32> = None;
    let mut shades = 0u64;
    let mut values = Vec::with_capacity(out.len());
    let mut covered = Vec::with_capacity(out.len());
    for (v, c, read) in out {
        values.push(v);
        covered.push(c);
        if let Some((l, lam)) = read {
            shades += 1;
            finest = Some(finest.map_or(l, |f| f.min(l)));
            lambda = Some(lambda.map_or(lam, |x| x.min(lam)));
        }
    }
    stats.finest_level_read = finest;
    stats.lambda_read_min = lambda;
    stats.screen_shades += shades;
    (values, covered)
}

/// What the screen pass knows about one covered pixel centre before shading.
#[derive(Clone, Copy, Debug)]
pub struct PixelSurface {
    pub uv: [f32; 2],
    pub pos: glam::Vec3,
    pub frame: crate::shading::Frame,
    pub d: UvDerivatives,
}

/// The screen pass's visibility: per pixel (row-major), the surface at its centre.
pub fn screen_visibility(scene: &Scene, projected: &Projected) -> Vec<Option<PixelSurface>> {
    rasterize(projected, &scene.mesh, &PIXEL_CENTRE, |_, _, hits| {
        hits[0].map(|hit| {
            let (uv, pos, frame) = hit_surface(scene, projected, &hit);
            let d = uv_derivatives(projected, &scene.mesh, &hit);
            PixelSurface { uv, pos, frame, d }
        })
    })
}

/// `screen-linear` / `screen-fitted`: filter the lobes, shade once per pixel.
fn screen_direct(
    scene: &Scene,
    cam: &Camera,
    visibility: &[Option<PixelSurface>],
    chain: &LobeChain,
    filter: Filter,
    stats: &mut FrameStats,
) -> (Vec<f32>, Vec<bool>) {
    let out: Vec<PixelOut> = visibility
        .par_iter()
        .map(|px| {
            let Some(s) = px else {
                return (0.0, false, None);
            };
            let (texel, info) = sample_filtered(chain, s.uv, &s.d, filter);
            let surface = scene
                .material
                .surface_at(&scene.surface, s.uv, &s.d, filter);
            let v = shade_point(
                scene.material.brdf,
                &texel,
                &s.frame,
                s.pos,
                cam.eye,
                &scene.lights,
                &surface,
            );
            (v, true, Some((info.finest_level, info.lambda)))
        })
        .collect();
    collect_screen(out, stats)
}

/// `tsl` / `tsl-full`: light the texture at the selected level, then sample it on screen.
fn screen_tsl(
    scene: &Scene,
    cam: &Camera,
    visibility: &[Option<PixelSurface>],
    plan: &LitPlan,
    filter: Filter,
    stats: &mut FrameStats,
) -> (Vec<f32>, Vec<bool>) {
    let lit = shade_texture_space(
        &scene.mesh,
        &scene.material,
        plan,
        cam,
        &scene.lights,
        &scene.surface,
    );
    stats.texels_shaded = lit.texels_shaded;
    stats.gutter_texels = lit.gutter_texels;
    stats.overlapping_texels = lit.overlapping_texels;
    let chain: &MipChain<1> = &lit.chain;
    let out: Vec<PixelOut> = visibility
        .par_iter()
        .map(|px| {
            let Some(s) = px else {
                return (0.0, false, None);
            };
            let (v, info) = sample_filtered(chain, s.uv, &s.d, filter);
            (v[0], true, Some((info.finest_level, info.lambda)))
        })
        .collect();
    let r = collect_screen(out, stats);
    // Texture-space lighting shades no texel on screen: count only its texels.
    stats.screen_shades = 0;
    r
}

/// UV, position and frame at a hit (perspective-correct).
#[inline]
fn hit_surface(
    scene: &Scene,
    projected: &Projected,
    hit: &Hit,
) -> ([f32; 2], glam::Vec3, crate::shading::Frame) {
    let b = perspective_barycentrics(projected, &scene.mesh, hit);
    let tri = scene.mesh.triangles[hit.tri as usize];
    let mut uv = [0.0f32; 2];
    for k in 0..3 {
        let t = scene.mesh.uvs[tri[k] as usize];
        uv[0] += b[k] * t[0];
        uv[1] += b[k] * t[1];
    }
    let (pos, frame) = surface_at(&scene.mesh, tri, b);
    (uv, pos, frame)
}

/// `reference`: eq. 1 by supersampling the level-0 lobes.
fn render_reference(
    scene: &Scene,
    cam: &Camera,
    projected: &Projected,
    pattern: &[[f32; 2]],
    stats: &mut FrameStats,
) -> (Vec<f32>, Vec<bool>) {
    let level0 = &scene.material.fitted.levels[0];
    let brdf = scene.material.brdf;
    let out = rasterize(projected, &scene.mesh, pattern, |_, _, hits| {
        let mut sum = 0.0f32;
        let mut seen = 0u32;
        let mut shades = 0u64;
        for hit in hits.iter().flatten() {
            let (uv, pos, frame) = hit_surface(scene, projected, hit);
            for ((x, y), w) in level0.bilinear_taps(uv) {
                if w > 0.0 {
                    let t = level0.fetch(x, y);
                    let surface = scene.material.surface_of_texel(&scene.surface, 0, x, y);
                    sum += w * shade_point(brdf, &t, &frame, pos, cam.eye, &scene.lights, &surface);
                    shades += 1;
                }
            }
            seen += 1;
        }
        (
            sum / hits.len() as f32,
            seen as usize == hits.len(),
            seen > 0,
            shades,
        )
    });
    let mut values = Vec::with_capacity(out.len());
    let mut covered = Vec::with_capacity(out.len());
    for (v, full, any, shades) in out {
        values.push(v);
        covered.push(full);
        stats.screen_shades += shades;
        if any {
            stats.pixels_covered += 1;
        }
    }
    (values, covered)
}
