//! The error of one lobe against the target of one coarse texel, with its gradient: the
//! patent's eq. 4 (over half vectors) or eq. 3 through the exact `w(H_z)` weight.
//!
//! Based on: US 7,973,799 B2 eq. 3, eq. 4; SPEC §3. The target is a mixture of lobes
//! `T(H) = Σ_j c_j max(0, N_j·H)^{p_j}` (see [`crate::target`]); the candidate lobe is
//! `f(H) = k p max(0, N·H)^p`. With `f̂ = f / k` the error is the quadratic
//! `e(k) = A − 2 k B + k² C`, `A = ∫ T² w`, `B = ∫ T f̂ w`, `C = ∫ f̂² w`, `w = 1` (eq. 4) or
//! `w = eq3_weight(H_z)` (eq. 3).
//!
//! Every term is a sum of *pair integrals* `∫ (A·H)^a (B·H)^b w dω`, each evaluated on a patch
//! adapted to that product (see [`super::quadrature`]): the product of two sharp lobes is,
//! to leading order, a spherical Gaussian of axis `aA + bB` and sharpness `λ = |aA + bB|`, and
//! Gauss–Laguerre nodes in `t = λ(1 − cos θ)` about that axis, with the midpoint rule in
//! azimuth, integrate the exact product (about 10⁻⁶ relative for coincident lobes of any power
//! from about 10 to 10⁶). The node counts (`pair_patch`, from [`QuadratureOptions::default`]'s
//! `lobe = (3, 4)`), radial × azimuthal, depend on `λ` and on the pair's separation
//! `s = 2ab/(a + b) · (1 − A·B)`:
//!
//! | case | nodes |
//! |---|---|
//! | `λ ≥ 1000` and `s < 4`, or `λ ≥ 40` and `s < 1` | 3 × 4 = 12 |
//! | otherwise, `λ ≥ 100` and `s < 8` | 5 × 6 = 30 |
//! | otherwise | 7 × 8 = 56 |
//!
//! (nodes below the horizon are dropped). The patch is used only when the product's axis is
//! above the horizon with `λ (1 − sin θ_axis) > 18`; other products (broad, or reaching the
//! horizon) use a Gauss–Legendre grid on the hemisphere, 16 in `H_z` × 24 in azimuth = 384
//! nodes (`QuadratureOptions::hemisphere`), and pairs with `s > 40` (product below `e^{−20}` of
//! its coincident value) are skipped. `A` (target against itself, `K(K+1)/2` pairs) is computed
//! once per texel; each evaluation costs `K + 1` pair integrals, independent of the footprint's
//! size. For eq. 4, a lobe's own square (`C`, and each component's in `A`) is the closed form
//! `∫ (N·H)^{2p} dω = 2π/(2p + 1)` wherever the patch test finds it clear of the horizon.
//!
//! Accuracy: `|Δe| ≲ 10⁻⁵ A`, and `10⁻⁴ A` where a lobe has `p < 2` (its clamp at `N·H = 0`
//! is a kink the hemisphere grid resolves more slowly); see the tests below, against brute
//! force and against a dense quadrature over 200 random configurations. The error is a
//! difference of terms of size `A`, so a fit whose error is below about `10⁻³ A` is resolved
//! only to that absolute level; such texels are already nearly homogeneous.
//!
//! The gradient returned is the quadrature of the exact gradient of the integral
//! (`−2 ∫ (T − f) ∂f/∂θ`) at the current nodes; it agrees with the derivative of the
//! evaluated error to the accuracy of the quadrature.
//!
//! The node loops run four nodes at a time, sums in node order (`crate::lanes`).

use super::light_view::eq3_weight;
use super::quadrature::{
    frame, gauss_laguerre, hemisphere_patch, horizon_taper, radial_nodes, Node, MAX_RADIAL_NODES,
};
use crate::lanes::{self, dot_lanes, lane, Lane, LANES};
use crate::lobe::dot;
use crate::target::Comp;
use multiversion::multiversion;
use std::sync::OnceLock;

/// Which error integral to minimize or report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ErrorIntegral {
    /// Eq. 4: `∫_{H_z>0} (T − f)² dω_H`.
    #[default]
    Eq4,
    /// Eq. 3: `∫∫ (T − f)² dω_L dω_V`, evaluated exactly as `∫ (T − f)² w(H_z) dω_H`.
    Eq3,
}

impl crate::names::Named for ErrorIntegral {
    const ALL: &'static [ErrorIntegral] = &[ErrorIntegral::Eq4, ErrorIntegral::Eq3];

    /// Name used on the command line and in KTX2 metadata.
    fn name(self) -> &'static str {
        match self {
            ErrorIntegral::Eq4 => "eq4",
            ErrorIntegral::Eq3 => "eq3",
        }
    }

    fn help(self) -> &'static str {
        match self {
            ErrorIntegral::Eq4 => "eq. 4: error over all half vectors (default)",
            ErrorIntegral::Eq3 => {
                "eq. 3: error over all light and view directions (exact, through the w(H_z) weight)"
            }
        }
    }
}

