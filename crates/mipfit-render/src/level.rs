//! Level selection (SPEC §2 A4): the finest MIP level `m` the screen pass can read this frame,
//! per object, so that texture-space lighting renders the lit texture at level `m` and not at
//! full resolution.
//!
//! Based on: US 7,973,799 B2 (FIG. 5 step 32: "the edge of the triangle with the least
//! movement across the texture map", projected "to the closest possible configuration at which
//! it could appear"), made exact:
//!
//! - *Least movement.* For a triangle, the affine map `A` from its plane (world units) to
//!   level-0 texels has singular values `σmin ≤ σmax`; `σmin` is the least texel movement per
//!   unit of surface over **all** directions in the triangle (its three edges are three of
//!   them, so the patent's edge rule can overestimate it, which would not be conservative).
//! - *Closest configuration.* A pinhole projection maps a small displacement `d` at view-space
//!   point `(X, Y, Z)`, depth `z = −Z`, to `(f/z) · [[1, 0, a], [0, 1, b]] · d` pixels with
//!   `a = X/z`, `b = Y/z`. Restricted to the triangle's plane (orthonormal basis `B`), that is
//!   `(f/z) K(a, b)` with `K = [[1, 0, a], [0, 1, b]] B`, affine in `(a, b)`; `σmax(K)` is
//!   convex in `(a, b)`, and `(a, b)` runs over the projected triangle, so its maximum is at a
//!   vertex. Each triangle's magnification is therefore bounded by
//!   `M_t = (f / z_near) · max_k σmax(K(a_k, b_k))`, `z_near` its nearest vertex depth: the
//!   triangle's closest configuration this frame, facing the camera or not.
//! - *LOD bound.* Every sample on the triangle has a screen Jacobian `J = A P⁻¹` (`P` the
//!   plane-to-screen map, `σmax(P) ≤ M_t`), so `σmin(J) ≥ σmin/M_t` and
//!   `σmax(J) ≥ σmax/M_t`. Vulkan's `ρx = |J e_x|`, `ρy = |J e_y|` then satisfy
//!   `ρmin ≥ σmin(J)` and `ρmax ≥ σmax(J)/√2` (`ρx² + ρy² = |J|²_F ≥ σmax(J)²`). Trilinear
//!   filtering uses `λ = log2 ρmax`, anisotropic filtering with at most `N` probes
//!   `λ = log2 max(ρmin, ρmax/N)`; both are at least
//!   `λ_t = log2 max(σmin, σmax/(√2 N)) − log2 M_t` (`N = 1` for trilinear). The patent's least
//!   movement is the `σmin` term; the `σmax` term keeps a triangle whose UVs are squeezed in
//!   one direction from forcing level 0 when the sampler's isotropic footprint is set by the
//!   other direction anyway.
//! - *Level.* `λ_min = min_t λ_t` over the triangles that can reach the image bounds every LOD
//!   the screen pass computes on the object this frame, and `m = max(0, ⌊λ_min − ε⌋)`
//!   (ε = 10⁻³ absorbs rounding) is **conservative**: the sampler reads levels `⌊λ⌋ ≥ m`.
//!
//! It is tight when some triangle can face the camera at its nearest depth (a plane, a sphere);
//! on meshes whose UVs are strongly stretched somewhere (cylindrical UVs on a bunny's head)
//! the stretched triangles decide `m`, and the screen pass reads coarser levels than `m`
//! elsewhere.

use crate::camera::Camera;
use glam::Vec3;
use mipfit_core::Named;
use mipfit_mesh::Mesh;

/// How texture-space lighting picks its level `m`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LevelRule {
    /// The patent's per-object geometric bound ([`select_level`]): provably conservative,
    /// computed before anything is drawn, loose on meshes with strongly anisotropic UVs.
    Bound,
    /// Feedback (beyond the patent, like D3D12 sampler feedback): the screen pass's
    /// visibility and LOD computation runs first, and `m = ⌊min λ − ε⌋` over the covered
    /// pixels — the exact finest level that frame reads, conservative and tight by
    /// construction.
    Feedback,
    /// Per-texel feedback (beyond the patent, like D3D12 sampler feedback's texel-exact
    /// records): the screen pass's visibility runs first and records every texel the sampler
    /// reads ([`crate::plan::ReadSet`]); each is lit at the finest level it is read, shaded
    /// there or box-filtered from the level below where all its inputs are lit
    /// ([`crate::tsl`]). Regions seen at different distances get different levels, so the
    /// cost follows what the screen reads, not its finest texel. The default.
    TexelFeedback,
}

