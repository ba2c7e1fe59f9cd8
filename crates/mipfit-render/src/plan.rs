//! The decisions of one frame, made once for both renderers: [`FramePlan`].
//!
//! Before any pixel is shaded a frame needs to know: whether the camera sees the whole mesh in
//! front of it (and the depth range it spans), the sampler's anisotropy `N`, the level `m`
//! under the patent's bound and under the frame's rule ([`crate::level`]), the distant level
//! `D` ([`crate::distant`]) and so what the mode is actually rendered as (`tsl` becomes
//! `screen-fitted` at `m ≥ D`), the level of the texture-space pass and the triangles it
//! shades (culling, [`crate::tsl::culled`]), and the sub-sample pattern of `reference`. The CPU
//! renderer ([`crate::render::render`]) and the GPU renderer (`mipfit-gpu`) both build this
//! plan and only execute it, so that the two cannot disagree on a decision.
//!
//! The feedback rule needs the screen pass's own LODs, which each renderer computes its own way
//! (the CPU from its visibility pass, the GPU in a pre-pass): [`FramePlan::new`] asks for them
//! through a callback, only when the rule needs them.

use crate::camera::Camera;
use crate::level::{level_from_lambda, select_level, LevelRule, LevelSelection};
use crate::render::{stratified_pattern, FrameStats, Mode, RenderError, RenderOptions, Scene};
use crate::texture::{for_each_tap, lod, Filter, LobeChain, UvDerivatives};
use crate::tsl::culled;
use glam::Vec3;
use mipfit_mesh::Mesh;
use rayon::prelude::*;

/// Nearest view depth a vertex may have (world units in front of the camera plane): a mesh with
/// a vertex nearer than this, or behind the camera, is refused ([`RenderError::CameraInside`]).
/// The CPU rasterizer and the GPU's near clipping plane both derive from it.
pub const NEAR: f32 = 1.0e-4;

/// View depths of the nearest and farthest vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthRange {
    pub near: f32,
    pub far: f32,
}

/// Whether a vertex at view depth `z` is far enough in front of the camera ([`NEAR`]).
#[inline]
pub fn in_front(z: f32) -> bool {
    !(z.is_nan() || z <= NEAR)
}

impl DepthRange {
    /// The view depth of every vertex must exceed [`NEAR`] ([`in_front`]).
    ///
    /// # Errors
    /// [`RenderError::CameraInside`] when a vertex is at or behind `NEAR` (or not a number).
    pub fn of(mesh: &Mesh, cam: &Camera) -> Result<DepthRange, RenderError> {
        let axes = cam.axes();
        let (mut near, mut far) = (f32::INFINITY, f32::NEG_INFINITY);
        for p in &mesh.positions {
            let z = -cam.to_view(&axes, Vec3::from(*p)).z;
            if !in_front(z) {
                return Err(RenderError::CameraInside);
            }
            near = near.min(z);
            far = far.max(z);
        }
        Ok(DepthRange { near, far })
    }
}

/// The texture-space pass of a frame: the level it lights and the triangles it shades.
#[derive(Clone, Debug, PartialEq)]
pub struct LitPlan {
    /// The level `m` of the lit texture (0 for `tsl-full`): the finest level lit.
    pub level: u32,
    /// Indices into the mesh's triangles, in mesh order: every triangle, or those that culling
    /// keeps ([`crate::tsl::culled`]).
    pub triangles: Vec<u32>,
    /// With the per-texel rule ([`LevelRule::TexelFeedback`]): the texels the screen pass
    /// reads, each lit at the finest level it is read (else level `m` is lit whole).
    pub reads: Option<ReadSet>,
}

/// One bit per texel of one level (row-major).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TexelMask {
    pub width: u32,
    pub height: u32,
    bits: Vec<u64>,
}

