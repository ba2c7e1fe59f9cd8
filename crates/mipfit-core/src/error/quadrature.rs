//! Deterministic quadrature on the hemisphere for sums of Blinn-Phong lobes.
//!
//! Based on: Gauss–Legendre quadrature (Golub & Welsch 1969; nodes found by Newton's method on
//! the Legendre recurrence), the balance heuristic of multiple importance sampling (Veach &
//! Guibas 1995) used with deterministic nodes instead of random samples, and the
//! spherical-Gaussian view of a sharp lobe, `(N·H)^p ≈ exp(p (N·H − 1))`.
//!
//! A *patch* is a set of directions and weights that integrates functions concentrated around
//! an axis `z` with sharpness `λ`: with `u = z·H`, `t = λ (1 − u)` and the exact inverse CDF of
//! `e^{−t}` on `[0, 2λ]`, `t(s) = −ln(1 − s E)`, `E = 1 − e^{−2λ}`, the integral becomes
//! `∫ g dω = ∫_0^{2π} ∫_0^1 g(H(s, φ)) E e^{t} / λ ds dφ`, integrated with Gauss–Legendre in `s`
//! and the trapezoid rule in `φ` (spectrally accurate for periodic integrands). For a lobe of
//! the same sharpness the mapped integrand is nearly constant, so a handful of nodes is exact to
//! many digits whatever `λ` is (from 10⁻³ to 10⁶).
//!
//! Several patches are combined by a partition of unity: a node of patch `j` is weighted by
//! `q_j(H) / Σ_i q_i(H)` where `q_i` is patch `i`'s density (balance heuristic), so every region
//! of the sphere is counted once whatever the overlap. A *hemisphere patch* (Gauss–Legendre in
//! `H_z ∈ [0, 1]`, trapezoid in `φ`) covers broad integrands and the horizon, where lobe patches
//! are tapered to zero by a smooth factor `τ(H_z)` so that no patch sees the `H_z = 0`
//! discontinuity except the one whose domain ends there.
//!
//! Known limitations: a lobe sharper than about p = 100 that is itself cut by the horizon
//! (`N_z < 0.3`) is integrated by the hemisphere patch at its coarse resolution there.

use std::sync::OnceLock;

/// Gauss–Legendre nodes and weights on `[0, 1]` for `n` points (cached for n ≤ 64).
///
/// # Panics
/// If `n == 0` or `n > 64`.
pub fn gauss_legendre_01(n: usize) -> &'static [(f64, f64)] {
    static TABLE: OnceLock<Vec<Vec<(f64, f64)>>> = OnceLock::new();
    assert!(
        (1..=64).contains(&n),
        "gauss_legendre_01: n = {n} not in 1..=64"
    );
    &TABLE.get_or_init(|| (0..=64).map(compute_gauss_legendre_01).collect())[n]
}

fn compute_gauss_legendre_01(n: usize) -> Vec<(f64, f64)> {
    if n == 0 {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        // Initial guess (Tricomi), then Newton on P_n.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (p, d) = legendre(n, x);
            dp = d;
            let dx = p / d;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let (_, d) = legendre(n, x);
        dp = if d != 0.0 { d } else { dp };
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push(((1.0 - x) * 0.5, w * 0.5));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// Gauss–Laguerre nodes and weights for `∫_0^∞ e^{−t} g(t) dt` with `n` points (cached for
/// n ≤ 32). Nodes by Newton's method on the Laguerre recurrence (Numerical Recipes `gaulag`).
///
/// # Panics
/// If `n == 0` or `n > 32`.
pub fn gauss_laguerre(n: usize) -> &'static [(f64, f64)] {
    static TABLE: OnceLock<Vec<Vec<(f64, f64)>>> = OnceLock::new();
    assert!(
        (1..=32).contains(&n),
        "gauss_laguerre: n = {n} not in 1..=32"
    );
    &TABLE.get_or_init(|| (0..=32).map(compute_gauss_laguerre).collect())[n]
}

/// [`gauss_laguerre`]'s nodes as `(t, w e^t)`: the lobe patches integrate their integrand
/// itself, not its quotient by the `e^{−t}` that Gauss–Laguerre weights assume (computed once
/// per table, not per node: the same product, so the same bits).
///
/// # Panics
/// If `n == 0` or `n > 32`.
fn gauss_laguerre_times_exp(n: usize) -> &'static [(f64, f64)] {
    static TABLE: OnceLock<Vec<Vec<(f64, f64)>>> = OnceLock::new();
    assert!(
        (1..=32).contains(&n),
        "gauss_laguerre: n = {n} not in 1..=32"
    );
    &TABLE.get_or_init(|| {
        (0..=32)
            .map(|n| {
                let nodes = if n == 0 { &[][..] } else { gauss_laguerre(n) };
                nodes.iter().map(|&(t, w)| (t, w * t.exp())).collect()
            })
            .collect()
    })[n]
}

