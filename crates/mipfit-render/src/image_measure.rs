//! The image measure (SPEC §8): what a viewer sees of a chain, as relative RMSE and shimmer
//! against a truth filtered with the sampler's own weights.
//!
//! An engine stores the chain as textures, and the GPU filters the stored *parameters* before
//! the pixel is shaded. The truth for the same pixel is every level-0 texel shaded and the
//! *radiance* filtered with the very same kernel. Both use one sampler
//! ([`crate::texture::sample_filtered`]: the LOD, trilinear blend, anisotropic probes and
//! bilinear taps of the Vulkan rules, `REPEAT`) at one coordinate and one set of derivatives,
//! so the difference is only the non-linearity that MIP fitting exists to fix. A
//! box-supersampled reference would mix in the reconstruction filter as well.
//!
//! - **Truth `G`** (both modes): level 0 (the decoded normal map with its material's
//!   sharpness) shaded texel by texel ([`crate::shading::shade`]), MIP-mapped with the exact box
//!   filter ([`MipChain::box_filtered`], the lit texture's filter) and sampled.
//! - **[`ImageMode::Sampled`]**: the chain's texels `[n, k, v]` (`v` the model's texture value,
//!   [`mipfit_core::Brdf::texture_value`]) sampled, then shaded once (the normal is
//!   renormalized in [`crate::shading::shade`]): every engine's screen pass.
//! - **[`ImageMode::Tsl`]**: level `m = ⌊λ⌋` of the chain shaded texel by texel with its own
//!   lobes, box-filtered to the coarser levels as the texture-space pass does
//!   ([`MipChain::box_filtered`], as [`crate::tsl::shade_texture_space`]) and sampled: the
//!   patent.
//!
//! **Scene.** A plane facing the camera, orthographic: every pixel has the same derivatives,
//! set directly in texels. Each configuration is one λ (default 1.0, 1.5, …, 4.5), one
//! [`Footprint`] (default isotropic, 4:1 and 16:1 with `N` = the ratio) and one light/view pair
//! of [`light_view_pairs`] (default 128, half vectors within 50° of the normal; see below), seen through a
//! pan of [`ImageOptions::frames`] frames that each move the camera by a sub-pixel step. Its
//! screen covers the texture about once along each axis (`⌈size₀/ρ⌉` pixels, the footprint `ρ`
//! along that axis), clamped to `[4, max_screen]` (default 32); each pair looks at its own
//! window (an R2 offset), so that large maps are sampled all over.
//!
//! **Figures**, per mode and storage, over every pixel of every frame of every configuration:
//! relative RMSE `sqrt(Σ (I − G)² / Σ G²)` and shimmer `Σ |ΔI − ΔG| / Σ |G|`, where `ΔX` is a
//! pixel's change from one frame of a pan to the next and `Σ |G|` runs over the same
//! (frame, pixel) terms (every frame but the first). **Storage**: [`Storage::Float`] (the
//! chain as written) and [`Storage::Unorm8`] (the chain's textures as 8-bit: see
//! [`Storage::texel`]); the truth is the float level 0 in both.
//!
//! **Why 128 pairs.** The pairs are a quadrature of the light/view directions, and it must
//! resolve the lobe's peak. A GGX lobe of α ≈ 0.17 falls to half its peak 6.4° from its
//! normal. With 8 pairs (an earlier default) the innermost half vector is 12.5° from the
//! normal, so on a near-flat map every pair landed in the tails, and the figures scored tail
//! shape alone. There the least widening always won: linear beat every closed form and every
//! fit. With 128 pairs (innermost 3.1°) the figures have converged to a few percent. GGX,
//! sampled mode, fit ÷ the best closed form, at 8 / 16 / 32 / 64 / 128 / 256 pairs:
//! TwoSidedPlane crop 1.353 / 0.981 / 0.936 / 0.940 / 0.951 / 0.953, and linear ÷ the best
//! 0.96 / 1.11 / 1.34 / 1.36 / 1.36 / 1.39. The flatter rosewood crop: 1.419 at 32 pairs,
//! 0.981 at 128, 0.958 at 256.
//!
//! **Cost.** Per configuration at most `max_screen²` pixels, so the cost hardly grows with the
//! map: with the defaults every chain is sampled at 1 586 688 pixel-frames on a 64² map and
//! 3 175 936 on a 128² map (per mode and storage; 3072 configurations of 4 frames). Deterministic: configurations run in
//! parallel and their sums are added in a fixed order, so the figures do not depend on the
//! thread count.
//!
//! Known limitations: one directional light, grey radiance, a plane (no silhouettes and no
//! perspective); `k` is not quantized by [`Storage::Unorm8`].