impl Named for LevelRule {
    const ALL: &'static [LevelRule] = &[
        LevelRule::TexelFeedback,
        LevelRule::Bound,
        LevelRule::Feedback,
    ];

    fn name(self) -> &'static str {
        match self {
            LevelRule::Bound => "bound",
            LevelRule::Feedback => "feedback",
            LevelRule::TexelFeedback => "texel-feedback",
        }
    }

    fn help(self) -> &'static str {
        match self {
            LevelRule::Bound => "per object, from each triangle's least texel movement at its nearest depth (the patent)",
            LevelRule::Feedback => "the exact finest level the screen pass reads this frame, for the whole object (visibility first)",
            LevelRule::TexelFeedback => "every texel the screen pass reads, lit at the finest level it is read (visibility first; default)",
        }
    }
}

/// Shown by [`Named::name`].
impl std::fmt::Display for LevelRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Serialized by [`Named::name`].
impl serde::Serialize for LevelRule {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// `m` from a LOD lower bound: `clamp(⌊λ − ε⌋, 0, levels − 1)`; the coarsest level when
/// nothing is on screen (`λ = +∞`), level 0 when unbounded (`λ = −∞`).
pub fn level_from_lambda(lambda_min: f32, levels: u32) -> u32 {
    let last = levels.saturating_sub(1);
    if lambda_min.is_finite() {
        ((lambda_min - LOD_EPSILON).floor().max(0.0) as u32).min(last)
    } else if lambda_min == f32::INFINITY {
        last
    } else {
        0
    }
}

/// Rounding margin subtracted from `λ_min` before taking the floor.
pub const LOD_EPSILON: f32 = 1.0e-3;

/// The per-triangle least texel movement of a mesh on a texture of a given level-0 size.
#[derive(Clone, Debug, PartialEq)]
pub struct TexelRates {
    pub width0: u32,
    pub height0: u32,
    /// `(σmin, σmax)` of each triangle (level-0 texels per world unit); `None` for triangles
    /// with zero world area.
    pub sigma: Vec<Option<(f32, f32)>>,
}

impl TexelRates {
    /// Computes `σmin` for every triangle of `mesh` (once per mesh and texture size).
    pub fn new(mesh: &Mesh, width0: u32, height0: u32) -> TexelRates {
        let sigma = mesh
            .triangles
            .iter()
            .map(|t| {
                let p = t.map(|i| Vec3::from(mesh.positions[i as usize]));
                let uv = t.map(|i| mesh.uvs[i as usize]);
                let d1 = [
                    (uv[1][0] - uv[0][0]) * width0 as f32,
                    (uv[1][1] - uv[0][1]) * height0 as f32,
                ];
                let d2 = [
                    (uv[2][0] - uv[0][0]) * width0 as f32,
                    (uv[2][1] - uv[0][1]) * height0 as f32,
                ];
                singular_values(p[1] - p[0], p[2] - p[0], d1, d2)
            })
            .collect();
        TexelRates {
            width0,
            height0,
            sigma,
        }
    }
}

/// Singular values `(σmin, σmax)` of the affine map that takes world edges `e1, e2` (3-D) to
/// texel edges `d1, d2` (2-D); `None` when the edges span no area.
pub fn singular_values(e1: Vec3, e2: Vec3, d1: [f32; 2], d2: [f32; 2]) -> Option<(f32, f32)> {
    let l1 = e1.length();
    if l1 == 0.0 {
        return None;
    }
    let a = e1 / l1;
    let perp = e2 - a * e2.dot(a);
    let lp = perp.length();
    if lp <= 1.0e-12 * l1.max(e2.length()) {
        return None;
    }
    // Plane coordinates: e1 = (l1, 0), e2 = (e2·a, lp). A = D · E⁻¹ with E = [e1 e2].
    let (ex, ey) = (e2.dot(a) as f64, lp as f64);
    let l1 = l1 as f64;
    // E⁻¹ = [[1/l1, −ex/(l1 ey)], [0, 1/ey]].
    let col0 = [d1[0] as f64 / l1, d1[1] as f64 / l1];
    let col1 = [
        (d2[0] as f64 - col0[0] * ex) / ey,
        (d2[1] as f64 - col0[1] * ex) / ey,
    ];
    let s = col0[0].powi(2) + col0[1].powi(2) + col1[0].powi(2) + col1[1].powi(2);
    let det = (col0[0] * col1[1] - col0[1] * col1[0]).abs();
    let smax = ((s + (s * s - 4.0 * det * det).max(0.0).sqrt()) * 0.5).sqrt();
    let smin = if smax > 0.0 { det / smax } else { 0.0 };
    Some((smin as f32, smax as f32))
}

/// The level chosen for one object in one frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LevelSelection {
    /// Lower bound of every LOD the screen pass computes on this object this frame.
    pub lambda_min: f32,
    /// `m = clamp(⌊λ_min − ε⌋, 0, last level)`.
    pub level: u32,
}