impl ErrorIntegral {
    #[inline]
    fn weight(self, hz: f64) -> f64 {
        match self {
            ErrorIntegral::Eq4 => 1.0,
            ErrorIntegral::Eq3 => eq3_weight(hz),
        }
    }
}

/// Node counts of the quadrature. The defaults were chosen by the accuracy test in this file
/// (relative error of each pair integral below 10⁻⁵ against a brute-force integral).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadratureOptions {
    /// Radial (Gauss–Laguerre) × azimuthal nodes of each product patch.
    pub lobe: (usize, usize),
    /// `H_z` × azimuthal nodes of the hemisphere grid used for broad products.
    pub hemisphere: (usize, usize),
}

impl Default for QuadratureOptions {
    fn default() -> Self {
        QuadratureOptions {
            lobe: (3, 4),
            hemisphere: (16, 24),
        }
    }
}

/// Error and gradient at one parameter point, before `k` is chosen.
#[derive(Clone, Copy, Debug, Default)]
pub struct Moments {
    /// `A = ∫ T² w`.
    pub a: f64,
    /// `B = ∫ T f̂ w`.
    pub b: f64,
    /// `C = ∫ f̂² w`.
    pub c: f64,
    /// `∂B/∂θ` for θ = (u, v, ln p).
    pub db: [f64; 3],
    /// `∂C/∂θ`.
    pub dc: [f64; 3],
}

impl Moments {
    /// Error for a fixed `k`: `A − 2kB + k²C`, clamped at 0 (rounding can make it slightly negative).
    pub fn error(&self, k: f64) -> f64 {
        (self.a - 2.0 * k * self.b + k * k * self.c).max(0.0)
    }

    /// Gradient of [`Moments::error`] with respect to θ for a fixed `k`.
    pub fn gradient(&self, k: f64) -> [f64; 3] {
        let mut g = [0.0; 3];
        for (i, gi) in g.iter_mut().enumerate() {
            *gi = -2.0 * k * self.db[i] + k * k * self.dc[i];
        }
        g
    }

    /// The `k ≥ 0` that minimizes the error at this point: `B / C`.
    pub fn best_k(&self) -> f64 {
        if self.c > 0.0 {
            (self.b / self.c).max(0.0)
        } else {
            0.0
        }
    }
}

/// The error function of one texel: its target and options.
#[derive(Clone, Debug)]
pub struct TexelProblem {
    comps: Vec<Comp>,
    integral: ErrorIntegral,
    quad: QuadratureOptions,
    /// `A = ∫ T² w`, the error of the zero lobe (computed on first use: nearly exact texels
    /// never need it).
    target_energy: OnceLock<f64>,
}

/// `max(0, c)^p`, 0 for `c ≤ 0`.
#[inline]
pub(crate) fn clamped_pow(c: f64, p: f64) -> f64 {
    if c <= 0.0 {
        0.0
    } else {
        (p * c.ln()).exp()
    }
}

/// Smallest `λ (1 − sin θ_axis)` for which a product patch is used: the product lobe is then
/// below `e^{−18} ≈ 1.5·10⁻⁸` of its peak at the horizon, so clipping there costs nothing.
const SHARP_MARGIN: f64 = 18.0;

/// Pairs whose peaks are further apart than this (in `2ab/(a+b)·(1 − cos γ)`, the exponent of
/// the product's attenuation) are skipped: their product is below `e^{−20}` of its coincident
/// value.
const SEPARATION_CUTOFF: f64 = 40.0;

/// Where the nodes of a pair integral go ([`pair_patch`]).
enum PairPatch {
    /// The lobes are too far apart for their product to count.
    Skip,
    /// A patch about the product's axis `z` (frame `e1`, `e2`), sharpness `lambda`: `n` radial
    /// (Gauss–Laguerre) × `n_phi` azimuthal nodes.
    Sharp {
        z: [f64; 3],
        e1: [f64; 3],
        e2: [f64; 3],
        lambda: f64,
        n: usize,
        n_phi: usize,
    },
    /// The hemisphere grid.
    Hemisphere,
}