use crate::shading::{shade, shade_aniso, Surface, ANISO_TEXEL, DEFAULT_KD, DEFAULT_KS};
use crate::texture::{lod, sample_filtered, Filter, Level, MipChain, UvDerivatives};
use glam::Vec3;
use mipfit_core::aniso::{Aniso, AnisoMap};
use mipfit_core::lobe::{MAX_POWER, MIN_POWER};
use mipfit_core::{level_count, Brdf, Lobe, LobeMap, Named, ParamChain};
use rayon::prelude::*;

/// What the viewer's pixel is computed from (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ImageMode {
    /// Per-pixel shading of the filtered parameters.
    Sampled,
    /// Shading at level `m = ⌊λ⌋`, radiance filtered above it.
    Tsl,
}

impl Named for ImageMode {
    const ALL: &'static [ImageMode] = &[ImageMode::Sampled, ImageMode::Tsl];

    fn name(self) -> &'static str {
        match self {
            ImageMode::Sampled => "sampled",
            ImageMode::Tsl => "tsl",
        }
    }

    fn help(self) -> &'static str {
        match self {
            ImageMode::Sampled => {
                "the chain's parameters filtered by the sampler, shaded per pixel"
            }
            ImageMode::Tsl => "level ⌊λ⌋ shaded per texel, radiance filtered by the sampler",
        }
    }
}

/// How the chain's textures are stored when they are sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Storage {
    /// As written: 32-bit floats.
    Float,
    /// 8 bits per channel: normals as RGB8, the sharpness as 8-bit perceptual roughness.
    Unorm8,
}

impl Named for Storage {
    const ALL: &'static [Storage] = &[Storage::Float, Storage::Unorm8];

    fn name(self) -> &'static str {
        match self {
            Storage::Float => "float",
            Storage::Unorm8 => "8bit",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Storage::Float => "the chain as written (32-bit float)",
            Storage::Unorm8 => "RGB8 normals, 8-bit perceptual roughness ρ = (2/(p + 2))^¼",
        }
    }
}

/// Rounds `x ∈ [0, 1]` to the nearest of 256 levels (UNORM8 encode, then decode).
#[inline]
fn unorm8(x: f32) -> f32 {
    (x.clamp(0.0, 1.0) * 255.0).round() / 255.0
}

impl Storage {
    /// The sampled texel `[nx, ny, nz, k, v]` of `lobe` for model `brdf`.
    ///
    /// [`Storage::Float`]: `n`, `k`, `v = brdf.texture_value(p)`. [`Storage::Unorm8`]: each
    /// normal component through UNORM8 (`n' = 2 q(n/2 + ½) − 1`, not renormalized: the shader
    /// normalizes after filtering); the sharpness through 8-bit perceptual roughness
    /// `ρ = α^½ = (2/(p + 2))^¼` (SPEC §7's `α = sqrt(2/(p + 2))`, glTF's roughness texture),
    /// `ρ' = max(q(ρ), 1/255)`, `p' = 2/ρ'⁴ − 2` clamped to the fitter's range, then
    /// `v = brdf.texture_value(p')`; `k` stays float.
    pub fn texel(self, lobe: &Lobe, brdf: Brdf) -> [f32; 5] {
        match self {
            Storage::Float => [
                lobe.n[0],
                lobe.n[1],
                lobe.n[2],
                lobe.k,
                brdf.texture_value(lobe.p),
            ],
            Storage::Unorm8 => {
                let n = lobe.n.map(|c| 2.0 * unorm8(0.5 * c + 0.5) - 1.0);
                let rho = (2.0 / (lobe.p as f64 + 2.0)).powf(0.25);
                let rho = (unorm8(rho as f32) as f64).max(1.0 / 255.0);
                let p = (2.0 / rho.powi(4) - 2.0).clamp(MIN_POWER, MAX_POWER) as f32;
                [n[0], n[1], n[2], lobe.k, brdf.texture_value(p)]
            }
        }
    }
}

impl Storage {
    /// The sampled texel `[nx, ny, nz, k, v, d_x, d_y, s]` of an anisotropic GGX lobe
    /// ([`crate::shading::shade_aniso`]): [`Storage::texel`]'s five, then the direction and
    /// the strength; [`Storage::Unorm8`] stores them as glTF's `anisotropyTexture` does (RG =
    /// `d` in `[−1, 1] → [0, 1]`, B = `s`, 8 bits each).
    pub fn aniso_texel(self, lobe: &Lobe, a: &Aniso, brdf: Brdf) -> [f32; ANISO_TEXEL] {
        let t = self.texel(lobe, brdf);
        let (d, s) = match self {
            Storage::Float => (a.d, a.s),
            Storage::Unorm8 => (a.d.map(|c| 2.0 * unorm8(0.5 * c + 0.5) - 1.0), unorm8(a.s)),
        };
        [t[0], t[1], t[2], t[3], t[4], d[0], d[1], s]
    }
}