impl TexelMask {
    /// A mask with no texel set.
    pub fn new(width: u32, height: u32) -> TexelMask {
        TexelMask {
            width,
            height,
            bits: vec![0; (width as usize * height as usize).div_ceil(64)],
        }
    }

    /// Sets texel `(x, y)`.
    #[inline]
    pub fn set(&mut self, x: u32, y: u32) {
        let i = y as usize * self.width as usize + x as usize;
        self.bits[i / 64] |= 1 << (i % 64);
    }

    /// Whether texel `(x, y)` is set.
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> bool {
        let i = y as usize * self.width as usize + x as usize;
        self.bits[i / 64] >> (i % 64) & 1 == 1
    }

    /// Whether texel `i` (row-major) is set.
    #[inline]
    pub fn get_index(&self, i: usize) -> bool {
        self.bits[i / 64] >> (i % 64) & 1 == 1
    }

    /// Number of texels set.
    pub fn count(&self) -> u64 {
        self.bits.iter().map(|b| b.count_ones() as u64).sum()
    }

    /// The mask as 32-bit words (bit `i % 32` of word `i / 32` is texel `i`), for GPU upload.
    pub fn words(&self) -> Vec<u32> {
        let n = (self.width as usize * self.height as usize).div_ceil(32);
        (0..n)
            .map(|w| (self.bits[w / 2] >> (32 * (w % 2))) as u32)
            .collect()
    }

    fn or(mut self, other: &TexelMask) -> TexelMask {
        for (a, b) in self.bits.iter_mut().zip(&other.bits) {
            *a |= b;
        }
        self
    }
}

/// The texels the screen pass reads, level by level: what sampler feedback records (the
/// per-texel rule, [`LevelRule::TexelFeedback`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ReadSet {
    /// The finest level read.
    pub base: u32,
    /// Levels `base …` up to the coarsest level read.
    pub levels: Vec<TexelMask>,
    /// The smallest LOD the screen pass computed.
    pub lambda_min: f32,
}

impl ReadSet {
    /// Every texel [`crate::texture::sample_filtered`] reads at the given pixel samples
    /// (`uv`, derivatives) of `chain` with `filter` ([`crate::texture::for_each_tap`]).
    /// Deterministic: per-thread masks are merged with OR.
    pub fn of_samples(
        chain: &LobeChain,
        samples: &[([f32; 2], UvDerivatives)],
        filter: Filter,
    ) -> ReadSet {
        let n = chain.levels.len();
        let empty = || -> Vec<TexelMask> {
            chain
                .levels
                .iter()
                .map(|l| TexelMask::new(l.width, l.height))
                .collect()
        };
        let masks = samples
            .par_iter()
            .fold(empty, |mut masks, (uv, d)| {
                for_each_tap(chain, *uv, d, filter, |l, x, y| {
                    masks[l as usize].set(x as u32, y as u32)
                });
                masks
            })
            .reduce(empty, |a, b| {
                a.into_iter().zip(&b).map(|(x, y)| x.or(y)).collect()
            });
        let lambda_min = samples
            .iter()
            .map(|(_, d)| lod(d, chain.width0, chain.height0, filter).lambda)
            .fold(f32::INFINITY, f32::min);
        let first = masks.iter().position(|m| m.count() > 0).unwrap_or(n - 1);
        let last = masks.iter().rposition(|m| m.count() > 0).unwrap_or(n - 1);
        ReadSet {
            base: first as u32,
            levels: masks
                .into_iter()
                .skip(first)
                .take(last - first + 1)
                .collect(),
            lambda_min,
        }
    }

    /// The mask of absolute level `level` (`None` outside `base …`).
    pub fn level(&self, level: u32) -> Option<&TexelMask> {
        level
            .checked_sub(self.base)
            .and_then(|i| self.levels.get(i as usize))
    }
}

/// What a renderer measured for a feedback rule before planning the rest.
#[derive(Clone, Debug, PartialEq)]
pub enum Feedback {
    /// [`LevelRule::Feedback`]: the smallest LOD over the covered pixels (`+∞`: none).
    MinLod(f32),
    /// [`LevelRule::TexelFeedback`]: the texels read.
    Reads(ReadSet),
}

