//! The BRDF of the renderers and the surface frame it is evaluated in. One place: the
//! texture-space pass, the screen passes, the reference and the image measure all call
//! [`shade`] (an anisotropic GGX texel: [`shade_aniso`], which [`shade_texel`] dispatches to);
//! the GPU renderer's WGSL mirrors it line for line.
//!
//! Based on: US 7,973,799 B2 eq. 5, `l = kd (N·L) + ks p (N·H)^p`, with the lobe of one texel
//! `f(H) = k p max(0, N·H)^p` (SPEC §3). Here the radiance of one directional light of
//! intensity `E` is `E · (kd · max(0, N·L) + S)`, where `N, k` and the shape come from the
//! material's chain, `kd`, `ks` and `F0` from the scene, and the specular term `S` is the lobe
//! model's ([`Brdf::shade_specular_f32`]):
//! - Blinn-Phong (eq. 5): `S = ks · k p max(0, N·H)^p`;
//! - GGX (SPEC §7): Cook–Torrance `S = ks · k · D G F / (4 (N·L)(N·V)) · N·L`, GGX `D` (Walter
//!   et al. 2007), height-correlated Smith `G` (Heitz 2014), Schlick `F` with `F0`
//!   ([`Surface::f0`], default [`DEFAULT_F0`]).
//!
//! Light from below the shading frame's horizon (`L_z ≤ 0`) contributes nothing; the specular
//! term also needs `V_z > 0` (the fitted error integrals cover exactly `L_z > 0, V_z > 0`).

use glam::Vec3;
use mipfit_core::Brdf;

/// A directional light: unit direction towards the light (world space) and intensity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    pub direction: Vec3,
    pub intensity: f32,
}

/// Scene-wide material scales of eq. 5.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// Diffuse albedo `kd`.
    pub kd: f32,
    /// Specular scale `ks` (multiplies the chain's per-texel `k`).
    pub ks: f32,
    /// Fresnel reflectance at normal incidence of the Cook–Torrance models (GGX: Schlick's
    /// `F0`); Blinn-Phong (eq. 5) has no Fresnel term and ignores it.
    pub f0: f32,
}

impl Default for Surface {
    /// [`DEFAULT_KD`], [`DEFAULT_KS`], [`DEFAULT_F0`].
    fn default() -> Surface {
        Surface {
            kd: DEFAULT_KD,
            ks: DEFAULT_KS,
            f0: DEFAULT_F0,
        }
    }
}

/// Default `kd`: a dark surface, so that the specular differences the patent is about show.
pub const DEFAULT_KD: f32 = 0.1;
/// Default `ks`: a power-64 lobe of `k = 1` peaks at `64 · ks = 0.64`.
pub const DEFAULT_KS: f32 = 0.01;
/// Default `ks` of the Cook–Torrance models (GGX): 1, the microfacet BRDF as it stands (its
/// `D G F` already carries the energy that eq. 5's `ks` scales for Blinn-Phong).
pub const DEFAULT_KS_COOK_TORRANCE: f32 = 1.0;

/// The default specular scale of lobe model `brdf`: [`DEFAULT_KS`] for Blinn-Phong (eq. 5),
/// [`DEFAULT_KS_COOK_TORRANCE`] for GGX.
pub fn default_ks(brdf: Brdf) -> f32 {
    match brdf {
        Brdf::BlinnPhong => DEFAULT_KS,
        Brdf::Ggx => DEFAULT_KS_COOK_TORRANCE,
    }
}

/// Default `F0` (SPEC §7): 0.04, the reflectance of common dielectrics (index of refraction 1.5).
pub const DEFAULT_F0: f32 = 0.04;

/// An orthonormal tangent frame at a surface point: tangent `t`, bitangent `b` (normal map
/// `+Y`), normal `n`, all world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub t: Vec3,
    pub b: Vec3,
    pub n: Vec3,
}

impl Frame {
    /// Gram-Schmidt frame from an interpolated normal, tangent and bitangent sign (`B = w N×T`).
    #[inline]
    pub fn new(normal: Vec3, tangent: Vec3, sign: f32) -> Frame {
        let n = normal.normalize_or(Vec3::Z);
        let t = (tangent - n * n.dot(tangent)).normalize_or(n.any_orthonormal_vector());
        let b = n.cross(t) * if sign < 0.0 { -1.0 } else { 1.0 };
        Frame { t, b, n }
    }

    /// A world direction in this tangent frame.
    #[inline]
    pub fn to_tangent(&self, d: Vec3) -> Vec3 {
        Vec3::new(d.dot(self.t), d.dot(self.b), d.dot(self.n))
    }
}