/// One chain to measure: its levels and, for anisotropic lobes (`--lobe aniso`), its
/// anisotropy.
#[derive(Clone, Copy, Debug)]
pub struct MeasuredChain<'a> {
    pub levels: &'a [LobeMap],
    pub aniso: Option<&'a [AnisoMap]>,
}

impl<'a> MeasuredChain<'a> {
    /// The chain's levels and anisotropy.
    pub fn of(chain: &'a ParamChain) -> Self {
        MeasuredChain {
            levels: &chain.levels,
            aniso: chain.aniso.as_deref(),
        }
    }
}

impl<'a> From<&'a [LobeMap]> for MeasuredChain<'a> {
    fn from(levels: &'a [LobeMap]) -> Self {
        MeasuredChain {
            levels,
            aniso: None,
        }
    }
}

/// A chain's sampled textures: isotropic texels, or anisotropic ones.
enum Stored {
    Iso(MipChain<5>),
    Aniso(MipChain<ANISO_TEXEL>),
}

impl Stored {
    fn new(chain: &MeasuredChain<'_>, brdf: Brdf, storage: Storage) -> Stored {
        let Some(aniso) = chain.aniso else {
            return Stored::Iso(stored_chain(chain.levels, brdf, storage));
        };
        Stored::Aniso(MipChain {
            width0: chain.levels[0].width,
            height0: chain.levels[0].height,
            base: 0,
            levels: chain
                .levels
                .iter()
                .zip(aniso)
                .map(|(m, a)| Level {
                    width: m.width,
                    height: m.height,
                    texels: m
                        .lobes
                        .iter()
                        .zip(&a.texels)
                        .map(|(l, a)| storage.aniso_texel(l, a, brdf))
                        .collect(),
                })
                .collect(),
        })
    }

    /// The sampled mode's pixel: the parameters filtered, then shaded.
    #[inline]
    fn sample_shaded(
        &self,
        uv: [f32; 2],
        d: &UvDerivatives,
        filter: Filter,
        pair: &LightView,
        opts: &ImageOptions,
    ) -> f32 {
        match self {
            Stored::Iso(c) => {
                let t = sample_filtered(c, uv, d, filter).0;
                shade(opts.brdf, &t, pair.light, pair.view, 1.0, &opts.surface)
            }
            Stored::Aniso(c) => {
                let t = sample_filtered(c, uv, d, filter).0;
                shade_aniso(&t, pair.light, pair.view, 1.0, &opts.surface)
            }
        }
    }

    /// Level `m` shaded texel by texel (the tsl mode's lit level).
    fn shade_level(&self, m: u32, brdf: Brdf, pair: &LightView, surface: &Surface) -> Level<1> {
        match self {
            Stored::Iso(c) => shade_level(brdf, c.level(m), pair, surface),
            Stored::Aniso(c) => {
                let level = c.level(m);
                Level {
                    width: level.width,
                    height: level.height,
                    texels: level
                        .texels
                        .par_iter()
                        .map(|t| [shade_aniso(t, pair.light, pair.view, 1.0, surface)])
                        .collect(),
                }
            }
        }
    }
}

/// The sampled textures of a chain (every level) in `storage`.
pub fn stored_chain(levels: &[LobeMap], brdf: Brdf, storage: Storage) -> MipChain<5> {
    MipChain {
        width0: levels[0].width,
        height0: levels[0].height,
        base: 0,
        levels: levels
            .iter()
            .map(|m| Level {
                width: m.width,
                height: m.height,
                texels: m.lobes.iter().map(|l| storage.texel(l, brdf)).collect(),
            })
            .collect(),
    }
}

/// A pixel's footprint on the texture: `ratio` (1 = isotropic) times `2^λ` texels along the
/// major axis, which is the screen's x axis and points `angle_deg` from the texture's `+u`;
/// `2^λ` texels along the minor axis (screen y). Sampled with `N = ⌈ratio⌉` anisotropic probes
/// ([`Filter::from_aniso`], so at most 16), which makes the sampler's λ the nominal one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    pub ratio: f32,
    pub angle_deg: f32,
}