fn compute_gauss_laguerre(n: usize) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(n);
    let nf = n as f64;
    let mut z = 0.0f64;
    for i in 0..n {
        z = match i {
            0 => 3.0 / (1.0 + 2.4 * nf),
            1 => z + 15.0 / (1.0 + 2.5 * nf),
            _ => {
                let ai = (i - 1) as f64;
                z + ((1.0 + 2.55 * ai) / (1.9 * ai)) * (z - out[i - 2].0)
            }
        };
        let mut pp = 1.0;
        for _ in 0..200 {
            let (mut p1, mut p2) = (1.0f64, 0.0f64);
            for j in 0..n {
                let p3 = p2;
                p2 = p1;
                let jf = j as f64;
                p1 = ((2.0 * jf + 1.0 - z) * p2 - jf * p3) / (jf + 1.0);
            }
            pp = (nf * p1 - nf * p2) / z;
            let z1 = z;
            z = z1 - p1 / pp;
            if (z - z1).abs() <= 1e-15 * z.abs().max(1.0) {
                break;
            }
        }
        // Weight w = −1 / (pp · n · L_{n−1}(z)) with the NR normalization.
        let (mut p1, mut p2) = (1.0f64, 0.0f64);
        for j in 0..n {
            let p3 = p2;
            p2 = p1;
            let jf = j as f64;
            p1 = ((2.0 * jf + 1.0 - z) * p2 - jf * p3) / (jf + 1.0);
        }
        let _ = p1;
        let w = -1.0 / (pp * nf * p2);
        out.push((z, w));
    }
    out
}

fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    let d = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

/// One quadrature node: a unit direction and its weight with respect to solid angle.
#[derive(Clone, Copy, Debug)]
pub struct Node {
    pub h: [f64; 3],
    pub w: f64,
}

/// An orthonormal frame `(e1, e2)` perpendicular to the unit vector `z` (Duff et al. 2017,
/// "Building an orthonormal basis, revisited").
pub fn frame(z: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let sign = 1.0f64.copysign(z[2]);
    let a = -1.0 / (sign + z[2]);
    let b = z[0] * z[1] * a;
    (
        [1.0 + sign * z[0] * z[0] * a, sign * b, -sign * z[0]],
        [b, sign + z[1] * z[1] * a, -z[1]],
    )
}

/// Nodes of a lobe patch around the unit axis `z` with sharpness `lambda` (see the module
/// docs), `n_s` Gauss–Legendre nodes in the radial variable and `n_phi` in azimuth. Nodes below
/// the horizon (`H_z ≤ 0`) are kept: callers decide what the integrand is there.
///
/// # Panics
/// If `n_s` is not in `1..=64` or `n_phi == 0`.
pub fn lobe_patch(z: [f64; 3], lambda: f64, n_s: usize, n_phi: usize, out: &mut Vec<Node>) {
    assert!(n_phi > 0);
    let (e1, e2) = frame(z);
    let dphi = std::f64::consts::TAU / n_phi as f64;
    for_radial_nodes(lambda, n_s, |u, wr| {
        let r = (1.0 - u * u).max(0.0).sqrt();
        let w = wr * dphi;
        for k in 0..n_phi {
            let phi = (k as f64 + 0.5) * dphi;
            let (sp, cp) = phi.sin_cos();
            let h = [
                r * (cp * e1[0] + sp * e2[0]) + u * z[0],
                r * (cp * e1[1] + sp * e2[1]) + u * z[1],
                r * (cp * e1[2] + sp * e2[2]) + u * z[2],
            ];
            out.push(Node { h, w });
        }
    });
}