/// The quadrature of the integral over `H_z > 0` of the product of two lobes
/// `(A·H)^a (B·H)^b`. Sharp products get a patch around the spherical-Gaussian product axis
/// `aA + bB` (see [`super::quadrature`]); broad ones, and ones that reach the horizon, get the
/// hemisphere grid. [`PairNodes::fill`] lays its nodes out.
#[inline(always)]
fn pair_patch(
    a_dir: [f64; 3],
    a: f64,
    b_dir: [f64; 3],
    b: f64,
    quad: QuadratureOptions,
) -> PairPatch {
    let r = [
        a * a_dir[0] + b * b_dir[0],
        a * a_dir[1] + b * b_dir[1],
        a * a_dir[2] + b * b_dir[2],
    ];
    let lambda = dot(r, r).sqrt();
    let z = if lambda > 0.0 {
        [r[0] / lambda, r[1] / lambda, r[2] / lambda]
    } else {
        [0.0, 0.0, 1.0]
    };
    // Separation of the two lobes in units of their widths: the product's peak is about
    // `e^{−sep/2}` of that of coincident lobes. Far-apart pairs contribute nothing measurable.
    let cos_ab = dot(a_dir, b_dir).clamp(-1.0, 1.0);
    let sep = 2.0 * a * b / (a + b).max(1e-300) * (1.0 - cos_ab);
    if sep > SEPARATION_CUTOFF {
        return PairPatch::Skip;
    }
    // Products of moderately sharp or well-separated lobes are anisotropic and less Gaussian:
    // give them more nodes (thresholds from `default_quadrature_agrees_with_a_dense_one`).
    let n = if (lambda >= 1000.0 && sep < 4.0) || (lambda >= 40.0 && sep < 1.0) {
        quad.lobe.0
    } else if lambda >= 100.0 && sep < 8.0 {
        quad.lobe.0 + 2
    } else {
        quad.lobe.0 + 4
    };
    let n_phi = quad.lobe.1 + (n - quad.lobe.0);
    let t_last = gauss_laguerre(n).last().map_or(0.0, |n| n.0);
    let to_horizon = 1.0 - (1.0 - z[2] * z[2]).max(0.0).sqrt();
    let sharp = z[2] > 0.0 && lambda * to_horizon > SHARP_MARGIN && 2.0 * lambda > 1.5 * t_last;
    if sharp {
        let (e1, e2) = frame(z);
        PairPatch::Sharp {
            z,
            e1,
            e2,
            lambda,
            n,
            n_phi,
        }
    } else {
        PairPatch::Hemisphere
    }
}

/// `(sin φ_k, cos φ_k)` at the midpoints of `n` equal azimuth steps (cached for n ≤ 64).
fn azimuths(n: usize) -> &'static [(f64, f64)] {
    static T: OnceLock<Vec<Vec<(f64, f64)>>> = OnceLock::new();
    let t = T.get_or_init(|| {
        (0..=64)
            .map(|n| {
                (0..n)
                    .map(|k| ((k as f64 + 0.5) * std::f64::consts::TAU / n as f64).sin_cos())
                    .collect()
            })
            .collect()
    });
    &t[n.min(64)]
}

/// [`azimuths`] as separate `sin` and `cos` tables (structure of arrays, so that the node
/// loops of [`PairNodes::fill`] vectorize).
fn azimuth_lanes(n: usize) -> (&'static [f64], &'static [f64]) {
    type Tables = Vec<(Vec<f64>, Vec<f64>)>;
    static T: OnceLock<Tables> = OnceLock::new();
    let t = T.get_or_init(|| {
        (0..=64)
            .map(|n| azimuths(n).iter().copied().unzip())
            .collect()
    });
    let (s, c) = &t[n.min(64)];
    (s, c)
}

/// A hemisphere grid, as nodes and as lanes for the pair integrals.
struct Hemisphere {
    nodes: Vec<Node>,
    lanes: PairNodes,
}

impl Hemisphere {
    fn new(res: (usize, usize)) -> Self {
        let mut nodes = Vec::new();
        hemisphere_patch(res.0, res.1, &mut nodes);
        let n = nodes.len().next_multiple_of(LANES);
        let mut lanes = PairNodes {
            len: nodes.len(),
            hx: vec![0.0; n],
            hy: vec![0.0; n],
            hz: vec![1.0; n],
            w: vec![0.0; n],
        };
        for (i, nd) in nodes.iter().enumerate() {
            lanes.hx[i] = nd.h[0];
            lanes.hy[i] = nd.h[1];
            lanes.hz[i] = nd.h[2];
            lanes.w[i] = nd.w;
        }
        Hemisphere { nodes, lanes }
    }
}

/// Hemisphere grids built so far, by resolution.
type HemisphereCache = std::sync::Mutex<Vec<((usize, usize), &'static Hemisphere)>>;

fn hemisphere_nodes(res: (usize, usize)) -> &'static Hemisphere {
    // The default resolution is on the fitter's hot path: no lock for it.
    static DEFAULT: OnceLock<Hemisphere> = OnceLock::new();
    if res == QuadratureOptions::default().hemisphere {
        return DEFAULT.get_or_init(|| Hemisphere::new(res));
    }
    static T: OnceLock<HemisphereCache> = OnceLock::new();
    let m = T.get_or_init(Default::default);
    let mut g = m.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(&(_, h)) = g.iter().find(|(r, _)| *r == res) {
        return h;
    }
    // Leaked once per distinct resolution (a handful per process).
    let h: &'static Hemisphere = Box::leak(Box::new(Hemisphere::new(res)));
    g.push((res, h));
    h
}

/// The nodes of one pair integral ([`pair_patch`]) in lanes ([`crate::lanes`]): direction
/// and weight, the eq. 3 weight folded in; nodes `len..` up to the next multiple of [`LANES`]
/// have zero weight at `+Z`. The vectors hold the largest product patch, and grow once for an
/// eq. 3 hemisphere grid (eq. 4 uses the shared one).
struct PairNodes {
    len: usize,
    hx: Vec<f64>,
    hy: Vec<f64>,
    hz: Vec<f64>,
    w: Vec<f64>,
}

