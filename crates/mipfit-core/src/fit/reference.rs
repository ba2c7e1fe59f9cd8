//! The patent-literal fit, kept to measure what the fast fitter saves: eq. 3 as a 4-D
//! quadrature over light and view directions, BFGS with central-difference gradients, the
//! standard start (linear lobe), no table.
//!
//! Based on: US 7,973,799 B2 eq. 3 and FIG. 6 as written ("BFGS non-linear optimization for
//! large textures (e.g., 1024x1024 pixels) can still take several hours"). The quadrature is a
//! product midpoint rule with `n × 2n` cells per hemisphere (`LIGHT_VIEW_CELLS`), which cannot
//! resolve lobes much sharper than `p ≈ n²`; it is for timing, not for quality.

use super::bfgs::{minimize, BfgsOptions};
use super::texel::{LobeParams, TexelFit};
use crate::error::light_view::e3_light_view_quadrature;
use crate::error::quadrature::frame;
use crate::lobe::{MAX_POWER, MIN_POWER};
use crate::target::Comp;

/// Cells per hemisphere side of the 4-D quadrature.
pub const LIGHT_VIEW_CELLS: usize = 8;

fn e3(comps: &[Comp], n: [f64; 3], k: f64, p: f64) -> f64 {
    e3_light_view_quadrature(LIGHT_VIEW_CELLS, |h| {
        let t: f64 = comps
            .iter()
            .map(|c| {
                let d = c.n[0] * h[0] + c.n[1] * h[1] + c.n[2] * h[2];
                if d > 0.0 {
                    c.c * d.powf(c.p)
                } else {
                    0.0
                }
            })
            .sum();
        let d = n[0] * h[0] + n[1] * h[1] + n[2] * h[2];
        let f = if d > 0.0 { k * p * d.powf(p) } else { 0.0 };
        (t - f) * (t - f)
    })
}

/// Fits one texel the patent's way from `start` with `k` fixed.
pub fn fit_texel_reference(
    comps: &[Comp],
    start: LobeParams,
    k: f64,
    opts: &BfgsOptions,
) -> TexelFit {
    let (e1, e2) = frame(start.n);
    let at = |x: &[f64; 3]| {
        let m = [
            start.n[0] + x[0] * e1[0] + x[1] * e2[0],
            start.n[1] + x[0] * e1[1] + x[1] * e2[1],
            start.n[2] + x[0] * e1[2] + x[1] * e2[2],
        ];
        let l = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
        (
            [m[0] / l, m[1] / l, m[2] / l],
            x[2].exp().clamp(MIN_POWER, MAX_POWER),
        )
    };
    let value = |x: &[f64; 3]| {
        let (n, p) = at(x);
        e3(comps, n, k, p)
    };
    let scale = value(&[0.0, 0.0, start.p.max(MIN_POWER).ln()]).max(1e-300);
    let objective = |x: &[f64; 3]| {
        let f = value(x) / scale;
        let mut g = [0.0; 3];
        for i in 0..3 {
            let h = 1e-5;
            let mut a = *x;
            a[i] += h;
            let mut b = *x;
            b[i] -= h;
            g[i] = (value(&a) - value(&b)) / (2.0 * h * scale);
        }
        (f, g)
    };
    let r = minimize([0.0, 0.0, start.p.max(MIN_POWER).ln()], objective, opts);
    let (n, p) = at(&r.x);
    TexelFit {
        n,
        p,
        k,
        error: r.f * scale,
        relative_error: f64::NAN,
        iterations: r.iterations,
        evaluations: r.evaluations * 7,
        converged: r.converged,
    }
}
