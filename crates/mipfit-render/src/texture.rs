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

use mipfit_core::chain::axis_weights;
use mipfit_core::{level_count, level_size, ParamChain};
use rayon::prelude::*;

/// One level: `width × height` texels of `C` floats, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Level<const C: usize> {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[f32; C]>,
}

impl<const C: usize> Level<C> {
    /// A level filled with `value`.
    pub fn filled(width: u32, height: u32, value: [f32; C]) -> Self {
        Level {
            width,
            height,
            texels: vec![value; width as usize * height as usize],
        }
    }

    /// The texel at integer coordinates, wrapped (`REPEAT`).
    #[inline]
    pub fn fetch(&self, x: i64, y: i64) -> [f32; C] {
        let xi = x.rem_euclid(self.width as i64) as usize;
        let yi = y.rem_euclid(self.height as i64) as usize;
        self.texels[yi * self.width as usize + xi]
    }

    /// The four texels and weights bilinear filtering reads at `uv`: `((x, y), weight)`.
    #[inline]
    pub fn bilinear_taps(&self, uv: [f32; 2]) -> [((i64, i64), f32); 4] {
        let x = uv[0] as f64 * self.width as f64 - 0.5;
        let y = uv[1] as f64 * self.height as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        [
            ((x0, y0), (1.0 - fx) * (1.0 - fy)),
            ((x0 + 1, y0), fx * (1.0 - fy)),
            ((x0, y0 + 1), (1.0 - fx) * fy),
            ((x0 + 1, y0 + 1), fx * fy),
        ]
    }

    /// Point sampling (`NEAREST`) at `uv`.
    #[inline]
    pub fn sample_nearest(&self, uv: [f32; 2]) -> [f32; C] {
        let x = (uv[0] as f64 * self.width as f64).floor() as i64;
        let y = (uv[1] as f64 * self.height as f64).floor() as i64;
        self.fetch(x, y)
    }

    /// Bilinear filtering (`LINEAR`) at `uv`.
    #[inline]
    pub fn sample_bilinear(&self, uv: [f32; 2]) -> [f32; C] {
        let mut out = [0.0f32; C];
        for ((x, y), w) in self.bilinear_taps(uv) {
            if w != 0.0 {
                add_scaled(&mut out, &self.fetch(x, y), w);
            }
        }
        out
    }
}

#[inline]
fn add_scaled<const C: usize>(acc: &mut [f32; C], t: &[f32; C], w: f32) {
    for c in 0..C {
        acc[c] += w * t[c];
    }
}

/// A MIP chain whose first stored level is level `base` of a texture of level-0 size
/// `width0 × height0` (the lit texture of texture-space lighting starts at level `m`).
#[derive(Clone, Debug, PartialEq)]
pub struct MipChain<const C: usize> {
    pub width0: u32,
    pub height0: u32,
    pub base: u32,
    pub levels: Vec<Level<C>>,
}

/// Lobe texels as the renderers sample them: `[nx, ny, nz, k, p]`.
pub type LobeChain = MipChain<5>;

impl<const C: usize> MipChain<C> {
    /// Absolute index of the coarsest stored level.
    pub fn last_level(&self) -> u32 {
        self.base + self.levels.len() as u32 - 1
    }

    /// The stored level with absolute index `level` (clamped to the stored range).
    pub fn level(&self, level: u32) -> &Level<C> {
        let i = level.clamp(self.base, self.last_level()) - self.base;
        &self.levels[i as usize]
    }

    /// Builds levels `base + 1 …` from `base_level` with a box filter that weights fine texels
    /// by their exact coverage of each coarse texel (SPEC §3; a 2×2 mean for power-of-two
    /// sizes). Level sizes follow `level_size` of the level-0 size.
    pub fn box_filtered(width0: u32, height0: u32, base: u32, base_level: Level<C>) -> Self {
        let count = level_count(width0, height0);
        let mut levels = vec![base_level];
        for l in base + 1..count {
            let fine = levels.last().expect("at least the base level");
            let (w, h) = (level_size(width0, l), level_size(height0, l));
            levels.push(box_filter(fine, width0, height0, w, h));
        }
        MipChain {
            width0,
            height0,
            base,
            levels,
        }
    }
}

/// One coarse level from a fine one: exact fractional box filter (rows in parallel).
fn box_filter<const C: usize>(
    fine: &Level<C>,
    width0: u32,
    height0: u32,
    w: u32,
    h: u32,
) -> Level<C> {
    let wx = axis_weights(width0, fine.width, w);
    let wy = axis_weights(height0, fine.height, h);
    let mut texels = vec![[0.0f32; C]; w as usize * h as usize];
    texels
        .par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, out) in row.iter_mut().enumerate() {
                let mut acc = [0.0f64; C];
                for &(fy, wyv) in &wy[y] {
                    for &(fx, wxv) in &wx[x] {
                        let t = fine.texels[fy as usize * fine.width as usize + fx as usize];
                        for c in 0..C {
                            acc[c] += wyv * wxv * t[c] as f64;
                        }
                    }
                }
                for c in 0..C {
                    out[c] = acc[c] as f32;
                }
            }
        });
    Level {
        width: w,
        height: h,
        texels,
    }
}

/// The lobe chain of a parameter chain, as `[nx, ny, nz, k, v]` texels, `v` the lobe model's
/// texture value of the shape ([`mipfit_core::Brdf::texture_value`]; Blinn-Phong: the power).
pub fn lobe_chain(chain: &ParamChain) -> LobeChain {
    let brdf = chain.info.brdf;
    let levels = chain
        .levels
        .iter()
        .map(|m| Level {
            width: m.width,
            height: m.height,
            texels: m
                .lobes
                .iter()
                .map(|l| [l.n[0], l.n[1], l.n[2], l.k, brdf.texture_value(l.p)])
                .collect(),
        })
        .collect();
    MipChain {
        width0: chain.levels[0].width,
        height0: chain.levels[0].height,
        base: 0,
        levels,
    }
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