impl PairNodes {
    /// A buffer for every product patch of `quad` (the largest has `lobe + (4, 4)` nodes).
    fn new(quad: QuadratureOptions) -> Self {
        let mut nodes = PairNodes {
            len: 0,
            hx: Vec::new(),
            hy: Vec::new(),
            hz: Vec::new(),
            w: Vec::new(),
        };
        nodes.hold((quad.lobe.0 + 4) * (quad.lobe.1 + 4));
        nodes
    }

    /// Grows the vectors to hold `n` nodes and their padding.
    fn hold(&mut self, n: usize) {
        let n = n.next_multiple_of(LANES);
        if self.w.len() < n {
            for v in [&mut self.hx, &mut self.hy, &mut self.hz, &mut self.w] {
                v.resize(n, 0.0);
            }
        }
    }

    /// The nodes of `(A·H)^a (B·H)^b`: those of [`pair_patch`], with zero weight below the
    /// horizon (so that the lanes need no compaction). The hemisphere grid of eq. 4 is the
    /// shared one, not a copy. Inlined into its callers, so that their AVX2 clones hold it.
    #[inline(always)]
    fn fill(
        &mut self,
        (a_dir, a): ([f64; 3], f64),
        (b_dir, b): ([f64; 3], f64),
        integral: ErrorIntegral,
        quad: QuadratureOptions,
    ) -> &PairNodes {
        let mut k = 0;
        match pair_patch(a_dir, a, b_dir, b, quad) {
            PairPatch::Skip => {}
            PairPatch::Sharp {
                z,
                e1,
                e2,
                lambda,
                n,
                n_phi,
            } => {
                let dphi = std::f64::consts::TAU / n_phi as f64;
                let (sin, cos) = azimuth_lanes(n_phi);
                let mut radial = [(0.0, 0.0); MAX_RADIAL_NODES];
                let n_radial = radial_nodes(lambda, n, &mut radial);
                self.hold(n_radial * n_phi);
                let (hx, hy, hz, w) = (&mut self.hx, &mut self.hy, &mut self.hz, &mut self.w);
                for &(u, wr) in &radial[..n_radial] {
                    let rr = (1.0 - u * u).max(0.0).sqrt();
                    let wphi = wr * dphi;
                    let (hx, hy) = (&mut hx[k..k + n_phi], &mut hy[k..k + n_phi]);
                    let (hz, w) = (&mut hz[k..k + n_phi], &mut w[k..k + n_phi]);
                    for j in 0..n_phi {
                        let (sp, cp) = (sin[j], cos[j]);
                        hx[j] = rr * (cp * e1[0] + sp * e2[0]) + u * z[0];
                        hy[j] = rr * (cp * e1[1] + sp * e2[1]) + u * z[1];
                        let h2 = rr * (cp * e1[2] + sp * e2[2]) + u * z[2];
                        hz[j] = h2;
                        w[j] = lanes::select_or_zero(h2 > 0.0, wphi);
                    }
                    k += n_phi;
                }
            }
            PairPatch::Hemisphere => {
                let hemi = &hemisphere_nodes(quad.hemisphere).lanes;
                if integral == ErrorIntegral::Eq4 {
                    return hemi;
                }
                k = hemi.len;
                self.hold(k);
                self.hx[..k].copy_from_slice(&hemi.hx[..k]);
                self.hy[..k].copy_from_slice(&hemi.hy[..k]);
                self.hz[..k].copy_from_slice(&hemi.hz[..k]);
                self.w[..k].copy_from_slice(&hemi.w[..k]);
            }
        }
        self.len = k;
        if integral == ErrorIntegral::Eq3 {
            for i in 0..k {
                if self.w[i] != 0.0 {
                    self.w[i] *= eq3_weight(self.hz[i]);
                }
            }
        }
        for i in k..k.next_multiple_of(LANES) {
            self.hx[i] = 0.0;
            self.hy[i] = 0.0;
            self.hz[i] = 1.0;
            self.w[i] = 0.0;
        }
        self
    }

    #[inline(always)]
    fn h(&self, i: usize) -> [&Lane; 3] {
        [lane(&self.hx, i), lane(&self.hy, i), lane(&self.hz, i)]
    }

    /// Lanes from `i` that hold real nodes.
    #[inline(always)]
    fn valid(&self, i: usize) -> usize {
        (self.len - i).min(LANES)
    }
}

/// `∫_{H_z>0} (A·H)_+^a (B·H)_+^b w(H_z) dω` by the quadrature of [`pair_patch`].
pub fn pair_integral(
    a_dir: [f64; 3],
    a: f64,
    b_dir: [f64; 3],
    b: f64,
    integral: ErrorIntegral,
    quad: QuadratureOptions,
) -> f64 {
    pair_integral_on(
        &mut PairNodes::new(quad),
        (a_dir, a),
        (b_dir, b),
        integral,
        quad,
    )
}

