//! BFGS quasi-Newton minimization in three variables, with a backtracking Armijo line search.
//!
//! Based on: Nocedal & Wright, "Numerical Optimization" (2nd ed.), Algorithm 6.1 (BFGS),
//! eq. 6.17 (inverse-Hessian update), eq. 6.20 (initial scaling), Algorithm 3.1 (backtracking).
//! The patent names BFGS (US 7,973,799 B2, FIG. 6 step 42). Written by hand: the problem has
//! three variables and runs millions of times, so a fixed-size, allocation-free loop matters
//! more than a general optimizer crate's flexibility.

/// Stopping rules.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BfgsOptions {
    /// Most iterations (line searches).
    pub max_iter: usize,
    /// Converged when the largest gradient component is below this.
    pub gtol: f64,
    /// Converged when an iteration lowers the objective by less than this (absolute) and moves
    /// less than `xtol`.
    pub ftol: f64,
    pub xtol: f64,
    /// Most step halvings in one line search (each costs an evaluation).
    pub max_backtracks: usize,
}

impl Default for BfgsOptions {
    fn default() -> Self {
        BfgsOptions {
            max_iter: 60,
            gtol: 1e-6,
            ftol: 1e-10,
            xtol: 1e-6,
            max_backtracks: 16,
        }
    }
}

/// Result of [`minimize`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BfgsResult {
    pub x: [f64; 3],
    pub f: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub converged: bool,
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn mat_vec(h: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    [dot(&h[0], v), dot(&h[1], v), dot(&h[2], v)]
}

/// Minimizes `f` from `x0`. `f(x)` returns the value and the gradient.
pub fn minimize(
    x0: [f64; 3],
    f: impl FnMut(&[f64; 3]) -> (f64, [f64; 3]),
    opts: &BfgsOptions,
) -> BfgsResult {
    minimize_from(x0, None, None, f, opts)
}