/// What one frame will do (module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct FramePlan {
    /// The requested mode.
    pub mode: Mode,
    /// What is rendered: the mode, except `tsl` at `m ≥ D`, which is `screen-fitted`.
    pub shaded_as: Mode,
    pub filter: Filter,
    pub level_rule: LevelRule,
    /// The mesh's view-depth range (the camera sees all of it in front).
    pub depth: DepthRange,
    /// The patent's geometric bound, whatever the rule.
    pub bound: LevelSelection,
    /// The selection under [`FramePlan::level_rule`].
    pub selection: LevelSelection,
    /// `D`: the material's, or the options' override.
    pub distant_level: u32,
    /// Levels of the material's chain.
    pub levels: u32,
    /// The texture-space pass (`tsl` before `D`, `tsl-full`), else `None`.
    pub lit: Option<LitPlan>,
    /// Sub-sample offsets within the pixel (`reference` only; else empty).
    pub pattern: Vec<[f32; 2]>,
}

/// The first step of planning ([`FramePlan::begin`]).
#[derive(Clone, Debug)]
pub enum Planning {
    /// Every decision is made.
    Ready(FramePlan),
    /// The feedback rule needs the screen pass's LODs first ([`PendingPlan::finish`]).
    NeedsFeedback(PendingPlan),
}

/// A plan waiting for the screen pass's smallest LOD (the feedback rule).
#[derive(Clone, Debug)]
pub struct PendingPlan {
    plan: FramePlan,
    cull: bool,
}

impl PendingPlan {
    /// The plan so far: every field but `selection`, `shaded_as` and `lit` is final
    /// (`selection` is still the bound).
    pub fn so_far(&self) -> &FramePlan {
        &self.plan
    }

    /// Completes the plan with what the screen pass measured ([`Feedback`]: its smallest LOD,
    /// or the texels it reads, as the rule asks).
    pub fn finish(mut self, feedback: Feedback, scene: &Scene, cam: &Camera) -> FramePlan {
        let reads = match feedback {
            Feedback::MinLod(lambda_min) => {
                self.plan.selection = LevelSelection {
                    lambda_min,
                    level: level_from_lambda(lambda_min, self.plan.levels),
                };
                None
            }
            Feedback::Reads(reads) => {
                self.plan.selection = LevelSelection {
                    lambda_min: reads.lambda_min,
                    level: reads.base,
                };
                Some(reads)
            }
        };
        self.plan.resolve(scene, cam, self.cull, reads);
        self.plan
    }
}

impl FramePlan {
    /// Plans one frame of `scene` seen by `cam` with `opts` (module doc). `feedback` is called
    /// only for the feedback rules, with the plan so far ([`PendingPlan::so_far`]; its
    /// `level_rule` says which), and returns what the screen pass measured ([`Feedback`]).
    ///
    /// # Errors
    /// Those of [`FramePlan::begin`], and whatever `feedback` returns.
    pub fn new<E: From<RenderError>>(
        scene: &Scene,
        cam: &Camera,
        opts: &RenderOptions,
        feedback: impl FnOnce(&FramePlan) -> Result<Feedback, E>,
    ) -> Result<FramePlan, E> {
        Ok(match FramePlan::begin(scene, cam, opts)? {
            Planning::Ready(plan) => plan,
            Planning::NeedsFeedback(pending) => {
                let f = feedback(pending.so_far())?;
                pending.finish(f, scene, cam)
            }
        })
    }