/// Calls `visit(u, w)` for the radial nodes of a lobe patch of sharpness `lambda`: `u = z·H`
/// and `w` the weight per radian of azimuth. Sharp patches (`2λ` well beyond the last
/// Gauss–Laguerre node) integrate in `t = λ(1 − u)` with Gauss–Laguerre, so that integrands of
/// slightly different sharpness (`e^{δ t}`) stay polynomial-smooth; broad patches map the whole
/// sphere with the inverse CDF of the truncated weight and Gauss–Legendre.
#[inline(always)]
pub fn for_radial_nodes(lambda: f64, n: usize, mut visit: impl FnMut(f64, f64)) {
    let mut nodes = [(0.0, 0.0); MAX_RADIAL_NODES];
    let len = radial_nodes(lambda, n, &mut nodes);
    for &(u, w) in &nodes[..len] {
        visit(u, w);
    }
}

/// Most radial nodes of a lobe patch ([`gauss_laguerre`]'s limit).
pub const MAX_RADIAL_NODES: usize = 32;

/// [`for_radial_nodes`]'s `(u, w)` written into `out`; returns how many. A loop over an array
/// rather than a callback, for callers that must stay in one function: a closure is compiled
/// apart from a [`multiversion`](https://docs.rs/multiversion) clone's AVX2 unless inlined.
///
/// # Panics
/// If `n == 0` or `n > MAX_RADIAL_NODES`.
#[inline(always)]
pub fn radial_nodes(lambda: f64, n: usize, out: &mut [(f64, f64); MAX_RADIAL_NODES]) -> usize {
    let lambda = lambda.max(1e-6);
    let lag = gauss_laguerre_times_exp(n);
    let t_last = lag[lag.len() - 1].0;
    if 2.0 * lambda > 1.5 * t_last {
        for (o, &(t, wt_exp)) in out.iter_mut().zip(lag) {
            *o = (1.0 - t / lambda, wt_exp / lambda);
        }
    } else {
        let big_e = -(-2.0 * lambda).exp_m1();
        for (o, &(s, ws)) in out.iter_mut().zip(gauss_legendre_01(n)) {
            let t = -(-s * big_e).ln_1p();
            let u = (1.0 - t / lambda).clamp(-1.0, 1.0);
            *o = (u, ws * big_e * t.exp() / lambda);
        }
    }
    n
}

/// Nodes of the hemisphere patch: Gauss–Legendre in `H_z ∈ (0, 1]` and the trapezoid rule in φ.
pub fn hemisphere_patch(n_z: usize, n_phi: usize, out: &mut Vec<Node>) {
    let dphi = std::f64::consts::TAU / n_phi as f64;
    for &(hz, wz) in gauss_legendre_01(n_z) {
        let r = (1.0 - hz * hz).max(0.0).sqrt();
        for k in 0..n_phi {
            let phi = (k as f64 + 0.5) * dphi;
            let (sp, cp) = phi.sin_cos();
            out.push(Node {
                h: [r * cp, r * sp, hz],
                w: wz * dphi,
            });
        }
    }
}

