//! MIP chains of float texels and the sampler the screen pass uses: point, bilinear, trilinear
//! and anisotropic filtering with the LOD formula of the Vulkan specification.
//!
//! Based on: Vulkan 1.3 specification, "Texel Filtering" / "Scale Factor Operation, Level-of-Detail
//! Operation and Image Level(s) Selection" (ρx, ρy, ρmax, ρmin, η = min(ρmax/ρmin, maxAniso),
//! λ = log2(ρmax/η), `mipmapMode = LINEAR`), and D3D/Vulkan's floor rule for level sizes.
//! Addressing is `REPEAT` on both axes; texel centres are at `(i + ½) / size`.
//!
//! Written here rather than taken from a crate: no Rust crate implements GPU sampling semantics
//! (LOD from derivatives, level rounding, anisotropic footprints) on arbitrary float texels, and
//! the GPU renderer is tested against exactly these rules.

use crate::shading::ANISO_TEXEL;
use mipfit_core::aniso::Aniso;
use mipfit_core::mip::add_scaled;
pub use mipfit_core::mip::{Level, MipChain};
use mipfit_core::{Brdf, ParamChain};

/// Lobe texels as the renderers sample and shade them: `[nx, ny, nz, k, v, d_x, d_y, s]`, the
/// five channels of [`mipfit_core::mip::lobe_chain`] and the anisotropy (SPEC §7: the
/// tangent-space direction `d`, filtered as a vector, and the strength `s`, filtered as a
/// scalar; [`crate::shading::shade_texel`]). Isotropic texels hold `d = (1, 0)`, `s = 0`.
pub type LobeChain = MipChain<ANISO_TEXEL>;

/// The renderers' lobe chain of a parameter chain ([`LobeChain`]): each level's
/// `[nx, ny, nz, k, v]` ([`mipfit_core::mip::lobe_chain`]) and that level's anisotropy
/// ([`ParamChain::aniso`], fitted per level, so every level's own, not a box filter of level
/// 0's). Only GGX has anisotropic lobes: a chain of another model, or without anisotropy, gets
/// [`Aniso::ISOTROPIC`] everywhere.
pub fn lobe_chain(chain: &ParamChain) -> LobeChain {
    let iso = mipfit_core::mip::lobe_chain(chain);
    let aniso = match (&chain.aniso, chain.info.brdf) {
        (Some(maps), Brdf::Ggx) => Some(maps),
        _ => None,
    };
    let levels = iso
        .levels
        .into_iter()
        .enumerate()
        .map(|(i, level)| {
            let map = aniso.and_then(|m| m.get(i));
            let texels = level
                .texels
                .iter()
                .enumerate()
                .map(|(k, t)| {
                    let a = map
                        .and_then(|m| m.texels.get(k))
                        .copied()
                        .unwrap_or(Aniso::ISOTROPIC);
                    [t[0], t[1], t[2], t[3], t[4], a.d[0], a.d[1], a.s]
                })
                .collect();
            Level {
                width: level.width,
                height: level.height,
                texels,
            }
        })
        .collect();
    MipChain {
        width0: iso.width0,
        height0: iso.height0,
        base: iso.base,
        levels,
    }
}

/// Whether any texel of `chain` is anisotropic (strength `s > 0`): what the GPU renderer
/// uploads the anisotropy texture for.
pub fn has_anisotropy(chain: &LobeChain) -> bool {
    chain
        .levels
        .iter()
        .any(|l| l.texels.iter().any(|t| t[7] > 0.0))
}

/// Screen-space derivatives of the texture coordinate at one sample: `∂uv/∂x`, `∂uv/∂y`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvDerivatives {
    pub dx: [f32; 2],
    pub dy: [f32; 2],
}

/// Filtering mode of the screen pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Filter {
    /// `LINEAR` min/mag filter, `mipmapMode = LINEAR`.
    Trilinear,
    /// Anisotropic filtering with at most this many samples along the major axis (≥ 2).
    Anisotropic(u32),
}

impl Filter {
    /// Most samples an anisotropic filter takes (Vulkan's `maxSamplerAnisotropy` is at least 16
    /// on every desktop GPU; the GPU renderer's sampler is created with it).
    pub const MAX_ANISO: u32 = 16;

    /// The filter of a sampler with anisotropy `n`: 1 (or 0) means trilinear; `n` is clamped
    /// to [`Filter::MAX_ANISO`].
    pub fn from_aniso(n: u32) -> Filter {
        if n <= 1 {
            Filter::Trilinear
        } else {
            Filter::Anisotropic(n.min(Self::MAX_ANISO))
        }
    }

    /// The sampler's `N`: 1 for trilinear, else the number of anisotropic samples.
    pub fn max_aniso(self) -> u32 {
        match self {
            Filter::Trilinear => 1,
            Filter::Anisotropic(n) => n,
        }
    }
}

/// The level of detail of one sample (Vulkan "Level-of-Detail Operation").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lod {
    /// `λ = log2(ρmax / η)` before clamping (−∞ for zero derivatives).
    pub lambda: f32,
    /// `η`: anisotropy ratio used (1 for trilinear).
    pub eta: f32,
    /// Number of trilinear probes along the major axis: `ceil(η)`.
    pub probes: u32,
    /// The texture-coordinate step of the major axis (`∂uv/∂x` or `∂uv/∂y`).
    pub major: [f32; 2],
}