    /// Plans what needs no pixels: the image size, the camera, the reference pattern, the bound,
    /// the distant level; then, unless the rule is feedback, the rest.
    ///
    /// # Errors
    /// [`RenderError::EmptyImage`], [`RenderError::CameraInside`], [`RenderError::BadSpp`]
    /// (for `reference`).
    pub fn begin(
        scene: &Scene,
        cam: &Camera,
        opts: &RenderOptions,
    ) -> Result<Planning, RenderError> {
        if cam.width == 0 || cam.height == 0 {
            return Err(RenderError::EmptyImage);
        }
        let depth = DepthRange::of(&scene.mesh, cam)?;
        let pattern = match opts.mode {
            Mode::Reference => stratified_pattern(opts.spp)?,
            _ => Vec::new(),
        };
        let levels = scene.material.level_count();
        let bound = select_level(
            &scene.mesh,
            &scene.rates,
            cam,
            levels,
            opts.filter.max_aniso(),
        );
        let mut plan = FramePlan {
            mode: opts.mode,
            shaded_as: opts.mode,
            filter: opts.filter,
            level_rule: opts.level_rule,
            depth,
            bound,
            selection: bound,
            distant_level: opts
                .distant_override
                .unwrap_or(scene.material.distant.level),
            levels,
            lit: None,
            pattern,
        };
        // The per-texel rule lights what `tsl` reads; `tsl-full` lights level 0 whole, and the
        // other modes light nothing, so they need no feedback.
        let needs = match opts.level_rule {
            LevelRule::Bound => false,
            LevelRule::Feedback => true,
            LevelRule::TexelFeedback => opts.mode == Mode::Tsl,
        };
        Ok(if needs {
            Planning::NeedsFeedback(PendingPlan {
                plan,
                cull: opts.cull,
            })
        } else {
            plan.resolve(scene, cam, opts.cull, None);
            Planning::Ready(plan)
        })
    }

    /// With the selection known: the distant switch, the lit level and its triangles.
    fn resolve(&mut self, scene: &Scene, cam: &Camera, cull: bool, reads: Option<ReadSet>) {
        self.shaded_as = match self.mode {
            Mode::Tsl if self.selection.level >= self.distant_level => Mode::ScreenFitted,
            m => m,
        };
        let lit_level = match self.shaded_as {
            Mode::Tsl => Some(self.selection.level),
            Mode::TslFull => Some(0),
            _ => None,
        };
        let mesh = &scene.mesh;
        let reads = reads.filter(|_| self.shaded_as == Mode::Tsl);
        self.lit = lit_level.map(|level| LitPlan {
            level,
            triangles: (0..mesh.triangles.len() as u32)
                .filter(|&t| !(cull && culled(mesh, mesh.triangles[t as usize], cam)))
                .collect(),
            reads,
        });
    }

    /// The chain the screen pass samples directly: the linear chain for `screen-linear`, the
    /// fitted chain for `screen-fitted` (and `tsl` past `D`); `None` for the texture-space and
    /// reference modes.
    pub fn direct_chain(&self) -> Option<DirectChain> {
        match self.shaded_as {
            Mode::ScreenLinear => Some(DirectChain::Linear),
            Mode::ScreenFitted => Some(DirectChain::Fitted),
            _ => None,
        }
    }

    /// The statistics of the frame before any pass ran (the renderers fill in the counts).
    pub fn stats(&self) -> FrameStats {
        FrameStats {
            mode: self.mode,
            shaded_as: self.shaded_as,
            level_m: self.selection.level,
            lambda_min: self.selection.lambda_min,
            level_rule: self.level_rule,
            level_bound: self.bound.level,
            lit_level: self.lit.as_ref().map(|l| l.level),
            distant_level: self.distant_level,
            texels_shaded: 0,
            gutter_texels: 0,
            overlapping_texels: 0,
            pixels_covered: 0,
            screen_shades: 0,
            finest_level_read: None,
            lambda_read_min: None,
            seconds: 0.0,
        }
    }
}

/// Which lobe chain a direct screen pass reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DirectChain {
    /// Eq. 2: normalized mean normals, mean powers (what games do).
    Linear,
    /// The fitted chain.
    Fitted,
}