/// Selects the finest level `m` the screen pass can read (module doc). `levels` is the number
/// of levels of the chain.
/// `max_aniso` is the sampler's `N` (1 for trilinear).
pub fn select_level(
    mesh: &Mesh,
    rates: &TexelRates,
    cam: &Camera,
    levels: u32,
    max_aniso: u32,
) -> LevelSelection {
    let n = max_aniso.max(1) as f32;
    let axes = cam.axes();
    let f = cam.focal_px();
    let [cx, cy] = cam.principal_point();
    let view: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|p| cam.to_view(&axes, Vec3::from(*p)))
        .collect();
    let mut lambda_min = f32::INFINITY;
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let Some((smin, smax)) = rates.sigma[t] else {
            continue;
        };
        let v = tri.map(|i| view[i as usize]);
        let z = v.map(|q| -q.z);
        if z.iter().any(|&d| d <= 0.0) {
            // Not fully in front of the camera: no bound from this triangle's depth; treat as
            // unbounded magnification (level 0).
            lambda_min = f32::NEG_INFINITY;
            break;
        }
        // Skip triangles whose screen bounding box misses the image: they are never sampled.
        let xs = [0, 1, 2].map(|k| cx + f * v[k].x / z[k]);
        let ys = [0, 1, 2].map(|k| cy - f * v[k].y / z[k]);
        let off = xs.iter().all(|&x| x < 0.0)
            || xs.iter().all(|&x| x > cam.width as f32)
            || ys.iter().all(|&y| y < 0.0)
            || ys.iter().all(|&y| y > cam.height as f32);
        if off {
            continue;
        }
        let z_near = z[0].min(z[1]).min(z[2]);
        let magnification = f / z_near * plane_gain(&v);
        let lambda = (smin.max(smax / (std::f32::consts::SQRT_2 * n)) / magnification).log2();
        lambda_min = lambda_min.min(lambda);
    }
    let level = level_from_lambda(lambda_min, levels);
    LevelSelection { lambda_min, level }
}

/// `max_k σmax(K(a_k, b_k))` for the view-space triangle `v` (module doc): the largest
/// off-axis stretch of the projection within the triangle's plane, at its vertices.
fn plane_gain(v: &[Vec3; 3]) -> f32 {
    let e1 = v[1] - v[0];
    let ea = e1.normalize_or_zero();
    let e2 = v[2] - v[0];
    let eb = (e2 - ea * e2.dot(ea)).normalize_or_zero();
    let mut gain = 0.0f32;
    for p in v {
        let z = -p.z;
        let (a, b) = (p.x / z, p.y / z);
        let k = [
            [ea.x + a * ea.z, eb.x + a * eb.z],
            [ea.y + b * ea.z, eb.y + b * eb.z],
        ];
        gain = gain.max(sigma_max_2x2(k));
    }
    gain
}

/// Largest singular value of a 2×2 matrix (rows).
fn sigma_max_2x2(k: [[f32; 2]; 2]) -> f32 {
    let s = k[0][0].powi(2) + k[0][1].powi(2) + k[1][0].powi(2) + k[1][1].powi(2);
    let det = k[0][0] * k[1][1] - k[0][1] * k[1][0];
    ((s + (s * s - 4.0 * det * det).max(0.0).sqrt()) * 0.5).sqrt()
}