impl Footprint {
    /// The sampler of this footprint.
    pub fn filter(self) -> Filter {
        Filter::from_aniso(self.ratio.max(1.0).ceil() as u32)
    }

    /// The screen derivatives (constant over the plane) whose sampler LOD is `lambda` on a
    /// texture of level-0 size `w0 × h0`: the scale `2^λ` is raised by ulps until
    /// [`crate::texture::lod`] gives at least `lambda`, so that `⌊λ⌋` of an integer λ is λ.
    pub fn derivatives(self, lambda: f32, w0: u32, h0: u32) -> UvDerivatives {
        let (c, s) = (
            self.angle_deg.to_radians().cos(),
            self.angle_deg.to_radians().sin(),
        );
        let (w, h) = (w0 as f32, h0 as f32);
        let mut scale = lambda.exp2();
        loop {
            let major = self.ratio.max(1.0) * scale;
            let d = UvDerivatives {
                dx: [major * c / w, major * s / h],
                dy: [-scale * s / w, scale * c / h],
            };
            if lod(&d, w0, h0, self.filter()).lambda >= lambda {
                return d;
            }
            scale *= 1.0 + f32::EPSILON;
        }
    }
}

/// A directional light and a view direction, tangent space (unit, `z > 0`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightView {
    pub light: Vec3,
    pub view: Vec3,
}

/// `n` light/view pairs whose half vectors spread over the cone of half-angle `cone_deg` about
/// the normal: pair `i` has its half vector at polar angle `cone · sqrt((i + ½)/n)` (even in
/// solid angle) and azimuth `i · 137.5°` (golden angle), and its view at `10° + 25° · t_i`
/// from the half vector (`t_i` the R2 sequence's first coordinate), on the side set by the
/// second; the light is the mirror `L = 2 (V·H) H − V`. Both stay above the horizon for
/// `cone_deg ≤ 55°`. Deterministic.
pub fn light_view_pairs(n: usize, cone_deg: f32) -> Vec<LightView> {
    const GOLDEN_ANGLE: f64 = 2.399_963_229_728_653;
    (0..n)
        .map(|i| {
            let theta = cone_deg as f64 * ((i as f64 + 0.5) / n as f64).sqrt();
            let theta = theta.to_radians();
            let phi = i as f64 * GOLDEN_ANGLE;
            let h = glam::DVec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            );
            let [t1, t2] = r2(i as u32);
            let beta = (10.0 + 25.0 * t1).to_radians();
            let psi = std::f64::consts::TAU * t2;
            let (a, b) = h.any_orthonormal_pair();
            let u = a * psi.cos() + b * psi.sin();
            let v = h * beta.cos() + u * beta.sin();
            let l = h * (2.0 * v.dot(h)) - v;
            LightView {
                light: l.normalize().as_vec3(),
                view: v.normalize().as_vec3(),
            }
        })
        .collect()
}

/// The R2 low-discrepancy sequence (Roberts 2018), point `i`, in `[0, 1)²`.
fn r2(i: u32) -> [f64; 2] {
    const A1: f64 = 0.754_877_666_246_692_8;
    const A2: f64 = 0.569_840_290_998_053_3;
    [(0.5 + A1 * i as f64).fract(), (0.5 + A2 * i as f64).fract()]
}

/// Options of [`measure_images`]; `Default` is the measure `mipfit eval --image` reports.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageOptions {
    /// The chains' lobe model.
    pub brdf: Brdf,
    /// LODs λ of the configurations (default 1.0, 1.5, …, 4.5).
    pub lambdas: Vec<f32>,
    /// Footprints (default isotropic at 0°, 4:1 at 30°, 16:1 at 120°).
    pub footprints: Vec<Footprint>,
    /// Light/view pairs (default [`light_view_pairs`]`(128, 50.0)`: module doc, "Why 128 pairs").
    pub pairs: Vec<LightView>,
    /// Frames of each configuration's pan (default 4; shimmer needs at least 2).
    pub frames: u32,
    /// The camera's move from one frame to the next, in pixels (default `[0.25, 0.125]`).
    pub pan_step: [f32; 2],
    /// Largest screen side in pixels (default 32).
    pub max_screen: u32,
    /// Storages measured (default both, [`Storage::ALL`]).
    pub storages: Vec<Storage>,
    /// `kd` and `ks` (default the renderer's, [`DEFAULT_KD`], [`DEFAULT_KS`]); one light of
    /// intensity 1.
    pub surface: Surface,
}