/// Radiance of one lobe texel `[nx, ny, nz, k, v]` of lobe model `brdf` (tangent-space normal,
/// not necessarily unit: it is normalized here; `v` the model's texture value, Blinn-Phong's
/// power) for tangent-space unit light `l` and view `v` (module doc):
/// `E · (kd · max(0, N·L) + S)`, `S` = [`Brdf::shade_specular_f32`] of `ks · k` (eq. 5's
/// `ks · k f̂(N·H)` for Blinn-Phong, Cook–Torrance for GGX).
#[inline]
pub fn shade(
    brdf: Brdf,
    texel: &[f32; 5],
    l: Vec3,
    v: Vec3,
    light_intensity: f32,
    s: &Surface,
) -> f32 {
    if l.z <= 0.0 {
        return 0.0;
    }
    let n = Vec3::new(texel[0], texel[1], texel[2]).normalize_or(Vec3::Z);
    let diffuse = s.kd * n.dot(l).max(0.0);
    let mut specular = 0.0;
    if v.z > 0.0 {
        let h = (l + v).normalize_or_zero();
        let c = n.dot(h);
        if c > 0.0 {
            specular = brdf.shade_specular_f32(
                s.ks * texel[3],
                c,
                n.dot(l),
                n.dot(v),
                v.dot(h),
                texel[4],
                s.f0,
            );
        }
    }
    light_intensity * (diffuse + specular)
}

/// The channels of an anisotropic lobe texel: [`shade`]'s five, then the tangent-space
/// direction `(d_x, d_y)` and the strength `s` (SPEC §7).
pub const ANISO_TEXEL: usize = 8;

/// [`shade`] for an anisotropic GGX texel `[nx, ny, nz, k, ρ, d_x, d_y, s]` (SPEC §7, the lobe
/// of `KHR_materials_anisotropy`): the direction is filtered as a vector and normalized here
/// (made orthogonal to `N`), as the extension's shaders do; the strength is filtered as a
/// scalar. Strength 0, or a direction parallel to `N`, shades as [`shade`] with [`Brdf::Ggx`].
#[inline]
pub fn shade_aniso(
    texel: &[f32; ANISO_TEXEL],
    l: Vec3,
    v: Vec3,
    light_intensity: f32,
    s: &Surface,
) -> f32 {
    let iso = [texel[0], texel[1], texel[2], texel[3], texel[4]];
    let strength = texel[7].clamp(0.0, 1.0);
    if l.z <= 0.0 {
        return 0.0;
    }
    let n = Vec3::new(texel[0], texel[1], texel[2]).normalize_or(Vec3::Z);
    let d = Vec3::new(texel[5], texel[6], 0.0);
    let t = (d - n * n.dot(d)).normalize_or_zero();
    if strength <= 0.0 || t == Vec3::ZERO {
        return shade(Brdf::Ggx, &iso, l, v, light_intensity, s);
    }
    let b = n.cross(t);
    let diffuse = s.kd * n.dot(l).max(0.0);
    let mut specular = 0.0;
    if v.z > 0.0 {
        let h = (l + v).normalize_or_zero();
        let local = |x: Vec3| [t.dot(x), b.dot(x), n.dot(x)];
        if n.dot(h) > 0.0 {
            specular = mipfit_core::model::ggx::shade_specular_aniso_f32(
                s.ks * texel[3],
                local(h),
                local(l),
                local(v),
                v.dot(h),
                texel[4],
                strength,
                s.f0,
            );
        }
    }
    light_intensity * (diffuse + specular)
}

/// Radiance of one texel of the renderers' lobe chain `[nx, ny, nz, k, v, d_x, d_y, s]`
/// ([`crate::texture::LobeChain`]): [`shade_aniso`] where the model is GGX and the strength is
/// positive, else [`shade`] of the first five channels (every isotropic texel, and every texel
/// of another model: only GGX has anisotropic lobes). WGSL twin: `shade_texel` in
/// `brdf_aniso.wgsl` (GGX) and `brdf_iso.wgsl` (other models).
#[inline]
pub fn shade_texel(
    brdf: Brdf,
    texel: &[f32; ANISO_TEXEL],
    l: Vec3,
    v: Vec3,
    light_intensity: f32,
    s: &Surface,
) -> f32 {
    if brdf == Brdf::Ggx && texel[7] > 0.0 {
        shade_aniso(texel, l, v, light_intensity, s)
    } else {
        let iso = [texel[0], texel[1], texel[2], texel[3], texel[4]];
        shade(brdf, &iso, l, v, light_intensity, s)
    }
}

/// Radiance of all `lights` at a point with frame `frame`, world position `pos`, seen from
/// `eye`, shading the lobe texel `texel` ([`shade_texel`]).
#[inline]
pub fn shade_point(
    brdf: Brdf,
    texel: &[f32; ANISO_TEXEL],
    frame: &Frame,
    pos: Vec3,
    eye: Vec3,
    lights: &[Light],
    s: &Surface,
) -> f32 {
    let v = frame.to_tangent((eye - pos).normalize_or(frame.n));
    let mut out = 0.0;
    for light in lights {
        out += shade_texel(
            brdf,
            texel,
            frame.to_tangent(light.direction),
            v,
            light.intensity,
            s,
        );
    }
    out
}