/// [`pair_integral`] on a reused node buffer.
#[multiversion(targets("x86_64+avx2"))]
fn pair_integral_on(
    nodes: &mut PairNodes,
    (a_dir, a): ([f64; 3], f64),
    (b_dir, b): ([f64; 3], f64),
    integral: ErrorIntegral,
    quad: QuadratureOptions,
) -> f64 {
    let nodes = nodes.fill((a_dir, a), (b_dir, b), integral, quad);
    let mut s = 0.0;
    for i in (0..nodes.len).step_by(LANES) {
        let h = nodes.h(i);
        let (ca, cb, w) = (dot_lanes(a_dir, h), dot_lanes(b_dir, h), lane(&nodes.w, i));
        let mut v = [0.0; LANES];
        for l in 0..LANES {
            let ok = (ca[l] > 0.0) & (cb[l] > 0.0);
            let (x, y) = (lanes::select(ok, ca[l], 1.0), lanes::select(ok, cb[l], 1.0));
            let f = w[l] * lanes::exp(a * lanes::ln(x) + b * lanes::ln(y));
            v[l] = lanes::select_or_zero(ok, f);
        }
        for &v in &v[..nodes.valid(i)] {
            s += v;
        }
    }
    s
}

/// [`TexelProblem::moments`].
#[multiversion(targets("x86_64+avx2"))]
fn moments_of(prob: &TexelProblem, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments {
    let mut m = Moments {
        a: prob.target_energy(),
        ..Moments::default()
    };
    let mut buffer = PairNodes::new(prob.quad);
    for cj in &prob.comps {
        let nodes = buffer.fill((cj.n, cj.p), (n, p), prob.integral, prob.quad);
        for i in (0..nodes.len).step_by(LANES) {
            let h = nodes.h(i);
            let (c, cj_h, w) = (dot_lanes(n, h), dot_lanes(cj.n, h), lane(&nodes.w, i));
            let (h0, h1) = (dot_lanes(dn[0], h), dot_lanes(dn[1], h));
            let mut t = [[0.0; LANES]; 4];
            for l in 0..LANES {
                let ok = (c[l] > 0.0) & (cj_h[l] > 0.0);
                let (c, cj_h) = (
                    lanes::select(ok, c[l], 1.0),
                    lanes::select(ok, cj_h[l], 1.0),
                );
                let ln_c = lanes::ln(c);
                // T·f̂ in one exp: c_j p exp(p_j ln(N_j·H) + p ln(N·H)).
                let tf = cj.c * p * lanes::exp(cj.p * lanes::ln(cj_h) + p * ln_c);
                let wtf = lanes::select_or_zero(ok, w[l] * tf);
                let k = p / c;
                t[0][l] = wtf;
                t[1][l] = wtf * k * h0[l];
                t[2][l] = wtf * k * h1[l];
                t[3][l] = wtf * (1.0 + p * ln_c);
            }
            for l in 0..nodes.valid(i) {
                m.b += t[0][l];
                m.db[0] += t[1][l];
                m.db[1] += t[2][l];
                m.db[2] += t[3][l];
            }
        }
    }
    if let Some((c, dc_dlnp)) = prob.closed_form_self_term(n, p) {
        m.c = c;
        m.dc = [0.0, 0.0, dc_dlnp];
        return m;
    }
    let nodes = buffer.fill((n, p), (n, p), prob.integral, prob.quad);
    for i in (0..nodes.len).step_by(LANES) {
        let h = nodes.h(i);
        let (c, w) = (dot_lanes(n, h), lane(&nodes.w, i));
        let (h0, h1) = (dot_lanes(dn[0], h), dot_lanes(dn[1], h));
        let mut t = [[0.0; LANES]; 4];
        for l in 0..LANES {
            let ok = c[l] > 0.0;
            let c = lanes::select(ok, c[l], 1.0);
            let ln_c = lanes::ln(c);
            let fh = lanes::select_or_zero(ok, p * lanes::exp(p * ln_c));
            // ∂f̂/∂θ: f̂ p/c (H·∂N/∂θ_i) for the direction, f̂ (1 + p ln c) for ln p.
            let k = fh * p / c;
            let ww = w[l] * 2.0 * fh;
            t[0][l] = w[l] * fh * fh;
            t[1][l] = ww * k * h0[l];
            t[2][l] = ww * k * h1[l];
            t[3][l] = ww * fh * (1.0 + p * ln_c);
        }
        for l in 0..nodes.valid(i) {
            m.c += t[0][l];
            for d in 0..3 {
                m.dc[d] += t[d + 1][l];
            }
        }
    }
    m
}

impl TexelProblem {
    /// Builds the problem for a target mixture and computes `A = ∫ T² w` (`O(K²)` pair
    /// integrals, once).
    ///
    /// # Panics
    /// If `comps` is empty.
    pub fn new(comps: &[Comp], integral: ErrorIntegral, quad: QuadratureOptions) -> Self {
        assert!(!comps.is_empty(), "TexelProblem needs a non-empty target");
        TexelProblem {
            comps: comps.to_vec(),
            integral,
            quad,
            target_energy: OnceLock::new(),
        }
    }

    /// `∫T²` under the spherical-Gaussian approximation (closed form, `K²` terms): a scale for
    /// normalizing, never a reported error.
    pub fn approx_target_energy(&self) -> f64 {
        let tau = std::f64::consts::TAU;
        let mut a = 0.0;
        for (i, ci) in self.comps.iter().enumerate() {
            for (j, cj) in self.comps.iter().enumerate().skip(i) {
                let (li, lj) = (ci.p + 0.5, cj.p + 0.5);
                let r = [
                    li * ci.n[0] + lj * cj.n[0],
                    li * ci.n[1] + lj * cj.n[1],
                    li * ci.n[2] + lj * cj.n[2],
                ];
                let rho = dot(r, r).sqrt().max(1e-12);
                let s = tau * (rho - li - lj).exp() / rho;
                a += if i == j { 1.0 } else { 2.0 } * ci.c * cj.c * s;
            }
        }
        a
    }

    /// The target components.
    pub fn comps(&self) -> &[Comp] {
        &self.comps
    }

    /// The error integral this problem measures.
    pub fn integral(&self) -> ErrorIntegral {
        self.integral
    }

    /// `A = ∫ T² w` (the error of the zero lobe), used to normalize errors.
    pub fn target_energy(&self) -> f64 {
        *self.target_energy.get_or_init(|| {
            let mut a = 0.0;
            let mut nodes = PairNodes::new(self.quad);
            for (i, ci) in self.comps.iter().enumerate() {
                // A component's square in closed form where it applies (as `C`).
                let square = self.closed_form_square(ci.n, ci.p);
                for (j, cj) in self.comps.iter().enumerate().skip(i) {
                    let s = match square {
                        Some(s) if i == j => s,
                        _ => pair_integral_on(
                            &mut nodes,
                            (ci.n, ci.p),
                            (cj.n, cj.p),
                            self.integral,
                            self.quad,
                        ),
                    };
                    a += if i == j { 1.0 } else { 2.0 } * ci.c * cj.c * s;
                }
            }
            a
        })
    }

    /// Value of the target at `h`.
    pub fn target(&self, h: [f64; 3]) -> f64 {
        self.comps
            .iter()
            .map(|c| c.c * clamped_pow(dot(c.n, h), c.p))
            .sum()
    }

    /// `C = ∫ f̂² = p² 2π/(2p + 1)` and `∂C/∂ln p` in closed form, for eq. 4 and a lobe whose
    /// square is negligible at the horizon (the same test as the sharp product patches); `None`
    /// otherwise.
    fn closed_form_self_term(&self, n: [f64; 3], p: f64) -> Option<(f64, f64)> {
        self.closed_form_square(n, p)?;
        let tau = std::f64::consts::TAU;
        let d = 2.0 * p + 1.0;
        Some((tau * p * p / d, tau * p * (2.0 * p * p + 2.0 * p) / (d * d)))
    }

    /// `∫ (N·H)_+^{2p} dω = 2π/(2p + 1)`, for eq. 4 and a lobe whose square is negligible at
    /// the horizon (the same test as the sharp product patches); `None` otherwise.
    fn closed_form_square(&self, n: [f64; 3], p: f64) -> Option<f64> {
        if self.integral != ErrorIntegral::Eq4 || n[2] <= 0.0 {
            return None;
        }
        let lambda = 2.0 * p;
        let to_horizon = 1.0 - (1.0 - n[2] * n[2]).max(0.0).sqrt();
        if lambda * to_horizon <= SHARP_MARGIN {
            return None;
        }
        Some(std::f64::consts::TAU / (2.0 * p + 1.0))
    }

    /// Errors `∫ (T − k p (N·H)^p)² w` of several candidate lobes `(N, p, k)`, integrating the
    /// squared difference directly rather than through `A − 2kB + k²C`, so that each error is
    /// accurate relative to itself even when it is 10⁻⁸ of `∫T²` (where the expansion cancels
    /// to noise). Nodes: an 8×8 lobe patch about every target component and every distinct
    /// candidate normal, combined by the balance heuristic (densities: the squared lobes, which
    /// the integrand needs anyway), plus the hemisphere grid for the horizon. For ranking nearly
    /// exact fits; about 20× the cost of [`TexelProblem::moments`].
    pub fn direct_errors(&self, candidates: &[([f64; 3], f64, f64)]) -> Vec<f64> {
        let inv_tau = 1.0 / std::f64::consts::TAU;
        // Patch axes: every component, and each distinct candidate normal at its sharpest power.
        let mut axes: Vec<([f64; 3], f64)> = self.comps.iter().map(|c| (c.n, c.p)).collect();
        for &(n, p, _) in candidates {
            match axes[self.comps.len()..].iter_mut().find(|(a, _)| *a == n) {
                Some(e) => e.1 = e.1.max(p),
                None => axes.push((n, p)),
            }
        }
        // Nearly coincident lobes (the usual case here): one patch about the first axis, at the
        // sharpest power, covers them all; no hemisphere grid when it is far from the horizon.
        let (z0, p0) = axes[0];
        let p_max = axes.iter().map(|a| a.1).fold(0.0, f64::max);
        let clustered = axes.iter().all(|&(z, p)| {
            let sep = 2.0 * p * p0 / (p + p0).max(1e-300) * (1.0 - dot(z, z0)).max(0.0);
            sep < 0.25 && (p / p0).ln().abs() < 0.7
        });
        if clustered {
            let lambda = 2.0 * p_max + 1.0;
            let to_horizon = 1.0 - (1.0 - z0[2] * z0[2]).max(0.0).sqrt();
            if z0[2] > 0.0 && lambda * to_horizon > SHARP_MARGIN {
                let mut out = vec![0.0; candidates.len()];
                let mut nodes = Vec::new();
                super::quadrature::lobe_patch(z0, lambda, 8, 8, &mut nodes);
                for nd in &nodes {
                    if nd.h[2] <= 0.0 {
                        continue;
                    }
                    let t = self.target(nd.h);
                    let w = nd.w * self.integral.weight(nd.h[2]);
                    for (o, &(n, p, k)) in out.iter_mut().zip(candidates) {
                        let d = t - k * p * clamped_pow(dot(n, nd.h), p);
                        *o += w * d * d;
                    }
                }
                return out;
            }
        }
        let hemi = &hemisphere_nodes(QuadratureOptions::default().hemisphere).nodes;
        let mut out = vec![0.0; candidates.len()];
        let mut lobe_vals = vec![0.0; axes.len()];
        let mut cand_vals = vec![0.0; candidates.len()];
        // Integrand at `h` for patch `own` (an axis index, or None for the hemisphere grid).
        let mut visit = |h: [f64; 3], w: f64, own: Option<usize>, out: &mut [f64]| {
            if h[2] <= 0.0 {
                return;
            }
            let taper = horizon_taper(h[2]);
            let mut t = 0.0;
            for (j, c) in self.comps.iter().enumerate() {
                let v = clamped_pow(dot(c.n, h), c.p);
                t += c.c * v;
                lobe_vals[j] = v;
            }
            for (m, &(n, p, k)) in candidates.iter().enumerate() {
                cand_vals[m] = k * p * clamped_pow(dot(n, h), p);
            }
            for (j, &(n, p)) in axes.iter().enumerate().skip(self.comps.len()) {
                lobe_vals[j] = clamped_pow(dot(n, h), p);
            }
            let q =
                |j: usize| (2.0 * axes[j].1 + 1.0) * inv_tau * lobe_vals[j] * lobe_vals[j] * taper;
            let q_hemi = inv_tau * (1.0 - taper + 1e-6);
            let total: f64 = (0..axes.len()).map(q).sum::<f64>() + q_hemi;
            let own_q = match own {
                Some(j) => q(j),
                None => q_hemi,
            };
            if own_q <= 0.0 {
                return;
            }
            let ww = w * own_q / total * self.integral.weight(h[2]);
            for (o, f) in out.iter_mut().zip(&cand_vals) {
                *o += ww * (t - f) * (t - f);
            }
        };
        let mut nodes = Vec::new();
        for (j, &(z, p)) in axes.iter().enumerate() {
            nodes.clear();
            super::quadrature::lobe_patch(z, 2.0 * p + 1.0, 8, 8, &mut nodes);
            for nd in &nodes {
                visit(nd.h, nd.w, Some(j), &mut out);
            }
        }
        for nd in hemi {
            visit(nd.h, nd.w, None, &mut out);
        }
        out
    }

    /// `A`, `B`, `C` and the gradients of `B`, `C` for the unit-k lobe `f̂ = p (N·H)^p` with
    /// normal `n` and power `p`; `dn[i]` is `∂N/∂θ_i` for the two direction parameters
    /// (θ_2 = ln p).
    pub fn moments(&self, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments {
        moments_of(self, n, p, dn)
    }
}

/// The Blinn-Phong error function ([`crate::model::BlinnPhong`]).
impl super::TexelError for TexelProblem {
    fn comps(&self) -> &[Comp] {
        TexelProblem::comps(self)
    }

    fn integral(&self) -> ErrorIntegral {
        TexelProblem::integral(self)
    }

    fn target(&self, h: [f64; 3]) -> f64 {
        TexelProblem::target(self, h)
    }

    fn target_energy(&self) -> f64 {
        TexelProblem::target_energy(self)
    }

    fn approx_target_energy(&self) -> f64 {
        TexelProblem::approx_target_energy(self)
    }

    fn moments(&self, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments {
        TexelProblem::moments(self, n, p, dn)
    }

    fn approx_moments(&self, a: f64, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments {
        super::spherical_gaussian::sg_moments(&self.comps, a, n, p, dn)
    }

    fn direct_errors(&self, candidates: &[([f64; 3], f64, f64)]) -> Vec<f64> {
        TexelProblem::direct_errors(self, candidates)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lobe::normalize;

    /// Brute-force `∫_{H_z>0} (T − f)² w dω` on a very fine grid in (θ, φ) around +Z, refined
    /// near each lobe: slow and simple.
    pub(crate) fn brute_force(
        comps: &[Comp],
        n: [f64; 3],
        k: f64,
        p: f64,
        integral: ErrorIntegral,
    ) -> f64 {
        // Adaptive: midpoint rule in (cos θ, φ) about each lobe axis with a partition of unity
        // by nearest axis would be complex; use a global grid fine enough for p ≤ 2000.
        let nt = 1500;
        let np = 3000;
        let mut sum = 0.0;
        for i in 0..nt {
            let z = (i as f64 + 0.5) / nt as f64;
            let r = (1.0 - z * z).sqrt();
            for j in 0..np {
                let phi = (j as f64 + 0.5) * std::f64::consts::TAU / np as f64;
                let h = [r * phi.cos(), r * phi.sin(), z];
                let t: f64 = comps
                    .iter()
                    .map(|c| c.c * clamped_pow(dot(c.n, h), c.p))
                    .sum();
                let f = k * p * clamped_pow(dot(n, h), p);
                sum += (t - f) * (t - f) * integral.weight(z);
            }
        }
        sum * std::f64::consts::TAU / (nt * np) as f64
    }

    fn comp(n: [f64; 3], p: f64) -> Comp {
        Comp {
            n: normalize(n),
            p,
            c: p,
        }
    }

    #[test]
    fn quadrature_matches_brute_force() {
        let cases: Vec<(Vec<Comp>, [f64; 3], f64)> = vec![
            (
                vec![comp([0.0, 0.0, 1.0], 50.0)],
                normalize([0.05, 0.0, 1.0]),
                40.0,
            ),
            (
                vec![comp([0.3, 0.0, 1.0], 200.0), comp([-0.3, 0.0, 1.0], 200.0)],
                [0.0, 0.0, 1.0],
                20.0,
            ),
            (
                vec![comp([0.5, 0.2, 1.0], 2.0), comp([-0.1, 0.0, 1.0], 30.0)],
                normalize([0.2, 0.1, 1.0]),
                3.0,
            ),
            (
                vec![comp([0.9, 0.0, 0.45], 8.0)],
                normalize([0.8, 0.0, 0.5]),
                6.0,
            ),
        ];
        for integral in [ErrorIntegral::Eq4, ErrorIntegral::Eq3] {
            for (comps, n, p) in &cases {
                let prob = TexelProblem::new(comps, integral, QuadratureOptions::default());
                let m = prob.moments(*n, *p, [[0.0; 3]; 2]);
                let q = m.error(1.0);
                let b = brute_force(comps, *n, 1.0, *p, integral);
                let a = prob.target_energy();
                eprintln!(
                    "{integral:?} rel err {:.2e}, err/A {:.2e} (E/A {:.3})",
                    q / b - 1.0,
                    (q - b) / a,
                    q / a
                );
                // The brute-force grid itself is good to about 10⁻⁴ relative.
                assert!(
                    (q / b - 1.0).abs() < 1e-3 && ((q - b) / a).abs() < 5e-5,
                    "{integral:?} comps {comps:?} lobe {n:?} {p}: quadrature {q} vs brute {b}"
                );
            }
        }
    }

    #[test]
    fn default_quadrature_agrees_with_a_dense_one() {
        // Pseudo-random sharp and broad configurations: the default node counts agree with
        // 16×16 / 48×64 nodes to better than 10⁻⁵ of A.
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let dense = QuadratureOptions {
            lobe: (16, 16),
            hemisphere: (48, 64),
        };
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let k = 1 + (rnd() * 4.0) as usize;
            let comps: Vec<Comp> = (0..k)
                .map(|_| comp([rnd() - 0.5, rnd() - 0.5, 1.0], (10.0f64).powf(rnd() * 4.0)))
                .collect();
            let n = normalize([rnd() - 0.5, rnd() - 0.5, 1.0]);
            let p = (10.0f64).powf(rnd() * 4.0);
            let a = TexelProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
            let b = TexelProblem::new(&comps, ErrorIntegral::Eq4, dense);
            let ea = a.moments(n, p, [[0.0; 3]; 2]).error(1.0);
            let eb = b.moments(n, p, [[0.0; 3]; 2]).error(1.0);
            // Lobes with p ≈ 1 are clamped at N·H = 0 with a kink that the hemisphere grid
            // resolves to about 10⁻⁴; everything sharper to 10⁻⁵.
            let broad = comps.iter().any(|c| c.p < 2.0) || p < 2.0;
            let d = (ea - eb).abs() / b.target_energy() / if broad { 10.0 } else { 1.0 };
            if d > 1e-5 {
                let lam: Vec<String> = comps
                    .iter()
                    .map(|c| {
                        let r = [
                            c.p * c.n[0] + p * n[0],
                            c.p * c.n[1] + p * n[1],
                            c.p * c.n[2] + p * n[2],
                        ];
                        format!("{:.0}/{:.2}", dot(r, r).sqrt(), (dot(c.n, n)).acos())
                    })
                    .collect();
                eprintln!(
                    "Δ {d:.2e}: lambda/sep {lam:?} ps {:?} p {p:.1}",
                    comps.iter().map(|c| c.p as i64).collect::<Vec<_>>()
                );
            }
            worst = worst.max(d);
        }
        assert!(worst < 1e-5, "worst |Δe|/A = {worst:.2e}");
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let comps = vec![comp([0.3, 0.0, 1.0], 60.0), comp([-0.2, 0.1, 1.0], 90.0)];
        let prob = TexelProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
        crate::error::checks::gradient_matches_finite_differences(&prob);
    }
}