impl Default for ImageOptions {
    fn default() -> Self {
        ImageOptions {
            brdf: Brdf::default(),
            lambdas: (0..8).map(|i| 1.0 + 0.5 * i as f32).collect(),
            footprints: vec![
                Footprint {
                    ratio: 1.0,
                    angle_deg: 0.0,
                },
                Footprint {
                    ratio: 4.0,
                    angle_deg: 30.0,
                },
                Footprint {
                    ratio: 16.0,
                    angle_deg: 120.0,
                },
            ],
            pairs: light_view_pairs(128, 50.0),
            frames: 4,
            pan_step: [0.25, 0.125],
            max_screen: 32,
            storages: Storage::ALL.to_vec(),
            surface: Surface {
                kd: DEFAULT_KD,
                ks: DEFAULT_KS,
                ..Surface::default()
            },
        }
    }
}

impl ImageOptions {
    /// The default measure for chains of lobe model `brdf`, at that model's default specular
    /// scale ([`crate::shading::default_ks`]: eq. 5's 0.01 for Blinn-Phong, 1 for GGX's
    /// Cook–Torrance, whose highlight would otherwise vanish under the diffuse term).
    pub fn for_brdf(brdf: Brdf) -> ImageOptions {
        let d = ImageOptions::default();
        ImageOptions {
            brdf,
            surface: Surface {
                ks: crate::shading::default_ks(brdf),
                ..d.surface
            },
            ..d
        }
    }
}

/// The sums behind the figures of one chain, mode and storage. Additive: the sums of a set of
/// configurations are the sums of theirs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImageSums {
    /// `Σ (I − G)²` over every pixel of every frame.
    pub squared_error: f64,
    /// `Σ G²` over the same.
    pub squared_truth: f64,
    /// `Σ |ΔI − ΔG|` over every pixel of every frame but the first of each pan.
    pub change_error: f64,
    /// `Σ |G|` over the same.
    pub abs_truth: f64,
}

impl ImageSums {
    /// Adds `o`'s sums.
    pub fn add(&mut self, o: &ImageSums) {
        self.squared_error += o.squared_error;
        self.squared_truth += o.squared_truth;
        self.change_error += o.change_error;
        self.abs_truth += o.abs_truth;
    }

    /// The figures: relative RMSE `sqrt(Σ (I − G)² / Σ G²)` and shimmer
    /// `Σ |ΔI − ΔG| / Σ |G|` (0 where the denominator is: a black truth).
    pub fn figures(&self) -> ImageFigures {
        let q = |a: f64, b: f64| if b > 0.0 { a / b } else { 0.0 };
        ImageFigures {
            rmse: q(self.squared_error, self.squared_truth).sqrt(),
            shimmer: q(self.change_error, self.abs_truth),
        }
    }
}

/// The two figures of SPEC §8 for one chain, mode and storage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImageFigures {
    /// Relative RMSE `sqrt(Σ (I − G)² / Σ G²)`.
    pub rmse: f64,
    /// Shimmer `Σ |ΔI − ΔG| / Σ |G|`.
    pub shimmer: f64,
}

/// The measure of one chain: sums per storage (in [`ImageOptions::storages`] order) and mode
/// (in [`ImageMode::ALL`] order), overall and per footprint.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainImage {
    /// `total[s][m]`: every configuration.
    pub total: Vec<[ImageSums; 2]>,
    /// `by_footprint[f][s][m]`: the configurations of footprint `f`.
    pub by_footprint: Vec<Vec<[ImageSums; 2]>>,
}

impl ChainImage {
    /// The figures over every configuration for storage index `s` and `mode`.
    pub fn figures(&self, s: usize, mode: ImageMode) -> ImageFigures {
        self.total[s][mode as usize].figures()
    }
}

/// What [`measure_images`] measured.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageReport {
    /// Configurations: λ × footprints × light/view pairs.
    pub configurations: usize,
    /// Pixel-frames sampled per chain, mode and storage.
    pub pixels: u64,
    /// One per chain, in the order given.
    pub chains: Vec<ChainImage>,
}

/// One (λ, footprint) of the scene: what every pair's screen shares.
struct View {
    footprint: usize,
    d: UvDerivatives,
    filter: Filter,
    /// The level the tsl mode shades: `⌊λ⌋` of the sampler's (clamped) λ.
    m: u32,
    screen: [u32; 2],
}

/// Level `level` shaded texel by texel for one light/view pair.
fn shade_level(brdf: Brdf, level: &Level<5>, pair: &LightView, surface: &Surface) -> Level<1> {
    Level {
        width: level.width,
        height: level.height,
        texels: level
            .texels
            .par_iter()
            .map(|t| [shade(brdf, t, pair.light, pair.view, 1.0, surface)])
            .collect(),
    }
}