/// [`minimize`] with what the caller already knows at `x0`: `at_x0`, the value and gradient
/// there (saves the first evaluation), and `inverse_hessian`, a symmetric positive definite
/// estimate of the inverse Hessian there (the first step is then a quasi-Newton step at full
/// length instead of a capped gradient step; Nocedal & Wright §6.1 allow any such `H₀`).
/// Evaluations counted in the result include only the calls made here.
pub fn minimize_from(
    x0: [f64; 3],
    at_x0: Option<(f64, [f64; 3])>,
    inverse_hessian: Option<[[f64; 3]; 3]>,
    mut f: impl FnMut(&[f64; 3]) -> (f64, [f64; 3]),
    opts: &BfgsOptions,
) -> BfgsResult {
    let mut x = x0;
    let (mut fx, mut g, mut evals) = match at_x0 {
        Some((fx, g)) => (fx, g, 0),
        None => {
            let (fx, g) = f(&x);
            (fx, g, 1)
        }
    };
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut h = inverse_hessian.unwrap_or(identity);
    let mut first_update = inverse_hessian.is_none();
    let mut converged = false;
    let mut iter = 0;
    while iter < opts.max_iter {
        if g.iter().all(|v| v.abs() < opts.gtol) {
            converged = true;
            break;
        }
        iter += 1;
        let mut d = mat_vec(&h, &g).map(|v| -v);
        let mut slope = dot(&g, &d);
        if slope >= 0.0 || !slope.is_finite() {
            h = identity;
            first_update = true;
            d = g.map(|v| -v);
            slope = dot(&g, &d);
        }
        // First step of the first iteration: move at most 0.5 in any variable.
        let dmax = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut alpha = if first_update && dmax > 0.5 {
            0.5 / dmax
        } else {
            1.0
        };
        let mut accepted = None;
        for _ in 0..opts.max_backtracks {
            let xn = [
                x[0] + alpha * d[0],
                x[1] + alpha * d[1],
                x[2] + alpha * d[2],
            ];
            let (fnew, gnew) = f(&xn);
            evals += 1;
            if fnew.is_finite() && fnew <= fx + 1e-4 * alpha * slope {
                accepted = Some((xn, fnew, gnew));
                break;
            }
            alpha *= 0.5;
            // A decrease this small is below what the objective resolves (`ftol`): where
            // the objective is a quadrature, its last digits do not decrease smoothly, and
            // halving on would only spend evaluations (most of a polish's, before this).
            if alpha * -slope < opts.ftol {
                break;
            }
        }
        let Some((xn, fnew, gnew)) = accepted else {
            // No decrease along a descent direction: at a minimum to working precision…
            converged = g.iter().all(|v| v.abs() < opts.gtol.sqrt());
            if converged || first_update {
                break;
            }
            // …or the inverse Hessian (a caller's estimate, or an update) points badly: start
            // again from the gradient.
            h = identity;
            first_update = true;
            continue;
        };
        let s = [xn[0] - x[0], xn[1] - x[1], xn[2] - x[2]];
        let y = [gnew[0] - g[0], gnew[1] - g[1], gnew[2] - g[2]];
        let sy = dot(&s, &y);
        let small_step = s.iter().all(|v| v.abs() < opts.xtol) && (fx - fnew).abs() < opts.ftol;
        x = xn;
        fx = fnew;
        g = gnew;
        if small_step {
            converged = true;
            break;
        }
        if sy > 1e-16 {
            if first_update {
                let scale = sy / dot(&y, &y);
                h = identity.map(|r| r.map(|v| v * scale));
                first_update = false;
            }
            // H ← (I − ρ s yᵀ) H (I − ρ y sᵀ) + ρ s sᵀ
            let rho = 1.0 / sy;
            let hy = mat_vec(&h, &y);
            let yhy = dot(&y, &hy);
            let mut hn = h;
            for i in 0..3 {
                for j in 0..3 {
                    hn[i][j] = h[i][j] - rho * (s[i] * hy[j] + hy[i] * s[j])
                        + (rho * rho * yhy + rho) * s[i] * s[j];
                }
            }
            h = hn;
        }
    }
    if !converged && g.iter().all(|v| v.abs() < opts.gtol) {
        converged = true;
    }
    BfgsResult {
        x,
        f: fx,
        iterations: iter,
        evaluations: evals,
        converged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimizes_rosenbrock_like_quadratic() {
        let f = |x: &[f64; 3]| {
            let a = x[0] - 1.0;
            let b = x[1] - x[0] * x[0];
            let c = x[2] + 2.0;
            (
                a * a + 10.0 * b * b + 3.0 * c * c,
                [2.0 * a - 40.0 * b * x[0], 20.0 * b, 6.0 * c],
            )
        };
        let r = minimize([-1.0, 1.0, 0.0], f, &BfgsOptions::default());
        assert!(r.converged, "{r:?}");
        assert!(
            (r.x[0] - 1.0).abs() < 1e-5
                && (r.x[1] - 1.0).abs() < 1e-5
                && (r.x[2] + 2.0).abs() < 1e-5
        );
    }

    /// A positive definite, ill-scaled Hessian.
    const Q: [[f64; 3]; 3] = [[40.0, 3.0, 0.0], [3.0, 2.0, 0.5], [0.0, 0.5, 1.0]];

    /// The quadratic `½ xᵀ Q x − bᵀ x`: its exact value and gradient.
    fn quadratic(x: &[f64; 3]) -> (f64, [f64; 3]) {
        let q = Q;
        let b = [1.0, -2.0, 0.3];
        let qx = mat_vec(&q, x);
        (
            0.5 * dot(x, &qx) - dot(&b, x),
            [qx[0] - b[0], qx[1] - b[1], qx[2] - b[2]],
        )
    }

    #[test]
    fn the_exact_inverse_hessian_takes_one_newton_step() {
        // Q⁻¹ of `quadratic`, by its cofactors.
        let cof = |i: usize, j: usize| {
            let (r0, r1, c0, c1) = ((i + 1) % 3, (i + 2) % 3, (j + 1) % 3, (j + 2) % 3);
            Q[r0][c0] * Q[r1][c1] - Q[r0][c1] * Q[r1][c0]
        };
        let det: f64 = (0..3).map(|j| Q[0][j] * cof(0, j)).sum();
        let inv: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| cof(j, i) / det));
        for i in 0..3 {
            let row = mat_vec(&inv, &[Q[0][i], Q[1][i], Q[2][i]]);
            for (j, v) in row.iter().enumerate() {
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        let x0 = [0.3, -0.2, 1.0];
        let warm = minimize_from(
            x0,
            Some(quadratic(&x0)),
            Some(inv),
            quadratic,
            &BfgsOptions::default(),
        );
        let cold = minimize(x0, quadratic, &BfgsOptions::default());
        assert!(warm.converged && cold.converged, "{warm:?} {cold:?}");
        // One step to the minimum, one evaluation there (the value at x0 was given).
        assert_eq!(warm.evaluations, 1, "{warm:?}");
        assert!(cold.evaluations > 3, "{cold:?}");
        for i in 0..3 {
            assert!((warm.x[i] - cold.x[i]).abs() < 1e-5, "{warm:?} {cold:?}");
        }
    }

    #[test]
    fn a_noisy_objective_stops_without_halving_to_the_end() {
        // The quadratic with deterministic noise, as a quadrature's last digits: 10⁻¹¹ in the
        // value and 10⁻⁵ in the gradient, so that `gtol` is never met. Once the predicted
        // decrease is below `ftol` the line search gives up at once, instead of spending its
        // `max_backtracks` evaluations on noise (it did, on most of the fitter's texels).
        let mut calls = 0u64;
        let mut noise = move || {
            calls += 1;
            (calls.wrapping_mul(2_654_435_761) % 1000) as f64 / 500.0 - 1.0
        };
        let noisy = |x: &[f64; 3]| {
            let (f, g) = quadratic(x);
            (f + 1e-11 * noise(), g.map(|v| v + 1e-5 * noise()))
        };
        let r = minimize([0.3, -0.2, 1.0], noisy, &BfgsOptions::default());
        let exact = minimize([0.3, -0.2, 1.0], quadratic, &BfgsOptions::default());
        for i in 0..3 {
            assert!((r.x[i] - exact.x[i]).abs() < 1e-3, "{r:?} {exact:?}");
        }
        let opts = BfgsOptions::default();
        assert!(
            r.evaluations < exact.evaluations + opts.max_backtracks / 2,
            "{} evaluations on the noisy objective, {} on the exact one",
            r.evaluations,
            exact.evaluations
        );
    }
}