/// Smooth taper of the lobe patches towards the horizon: 0 at `H_z ≤ 0`, 1 at `H_z ≥ HORIZON_BAND`,
/// a C¹ smoothstep between.
#[inline]
pub fn horizon_taper(hz: f64) -> f64 {
    let x = (hz / HORIZON_BAND).clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Width in `H_z` of the band above the horizon that the hemisphere patch takes over.
pub const HORIZON_BAND: f64 = 0.3;

/// Direction with density `(m+1)/(2π) (z·H)^m` about `z` from `u ∈ [0,1)²`.
pub fn sample_cosine_power(z: [f64; 3], m: f64, u: [f64; 2]) -> [f64; 3] {
    let ct = (1.0 - u[0]).powf(1.0 / (m + 1.0));
    let st = (1.0 - ct * ct).max(0.0).sqrt();
    let (sp, cp) = (std::f64::consts::TAU * u[1]).sin_cos();
    let (e1, e2) = frame(z);
    [
        st * (cp * e1[0] + sp * e2[0]) + ct * z[0],
        st * (cp * e1[1] + sp * e2[1]) + ct * z[1],
        st * (cp * e1[2] + sp * e2[2]) + ct * z[2],
    ]
}

/// The density of [`sample_cosine_power`]: `(m+1)/(2π) (z·H)_+^m`.
#[inline]
pub fn cosine_power_pdf(z: [f64; 3], m: f64, h: [f64; 3]) -> f64 {
    (m + 1.0) / std::f64::consts::TAU * super::half_vector::clamped_pow(crate::lobe::dot(z, h), m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials() {
        let q = gauss_legendre_01(5);
        // Exact for degree ≤ 9 on [0, 1].
        let s: f64 = q.iter().map(|&(x, w)| w * x.powi(9)).sum();
        assert!((s - 0.1).abs() < 1e-14, "{s}");
    }

    #[test]
    fn gauss_laguerre_integrates_polynomials() {
        for n in [4usize, 6, 10] {
            let q = gauss_laguerre(n);
            // ∫ e^{−t} t^k dt = k! for k ≤ 2n − 1.
            let k = 2 * n - 1;
            let s: f64 = q.iter().map(|&(t, w)| w * t.powi(k as i32)).sum();
            let fact: f64 = (1..=k).map(|i| i as f64).product();
            assert!((s / fact - 1.0).abs() < 1e-9, "n {n}: {s} vs {fact}");
        }
    }

    #[test]
    fn lobe_patch_integrates_a_sharp_and_a_broad_lobe() {
        // (A lobe clamped at N·H = 0 with p ≈ 1 has a kink that converges slowly; broad
        // products are integrated on the hemisphere grid instead.)
        for &p in &[10.0f64, 1000.0, 1.0e5] {
            let z = [0.0, 0.6, 0.8];
            let mut nodes = Vec::new();
            lobe_patch(z, p, 8, 8, &mut nodes);
            // ∫ max(0, z·H)^p dω over the sphere = 2π/(p+1).
            let s: f64 = nodes
                .iter()
                .map(|n| {
                    let c = z[0] * n.h[0] + z[1] * n.h[1] + z[2] * n.h[2];
                    n.w * c.max(0.0).powf(p)
                })
                .sum();
            let exact = std::f64::consts::TAU / (p + 1.0);
            assert!((s / exact - 1.0).abs() < 1e-3, "p {p}: {s} vs {exact}");
        }
    }

    #[test]
    fn hemisphere_patch_measures_two_pi() {
        let mut nodes = Vec::new();
        hemisphere_patch(4, 7, &mut nodes);
        let s: f64 = nodes.iter().map(|n| n.w).sum();
        assert!((s - std::f64::consts::TAU).abs() < 1e-12);
    }

    #[test]
    fn frame_is_orthonormal() {
        for z in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [0.6, 0.0, 0.8],
            [0.36, 0.48, 0.8],
        ] {
            let (a, b) = frame(z);
            let d = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            assert!(d(a, z).abs() < 1e-12 && d(b, z).abs() < 1e-12 && d(a, b).abs() < 1e-12);
            assert!((d(a, a) - 1.0).abs() < 1e-12 && (d(b, b) - 1.0).abs() < 1e-12);
        }
    }
}