/// Measures `chains` (each a full chain of `level0`'s size) against the truth of `level0`:
/// [`ImageReport`] (module doc). Results do not depend on the thread count.
///
/// # Panics
/// If a chain is not a full chain of `level0`'s size (`level_count` levels), or
/// `opts.frames` is 0.
pub fn measure_images(level0: &LobeMap, chains: &[&[LobeMap]], opts: &ImageOptions) -> ImageReport {
    let chains: Vec<MeasuredChain<'_>> = chains.iter().map(|&c| c.into()).collect();
    measure_chains(level0, &chains, opts)
}

/// [`measure_images`] of chains that may have anisotropic lobes ([`MeasuredChain`]): those
/// are sampled with their direction and strength and shaded by
/// [`crate::shading::shade_aniso`] in both modes.
///
/// # Panics
/// As [`measure_images`], and for an anisotropic chain when `opts.brdf` is not GGX or its
/// anisotropy does not match its levels.
pub fn measure_chains(
    level0: &LobeMap,
    chains: &[MeasuredChain<'_>],
    opts: &ImageOptions,
) -> ImageReport {
    let (w0, h0) = (level0.width, level0.height);
    let n_levels = level_count(w0, h0);
    for c in chains {
        let l = c.levels;
        assert!(
            l.len() == n_levels as usize && (l[0].width, l[0].height) == (w0, h0),
            "the image measure needs full chains of {w0}x{h0} ({n_levels} levels)"
        );
        if let Some(a) = c.aniso {
            assert!(opts.brdf == Brdf::Ggx, "anisotropic lobes are GGX's");
            assert!(
                a.len() == l.len()
                    && a.iter()
                        .zip(l)
                        .all(|(a, m)| a.texels.len() == m.lobes.len()),
                "the anisotropy does not match the chain"
            );
        }
    }
    assert!(opts.frames >= 1, "at least one frame");
    let brdf = opts.brdf;
    let mut views = Vec::new();
    for (f, fp) in opts.footprints.iter().enumerate() {
        for &lambda in &opts.lambdas {
            let d = fp.derivatives(lambda, w0, h0);
            let filter = fp.filter();
            let l = lod(&d, w0, h0, filter).lambda;
            let m = (l.clamp(0.0, (n_levels - 1) as f32).floor()) as u32;
            let side = |size0: u32, rho: f32| {
                ((size0 as f32 / rho).ceil() as u32).clamp(4, opts.max_screen.max(4))
            };
            let major = fp.ratio.max(1.0) * lambda.exp2();
            views.push(View {
                footprint: f,
                d,
                filter,
                m,
                screen: [side(w0, major), side(h0, lambda.exp2())],
            });
        }
    }
    let mut ms: Vec<u32> = views.iter().map(|v| v.m).collect();
    ms.sort_unstable();
    ms.dedup();
    let truth0 = stored_chain(std::slice::from_ref(level0), brdf, Storage::Float).levels;
    let empty = || ChainImage {
        total: vec![[ImageSums::default(); 2]; opts.storages.len()],
        by_footprint: vec![
            vec![[ImageSums::default(); 2]; opts.storages.len()];
            opts.footprints.len()
        ],
    };
    let mut out: Vec<ChainImage> = chains.iter().map(|_| empty()).collect();
    for (si, &storage) in opts.storages.iter().enumerate() {
        let stored: Vec<Stored> = chains
            .iter()
            .map(|c| Stored::new(c, brdf, storage))
            .collect();
        for (pi, pair) in opts.pairs.iter().enumerate() {
            let truth = MipChain::box_filtered(
                w0,
                h0,
                0,
                shade_level(brdf, &truth0[0], pair, &opts.surface),
            );
            // lit[c][k]: chain c lit at level ms[k] and box-filtered above it.
            let lit: Vec<Vec<MipChain<1>>> = stored
                .iter()
                .map(|s| {
                    ms.iter()
                        .map(|&m| {
                            MipChain::box_filtered(
                                w0,
                                h0,
                                m,
                                s.shade_level(m, brdf, pair, &opts.surface),
                            )
                        })
                        .collect()
                })
                .collect();
            let origin = r2(pi as u32);
            let per_view: Vec<Vec<[ImageSums; 2]>> = views
                .par_iter()
                .map(|view| {
                    let k = ms.binary_search(&view.m).expect("every view's m is lit");
                    let lit_m: Vec<&MipChain<1>> = lit.iter().map(|l| &l[k]).collect();
                    measure_view(view, origin, pair, &truth, &stored, &lit_m, opts)
                })
                .collect();
            for (view, sums) in views.iter().zip(&per_view) {
                for (c, s) in sums.iter().enumerate() {
                    for mode in 0..2 {
                        out[c].total[si][mode].add(&s[mode]);
                        out[c].by_footprint[view.footprint][si][mode].add(&s[mode]);
                    }
                }
            }
        }
    }
    let per_pair: u64 = views
        .iter()
        .map(|v| v.screen[0] as u64 * v.screen[1] as u64)
        .sum();
    ImageReport {
        configurations: views.len() * opts.pairs.len(),
        pixels: per_pair * opts.pairs.len() as u64 * opts.frames as u64,
        chains: out,
    }
}

/// The sums of every chain (`[sampled, tsl]`) over one configuration's pan.
fn measure_view(
    view: &View,
    origin: [f64; 2],
    pair: &LightView,
    truth: &MipChain<1>,
    stored: &[Stored],
    lit: &[&MipChain<1>],
    opts: &ImageOptions,
) -> Vec<[ImageSums; 2]> {
    let [nx, ny] = view.screen;
    let n = nx as usize * ny as usize;
    let d = &view.d;
    let (dx, dy) = (d.dx.map(f64::from), d.dy.map(f64::from));
    let mut sums = vec![[ImageSums::default(); 2]; stored.len()];
    let mut prev_g = vec![0.0f32; n];
    let mut prev_i = vec![[0.0f32; 2]; n * stored.len()];
    for frame in 0..opts.frames {
        let sx = frame as f64 * opts.pan_step[0] as f64;
        let sy = frame as f64 * opts.pan_step[1] as f64;
        for py in 0..ny {
            for px in 0..nx {
                let (x, y) = (px as f64 + 0.5 + sx, py as f64 + 0.5 + sy);
                let uv = [
                    (origin[0] + x * dx[0] + y * dy[0]).rem_euclid(1.0) as f32,
                    (origin[1] + x * dx[1] + y * dy[1]).rem_euclid(1.0) as f32,
                ];
                let k = py as usize * nx as usize + px as usize;
                let g = sample_filtered(truth, uv, d, view.filter).0[0];
                for c in 0..stored.len() {
                    let sampled = stored[c].sample_shaded(uv, d, view.filter, pair, opts);
                    let tsl = sample_filtered(lit[c], uv, d, view.filter).0[0];
                    let prev = &mut prev_i[c * n + k];
                    for (mode, i) in [sampled, tsl].into_iter().enumerate() {
                        let s = &mut sums[c][mode];
                        s.squared_error += ((i - g) as f64).powi(2);
                        s.squared_truth += (g as f64).powi(2);
                        if frame > 0 {
                            let di = (i - prev[mode]) as f64;
                            let dg = (g - prev_g[k]) as f64;
                            s.change_error += (di - dg).abs();
                            s.abs_truth += (g as f64).abs();
                        }
                        prev[mode] = i;
                    }
                }
                prev_g[k] = g;
            }
        }
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;
    use mipfit_core::random::hash01;
    use mipfit_core::{build_chain, level_size, FitOptions, Method};

    /// Fewer pairs than the default: the unit tests run in a debug build.
    fn options() -> ImageOptions {
        ImageOptions {
            lambdas: vec![1.0, 1.01, 1.5, 2.75, 4.5],
            pairs: light_view_pairs(4, 50.0),
            ..ImageOptions::default()
        }
    }

    fn unit(v: [f32; 3]) -> [f32; 3] {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|c| c / l)
    }

    /// A full chain of `w × h` whose every level holds `lobe`.
    fn constant_chain(w: u32, h: u32, lobe: Lobe) -> Vec<LobeMap> {
        (0..level_count(w, h))
            .map(|l| LobeMap::filled(level_size(w, l), level_size(h, l), lobe))
            .collect()
    }

    #[test]
    fn the_pairs_spread_over_the_cone_above_the_horizon() {
        let pairs = light_view_pairs(8, 50.0);
        let mut widest = 0.0f32;
        for p in &pairs {
            assert!(p.light.z > 0.0 && p.view.z > 0.0, "{p:?}");
            assert!((p.light.length() - 1.0).abs() < 1e-5);
            let h = (p.light + p.view).normalize();
            let angle = h.z.acos().to_degrees();
            assert!(angle <= 50.0 + 1e-3, "{angle}");
            widest = widest.max(angle);
        }
        assert!(widest > 40.0, "{widest}");
        assert_eq!(pairs, light_view_pairs(8, 50.0));
    }

    #[test]
    fn footprints_give_the_nominal_lod_and_level() {
        for fp in ImageOptions::default().footprints {
            for lambda in [1.0f32, 2.0, 3.0, 1.5] {
                let d = fp.derivatives(lambda, 64, 48);
                let l = lod(&d, 64, 48, fp.filter());
                assert!(
                    l.lambda >= lambda && l.lambda - lambda < 1e-5,
                    "{fp:?} {lambda} {l:?}"
                );
                assert_eq!(l.probes, fp.ratio as u32, "{fp:?}");
            }
        }
    }

    /// Every level identical: truth and both modes shade the same lobe with weights that sum
    /// to 1, so the measure has no bias of its own (no reconstruction filter).
    #[test]
    fn a_constant_map_has_no_error_and_no_shimmer() {
        let lobe = Lobe {
            n: unit([0.3, -0.2, 0.9]),
            k: 1.0,
            p: 48.0,
        };
        let chain = constant_chain(32, 24, lobe);
        let r = measure_images(&chain[0], &[&chain], &options());
        assert_eq!(r.configurations, 5 * 3 * 4);
        for mode in ImageMode::ALL {
            let s = r.chains[0].total[0][*mode as usize];
            assert!(s.squared_truth > 0.0 && s.abs_truth > 0.0, "{s:?}");
            // f32 rounding of the filtered normal, raised to the power 48: ~2e-6.
            let f = s.figures();
            assert!(f.rmse < 1e-5, "{mode:?}: {f:?}");
            assert!(f.shimmer < 1e-5, "{mode:?}: {f:?}");
        }
        // 8-bit storage rounds the normal and the power: an error, but no shimmer.
        let f = r.chains[0].figures(1, ImageMode::Sampled);
        assert!(f.rmse > 1e-4 && f.shimmer < 1e-5, "{f:?}");
    }

    /// A map that varies only in `k`: the radiance is linear in `k`, and the linear chain's `k`
    /// is the box filter of level 0's, so the chain is exact in both modes *if and only if* the
    /// chain's and the truth's sampler weights agree. The same chain moved by one texel (what
    /// any other weights would amount to) is far off.
    #[test]
    fn a_map_linear_in_its_parameters_is_exact_only_with_the_samplers_weights() {
        let (w, h) = (32u32, 24u32);
        let n = unit([0.2, 0.1, 0.95]);
        let level0 = LobeMap {
            width: w,
            height: h,
            lobes: (0..w * h)
                .map(|i| Lobe {
                    n,
                    k: 0.2 + 1.8 * hash01(i as u64 ^ 0x5eed) as f32,
                    p: 32.0,
                })
                .collect(),
        };
        let fit = FitOptions {
            method: Method::Linear,
            ..FitOptions::default()
        };
        let linear = build_chain(&level0, &fit, &|_| {}).0.levels;
        let opts = ImageOptions {
            storages: vec![Storage::Float],
            ..options()
        };
        let r = measure_images(&level0, &[&linear], &opts);
        for mode in ImageMode::ALL {
            let f = r.chains[0].figures(0, *mode);
            eprintln!("exact {mode:?}: {f:?}");
            assert!(f.rmse < 1e-5, "{mode:?}: {f:?}");
            assert!(f.shimmer < 1e-5, "{mode:?}: {f:?}");
        }
        // Levels ≥ 1 moved by one texel along x.
        let mut moved = linear.clone();
        for l in &mut moved[1..] {
            for row in l.lobes.chunks_mut(l.width as usize) {
                row.rotate_left(1);
            }
        }
        let r = measure_images(&level0, &[&moved], &opts);
        for mode in ImageMode::ALL {
            let f = r.chains[0].figures(0, *mode);
            eprintln!("moved {mode:?}: {f:?}");
            assert!(f.rmse > 0.02, "{mode:?}: {f:?}");
        }
    }

    #[test]
    fn figures_do_not_depend_on_the_thread_count() {
        let map = mipfit_core::procedural::lobe_map(
            &mipfit_core::procedural::Pattern::Bumps { period: 8.0 },
            32,
            32,
            64.0,
            1.0,
        );
        let linear = build_chain(
            &map,
            &FitOptions {
                method: Method::Linear,
                ..FitOptions::default()
            },
            &|_| {},
        )
        .0
        .levels;
        let opts = options();
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| measure_images(&map, &[&linear], &opts))
        };
        let one = run(1);
        assert_eq!(one, run(3));
        // And the bumps are not trivially exact.
        let f = one.chains[0].figures(0, ImageMode::Sampled);
        assert!(f.rmse > 1e-3 && f.shimmer > 1e-4, "{f:?}");
    }
}
