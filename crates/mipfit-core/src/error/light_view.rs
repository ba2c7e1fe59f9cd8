//! The patent's eq. 3 (error over all light and view directions), reduced exactly to a weighted
//! integral over half vectors, and the patent-literal 4-D quadrature kept for comparison.
//!
//! Based on: US 7,973,799 B2 eq. 3; SPEC §3. Because Blinn-Phong lobes depend on `H` only, the
//! change of variables `L = 2(V·H)H − V`, `dω_L = 4 (V·H) dω_H` turns
//! `e3 = ∫_{L_z>0} ∫_{V_z>0} (T − f)² dω_L dω_V` into `∫ (T − f)² w(H_z) dω_H` with
//! `w(h) = ∫_{V_z>0, V·H>0, L_z>0} 4 (V·H) dω_V`.
//!
//! Derivation of the 1-D form used here: write `V = cos α H + sin α (cos β e1 + sin β e2)` with
//! `e1` in the plane of `H` and `z`. Then `V_z = cos α h + sin α cos β s` and
//! `L_z = cos α h − sin α cos β s` (`s = sqrt(1 − h²)`), so both are positive exactly when
//! `|cos β| < cot α · h / s`, an arc of measure `m(α) = 2π − 4 arccos(min(1, cot α h/s))`. Hence
//! `w(h) = ∫_0^{π/2} 4 cos α sin α m(α) dα`, with `w(1) = 4π`, `w(0) = 0`. It is tabulated once
//! at 1025 points (error of linear interpolation below 10⁻⁵ relative).

use std::sync::OnceLock;

const TABLE_N: usize = 1025;

fn weight_exact(h: f64) -> f64 {
    if h <= 0.0 {
        return 0.0;
    }
    let s = (1.0 - h * h).max(0.0).sqrt();
    // Midpoint rule on α with many points: the integrand is continuous and piecewise smooth.
    let n = 4000;
    let da = std::f64::consts::FRAC_PI_2 / n as f64;
    let mut sum = 0.0;
    for i in 0..n {
        let a = (i as f64 + 0.5) * da;
        let (sa, ca) = a.sin_cos();
        let c = if s == 0.0 {
            f64::INFINITY
        } else {
            ca / sa * h / s
        };
        let m = if c >= 1.0 {
            std::f64::consts::TAU
        } else {
            std::f64::consts::TAU - 4.0 * c.acos()
        };
        sum += 4.0 * ca * sa * m * da;
    }
    sum
}

fn table() -> &'static [f64] {
    static T: OnceLock<Vec<f64>> = OnceLock::new();
    T.get_or_init(|| {
        (0..TABLE_N)
            .map(|i| weight_exact(i as f64 / (TABLE_N - 1) as f64))
            .collect()
    })
}

/// The eq. 3 weight `w(H_z)` (see the module docs): `e3 = ∫ (T − f)² w(H_z) dω_H`.
/// Zero at and below the horizon, `4π` at `H_z = 1`.
pub fn eq3_weight(hz: f64) -> f64 {
    if hz <= 0.0 {
        return 0.0;
    }
    let t = table();
    let x = hz.min(1.0) * (TABLE_N - 1) as f64;
    let i = (x as usize).min(TABLE_N - 2);
    let f = x - i as f64;
    t[i] * (1.0 - f) + t[i + 1] * f
}

/// Patent-literal eq. 3: `∫_{L_z>0} ∫_{V_z>0} (T(H) − f(H))² dω_L dω_V` by a product midpoint
/// rule over `n × 2n` cells of each hemisphere (`n⁴·4` evaluations of the integrand).
/// `integrand(h)` must return `(T(H) − f(H))²` for the unit half vector `h`. This is the
/// expensive form the patent optimized (its "several hours" per 1024²); mipfit keeps it only to
/// measure that cost (`mipfit fit --reference`) and to check [`eq3_weight`].
pub fn e3_light_view_quadrature(n: usize, mut integrand: impl FnMut([f64; 3]) -> f64) -> f64 {
    let dirs = hemisphere_midpoints(n);
    let mut sum = 0.0;
    for &(l, wl) in &dirs {
        for &(v, wv) in &dirs {
            let h = [l[0] + v[0], l[1] + v[1], l[2] + v[2]];
            let len = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
            if len < 1e-12 {
                continue;
            }
            let h = [h[0] / len, h[1] / len, h[2] / len];
            sum += wl * wv * integrand(h);
        }
    }
    sum
}

/// Midpoint cells of the upper hemisphere, uniform in `cos θ` and `φ` (equal solid angle).
fn hemisphere_midpoints(n: usize) -> Vec<([f64; 3], f64)> {
    let m = 2 * n;
    let w = std::f64::consts::TAU / (n * m) as f64;
    let mut out = Vec::with_capacity(n * m);
    for i in 0..n {
        let z = (i as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        for j in 0..m {
            let phi = (j as f64 + 0.5) * std::f64::consts::TAU / m as f64;
            out.push(([r * phi.cos(), r * phi.sin(), z], w));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weight_endpoints() {
        assert!((eq3_weight(1.0) - 4.0 * std::f64::consts::PI).abs() < 1e-3);
        assert_eq!(eq3_weight(0.0), 0.0);
        assert!(eq3_weight(0.5) > 0.0 && eq3_weight(0.5) < eq3_weight(0.9));
    }

    #[test]
    fn half_vector_form_matches_light_view_form() {
        // For a broad lobe (resolvable by the 4-D midpoint rule) both forms of eq. 3 agree.
        let n = [0.3f64, 0.0, (1.0f64 - 0.09).sqrt()];
        let p = 4.0;
        let g = |h: [f64; 3]| {
            let c = (n[0] * h[0] + n[1] * h[1] + n[2] * h[2]).max(0.0);
            let v = p * c.powf(p);
            v * v
        };
        let four_d = e3_light_view_quadrature(40, g);
        // Half-vector form on a fine hemisphere midpoint grid.
        let dirs = hemisphere_midpoints(400);
        let two_d: f64 = dirs.iter().map(|&(h, w)| w * g(h) * eq3_weight(h[2])).sum();
        assert!((four_d / two_d - 1.0).abs() < 0.01, "{four_d} vs {two_d}");
    }
}