/// Computes the LOD of a sample on a texture of level-0 size `width0 × height0`:
/// `ρx = |∂(u·w0, v·h0)/∂x|`, `ρy` likewise, `ρmax = max`, `ρmin = min`;
/// trilinear: `λ = log2 ρmax`; anisotropic with `N`: `η = min(ρmax/ρmin, N)`,
/// `λ = log2(ρmax/η)`.
pub fn lod(d: &UvDerivatives, width0: u32, height0: u32, filter: Filter) -> Lod {
    let (w, h) = (width0 as f32, height0 as f32);
    let rx = ((d.dx[0] * w).powi(2) + (d.dx[1] * h).powi(2)).sqrt();
    let ry = ((d.dy[0] * w).powi(2) + (d.dy[1] * h).powi(2)).sqrt();
    let (rmax, rmin, major) = if rx >= ry {
        (rx, ry, d.dx)
    } else {
        (ry, rx, d.dy)
    };
    let eta = match filter {
        Filter::Trilinear => 1.0,
        Filter::Anisotropic(n) => {
            if rmin > 0.0 {
                (rmax / rmin).min(n as f32).max(1.0)
            } else if rmax > 0.0 {
                n as f32
            } else {
                1.0
            }
        }
    };
    Lod {
        lambda: (rmax / eta).log2(),
        eta,
        probes: eta.ceil() as u32,
        major,
    }
}

/// What one filtered sample read: the finest level with a non-zero weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleInfo {
    /// `λ` after clamping to the stored levels.
    pub lambda: f32,
    /// The finest absolute level read with a non-zero weight.
    pub finest_level: u32,
}

/// Trilinear filtering at absolute LOD `lambda` (clamped to the stored levels): bilinear in
/// levels `⌊λ⌋` and `⌊λ⌋ + 1`, blended by `frac(λ)`.
pub fn sample_trilinear<const C: usize>(
    chain: &MipChain<C>,
    uv: [f32; 2],
    lambda: f32,
) -> ([f32; C], SampleInfo) {
    let lo = chain.base as f32;
    let hi = chain.last_level() as f32;
    let l = if lambda.is_nan() {
        lo
    } else {
        lambda.clamp(lo, hi)
    };
    let l0 = l.floor() as u32;
    let t = l - l0 as f32;
    let a = chain.level(l0).sample_bilinear(uv);
    let value = if t > 0.0 && l0 < chain.last_level() {
        let b = chain.level(l0 + 1).sample_bilinear(uv);
        let mut out = [0.0f32; C];
        for c in 0..C {
            out[c] = a[c] + t * (b[c] - a[c]);
        }
        out
    } else {
        a
    };
    (
        value,
        SampleInfo {
            lambda: l,
            finest_level: l0,
        },
    )
}

/// Filtered sample at `uv` with screen derivatives `d`: trilinear, or anisotropic as GPUs do
/// it — `ceil(η)` trilinear probes at LOD `λ`, evenly spaced along the major axis over one
/// pixel's footprint, averaged.
pub fn sample_filtered<const C: usize>(
    chain: &MipChain<C>,
    uv: [f32; 2],
    d: &UvDerivatives,
    filter: Filter,
) -> ([f32; C], SampleInfo) {
    let lod = lod(d, chain.width0, chain.height0, filter);
    if lod.probes <= 1 {
        return sample_trilinear(chain, uv, lod.lambda);
    }
    let n = lod.probes;
    let mut acc = [0.0f32; C];
    let mut info = None;
    for i in 0..n {
        let s = (i as f32 + 0.5) / n as f32 - 0.5;
        let p = [uv[0] + s * lod.major[0], uv[1] + s * lod.major[1]];
        let (v, inf) = sample_trilinear(chain, p, lod.lambda);
        add_scaled(&mut acc, &v, 1.0 / n as f32);
        info = Some(inf);
    }
    (acc, info.expect("at least two probes"))
}

/// Calls `visit(level, x, y)` for every texel [`sample_filtered`] reads with a non-zero weight
/// at `uv` (the same LOD, probes, trilinear levels and bilinear taps; coordinates wrapped,
/// `REPEAT`). A texel can be visited more than once. What sampler feedback records: the
/// texture-space pass of the per-texel rule lights exactly these texels
/// ([`crate::plan::ReadSet`]).
pub fn for_each_tap<const C: usize>(
    chain: &MipChain<C>,
    uv: [f32; 2],
    d: &UvDerivatives,
    filter: Filter,
    mut visit: impl FnMut(u32, i64, i64),
) {
    let lod = lod(d, chain.width0, chain.height0, filter);
    let mut probe = |p: [f32; 2]| {
        let lo = chain.base as f32;
        let hi = chain.last_level() as f32;
        let l = if lod.lambda.is_nan() {
            lo
        } else {
            lod.lambda.clamp(lo, hi)
        };
        let l0 = l.floor() as u32;
        let t = l - l0 as f32;
        let mut taps = |level: u32| {
            let lv = chain.level(level);
            for ((x, y), w) in lv.bilinear_taps(p) {
                if w != 0.0 {
                    visit(
                        level,
                        x.rem_euclid(lv.width as i64),
                        y.rem_euclid(lv.height as i64),
                    );
                }
            }
        };
        taps(l0);
        if t > 0.0 && l0 < chain.last_level() {
            taps(l0 + 1);
        }
    };
    if lod.probes <= 1 {
        probe(uv);
        return;
    }
    let n = lod.probes;
    for i in 0..n {
        let s = (i as f32 + 0.5) / n as f32 - 0.5;
        probe([uv[0] + s * lod.major[0], uv[1] + s * lod.major[1]]);
    }
}
