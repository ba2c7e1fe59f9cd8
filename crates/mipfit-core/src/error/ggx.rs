//! The error of one GGX lobe against the target of one coarse texel, with its gradient: eq. 4
//! (over half vectors) or eq. 3 through the exact `w(H_z)` weight, for [`crate::model::Ggx`].
//!
//! Based on: SPEC §7 (`e4_ggx = ∫_{H_z>0} (T − D(·; N, α))² dω`, eq. 3 with the same `w(H_z)`
//! as [`super::light_view`]); Walter et al. 2007 eq. 33 and 35 (the NDF and the inverse CDF of
//! `D (N·H)`, used here as a quadrature map); the balance heuristic of multiple importance
//! sampling (Veach & Guibas 1995) with deterministic nodes, as [`super::quadrature`].
//!
//! The target is `T(H) = Σ_j c_j g(N_j·H; p_j)` with the GGX kernel `g = D/D(1)`, the
//! candidate `f = k D(H; N, α)`, `α = sqrt(2/(p + 2))`. No closed form exists for the integral
//! of a product of two GGX lobes about different axes, so every term is a quadrature of the
//! integrand itself on the **union of patches**:
//!
//! - one *GGX patch* about every target component and one about the candidate: with `s` the
//!   GGX sampling variable of the patch's own lobe, `tan²θ = α² s/(1 − s)` (the inverse CDF of
//!   `D (N·H)`), and `s = v (2 − v)` (which removes the `1/cos` of that density at the patch's
//!   equator), Gauss–Legendre in `v` and the midpoint rule in azimuth. For the patch's own lobe
//!   the mapped integrand is a low polynomial in `s`, whatever `α` is, and GGX's long tails
//!   reach the patch's equator `N·H = 0`, where the patch's domain (and the NDF) ends;
//! - the hemisphere grid (Gauss–Legendre in `H_z`, midpoint in azimuth) for the band above the
//!   horizon, where the GGX patches are tapered to zero by [`horizon_taper`].
//!
//! A node of patch `i` is weighted by `q_i² / Σ_m q_m²` (the power heuristic of Veach &
//! Guibas), `q` the patches' densities (`D (N·H) τ(H_z)`, and `(1 − τ + 10⁻⁶)/2π` for the
//! grid), so that every region is counted once. (The balance heuristic `q_i / Σ q_m` was
//! tried first: GGX's polynomial tails leave a patch a share `~10⁻³` at the peak of a lobe
//! several widths away, which its sparse nodes there resolve badly — `10⁻³ ∫T²` errors for two
//! separated sharp lobes; the squares push that share to `~10⁻⁶`.) The nodes of the target's patches, their weights and `T` there are
//! computed once per texel; per evaluation only the candidate's patch is new (and the shares
//! of the stored nodes, which the candidate's density lowers).
//!
//! Because the candidate's own patch takes part, `A`, `B` and `C` are all sums over the same
//! nodes: the error `A − 2kB + k²C` is the quadrature of `(T − f)²` itself, accurate relative
//! to itself even for nearly exact fits (no cancellation), and [`TexelError::direct_errors`]
//! is the same sum. Node counts: 16 × 12 per patch and a grid of 12 × 32 on the horizon band
//! and 6 × 16 above it; a component within `0.3 α` of a stronger one of about its width
//! (factor 1.4) shares that one's patch. The travel phase (`approx_*`) integrates `A` and `B`
//! on 4 × 6 target patches and a 4 × 16 + 2 × 8 grid, without a candidate patch, and takes
//! `C = ∫ D² dω` in closed form. Accuracy: see the tests (against a dense brute-force
//! quadrature, `|Δe| ≲ 3·10⁻⁴ ∫T²`).
//!
//! Known limitations: a broad lobe (`α ≳ 0.5`) tilted away from the axis of other lobes jumps
//! to zero at its equator `N_j·H = 0` inside their patches, a discontinuity only its own patch
//! resolves exactly; sharp lobes inside the horizon band are integrated by the grid there.
//!
//! The gradient returned is the quadrature of the exact gradient of the integrand at the
//! current nodes (the shares held fixed); it agrees with the derivative of the evaluated error
//! to the accuracy of the quadrature.
//!
//! The node loops run four nodes at a time, sums in node order (`crate::lanes`).

use super::light_view::eq3_weight;
use super::quadrature::{frame, gauss_legendre_01, horizon_taper, HORIZON_BAND};
use super::{ErrorIntegral, Moments, QuadratureOptions, TexelError};
use crate::lanes::{dot_lanes, lane, select, zero_unless_above_zero, Lane, LANES};
use crate::lobe::dot;
use crate::model::ggx::{denom, kernel_a2};
use crate::model::LobeModel;
use crate::target::Comp;
use multiversion::multiversion;
use std::cell::Cell;
use std::f64::consts::{PI, TAU};
use std::sync::OnceLock;

/// GGX-patch nodes `(v, φ)` of the accurate quadrature.
const PATCH: (usize, usize) = (16, 12);
/// Hemisphere grid of the accurate quadrature: `H_z` nodes on the horizon band (half as many
/// above it) × azimuths above the band (twice as many on it).
const HEMI: (usize, usize) = (12, 16);
/// Patch and grid of the accurate quadrature for *simple* targets: every component has
/// `α ≤ SIMPLE_MAX_ALPHA` (within a factor 2 of each other) and `N_z ≥ SIMPLE_MIN_NZ`, and all
/// are within
/// `SIMPLE_SEPARATION · α_max` of each other (most texels of fine levels).
const PATCH_SIMPLE: (usize, usize) = (12, 10);
const HEMI_SIMPLE: (usize, usize) = (6, 12);
const SIMPLE_MAX_ALPHA: f64 = 0.35;
const SIMPLE_MIN_NZ: f64 = 0.8;
const SIMPLE_SEPARATION: f64 = 2.0;
/// GGX-patch nodes of the travel-phase quadrature.
const PATCH_COARSE: (usize, usize) = (4, 6);
/// Hemisphere grid of the travel-phase quadrature.
const HEMI_COARSE: (usize, usize) = (4, 8);
/// A component shares the patch of a stronger one whose `α` is within this factor of its own…
const PATCH_SHARE_WIDTH: f64 = 1.4;
/// …and whose axis is closer than this fraction of the smaller `α` (in radians).
const PATCH_SHARE_ANGLE: f64 = 0.3;
/// Weight of the hemisphere grid's density away from the horizon band.
const HEMI_FLOOR: f64 = 1e-6;
/// [`GgxProblem::axis_of`] of a component without a patch of its own.
const NO_AXIS: u32 = u32::MAX;
/// Stored nodes whose share is below this are dropped: adding the candidate's patch only
/// lowers a share, so they can never carry more than this fraction of the integrand there.
const MIN_SHARE: f64 = 1e-9;

/// Quadrature nodes in structure-of-arrays form, padded to a multiple of [`LANES`] with
/// zero-weight nodes at `+Z` (which the sums never visit: they stop at `len`).
#[derive(Clone, Debug, Default)]
struct Nodes {
    /// Number of real nodes.
    len: usize,
    hx: Vec<f64>,
    hy: Vec<f64>,
    hz: Vec<f64>,
    /// [`horizon_taper`] at `H_z`.
    taper: Vec<f64>,
    /// The quadrature weight (per solid angle).
    w: Vec<f64>,
    /// The eq. 3 weight `w(H_z)` (1 for eq. 4).
    w3: Vec<f64>,
}

impl Nodes {
    fn with_capacity(n: usize) -> Self {
        let v = || Vec::with_capacity(n + LANES);
        Nodes {
            len: 0,
            hx: v(),
            hy: v(),
            hz: v(),
            taper: v(),
            w: v(),
            w3: v(),
        }
    }

    /// A node whose taper [`Nodes::taper_pushed`] sets later (in
    /// [`GgxProblem::finish_patch`]).
    #[inline(always)]
    fn push(&mut self, h: [f64; 3], w: f64, w3: f64) {
        self.hx.push(h[0]);
        self.hy.push(h[1]);
        self.hz.push(h[2]);
        self.w.push(w);
        self.w3.push(w3);
        self.len += 1;
    }

    /// The tapers of the nodes that [`Nodes::push`] left without one, from their `H_z`, in one
    /// pass that vectorizes (the taper divides by the band's width).
    #[inline(always)]
    fn taper_pushed(&mut self) {
        let done = self.taper.len();
        self.taper
            .extend(self.hz[done..].iter().map(|&z| horizon_taper(z)));
    }

    /// [`Nodes::push`] with the taper already known (do not mix the two in one set).
    #[inline(always)]
    fn push_tapered(&mut self, h: [f64; 3], taper: f64, w: f64, w3: f64) {
        self.hx.push(h[0]);
        self.hy.push(h[1]);
        self.hz.push(h[2]);
        self.taper.push(taper);
        self.w.push(w);
        self.w3.push(w3);
        self.len += 1;
    }

    /// Empties the nodes, keeping their buffers.
    fn clear(&mut self) {
        self.len = 0;
        for v in [
            &mut self.hx,
            &mut self.hy,
            &mut self.hz,
            &mut self.taper,
            &mut self.w,
            &mut self.w3,
        ] {
            v.clear();
        }
    }

    /// Pads to a multiple of [`LANES`].
    fn pad(&mut self) {
        while !self.hx.len().is_multiple_of(LANES) {
            self.hx.push(0.0);
            self.hy.push(0.0);
            self.hz.push(1.0);
            self.taper.push(1.0);
            self.w.push(0.0);
            self.w3.push(1.0);
        }
    }

    /// The lanes from node `i` (a multiple of [`LANES`]).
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

/// The target's nodes at one resolution, with `A = ∫ T² w` on them alone.
#[derive(Clone, Debug)]
struct NodeSet {
    nodes: Nodes,
    /// `w · q_own² · w3(H_z)`: the quadrature weight times the square of the node's own patch's
    /// density, the eq. 3 weight folded in.
    wq: Vec<f64>,
    /// `Σ q²` of the target's patches and the grid.
    qsum: Vec<f64>,
    /// `T` at the node.
    t: Vec<f64>,
    /// `wq / qsum`: the node's weight with the target's patches alone.
    w_alone: Vec<f64>,
    a: f64,
    patch: (usize, usize),
}

/// The GGX error function of one texel ([`crate::model::Ggx`]; module doc).
#[derive(Clone, Debug)]
pub struct GgxProblem {
    comps: Vec<Comp>,
    /// `α_j²` and `1/(π α_j²)` of every component.
    a2: Vec<(f64, f64)>,
    /// The target's patches: axis, `α²`, `1/(π α²)` (one per component, except components
    /// that an earlier, stronger one's patch already fits: [`PATCH_SHARE_ANGLE`]).
    axes: Vec<([f64; 3], f64, f64)>,
    /// Per component, the index of the patch in `axes` it is the axis of ([`NO_AXIS`] if it
    /// shares another's): a patch's density is its component's kernel, computed once per node
    /// for both `T` and `Σ q²` ([`GgxProblem::target_and_density`]).
    axis_of: Vec<u32>,
    integral: ErrorIntegral,
    fine: OnceLock<NodeSet>,
    coarse: OnceLock<NodeSet>,
    patch: (usize, usize),
    hemi: (usize, usize),
}

/// Visits the nodes `(H, weight per solid angle, H·z)` of the GGX patch about the unit axis
/// `z` for `α² = a2`, with `n = (n_v, n_φ)` (module doc). Weights integrate `∫ F dω` over the
/// hemisphere `z·H > 0`: `w = 2π α² w_v / (n_φ (1 − β s)^{3/2})`.
#[inline(always)]
fn for_patch_nodes(z: [f64; 3], a2: f64, n: (usize, usize), mut visit: impl FnMut([f64; 3], f64)) {
    let (e1, e2) = frame(z);
    let beta = 1.0 - a2;
    let trig = azimuths(n.1);
    let wphi = TAU * a2 / n.1 as f64;
    for &(v, wv) in gauss_legendre_01(n.0) {
        let s = v * (2.0 - v);
        let d = 1.0 - beta * s;
        let sd = d.sqrt();
        let x = (1.0 - v) / sd;
        let r = (1.0 - x * x).max(0.0).sqrt();
        let w = wphi * wv / (d * sd);
        for &(sp, cp) in trig {
            let h = [
                r * (cp * e1[0] + sp * e2[0]) + x * z[0],
                r * (cp * e1[1] + sp * e2[1]) + x * z[1],
                r * (cp * e1[2] + sp * e2[2]) + x * z[2],
            ];
            visit(h, w);
        }
    }
}

/// `(sin φ_k, cos φ_k)` at the midpoints of `n` equal azimuth steps (cached for n ≤ 64).
fn azimuths(n: usize) -> &'static [(f64, f64)] {
    static T: OnceLock<Vec<Vec<(f64, f64)>>> = OnceLock::new();
    let t = T.get_or_init(|| {
        (0..=64)
            .map(|n| {
                (0..n)
                    .map(|k| ((k as f64 + 0.5) * TAU / n as f64).sin_cos())
                    .collect()
            })
            .collect()
    });
    &t[n.min(64)]
}

/// The candidate lobe at one node: `D`, its density `D x τ` as a patch, `∂D/∂x`, `∂D/∂ln p`.
struct Cand {
    n: [f64; 3],
    a2: f64,
    /// `α²/π`, `4 β`, `−p/(p + 2)`.
    a2_pi: f64,
    dx_k: f64,
    dlnp_k: f64,
}

impl Cand {
    fn new(n: [f64; 3], p: f64) -> Self {
        let a2 = 2.0 / (p + 2.0);
        Cand {
            n,
            a2,
            a2_pi: a2 / PI,
            dx_k: 4.0 * (1.0 - a2),
            dlnp_k: -p / (p + 2.0),
        }
    }
}

impl GgxProblem {
    /// The problem for a target mixture (the quadrature nodes are built on first use).
    /// `quad` is accepted for the [`crate::model::LobeModel::problem`] signature; GGX uses its
    /// own node counts (module doc).
    ///
    /// # Panics
    /// If `comps` is empty.
    pub fn new(comps: &[Comp], integral: ErrorIntegral, _quad: QuadratureOptions) -> Self {
        // Sharp components near the pole, close together (in units of their widths): their
        // squares and their tails at the horizon are smooth on fewer nodes.
        let alpha = |c: &Comp| (2.0 / (c.p + 2.0)).sqrt();
        let a_max = comps.iter().map(alpha).fold(0.0, f64::max);
        let a_min = comps.iter().map(alpha).fold(f64::INFINITY, f64::min);
        let simple = a_max <= SIMPLE_MAX_ALPHA
            && a_min >= 0.5 * a_max
            && comps.iter().all(|c| c.n[2] >= SIMPLE_MIN_NZ)
            && comps.iter().all(|c| {
                comps.iter().all(|d| {
                    let w = SIMPLE_SEPARATION * a_max;
                    1.0 - dot(c.n, d.n) <= 0.5 * w * w
                })
            });
        if simple {
            Self::with_nodes(comps, integral, PATCH_SIMPLE, HEMI_SIMPLE)
        } else {
            Self::with_nodes(comps, integral, PATCH, HEMI)
        }
    }

    /// [`GgxProblem::new`] with other node counts for the accurate quadrature: `patch` =
    /// `(n_v, n_φ)` per GGX patch, `hemi` = the grid's `H_z` nodes on the horizon band and its
    /// azimuths above it (defaults `(16, 16)`, `(12, 24)`); for dense reference integrals.
    ///
    /// # Panics
    /// If `comps` is empty, or a count is outside `1..=64`.
    pub fn with_nodes(
        comps: &[Comp],
        integral: ErrorIntegral,
        patch: (usize, usize),
        hemi: (usize, usize),
    ) -> Self {
        assert!(!comps.is_empty(), "GgxProblem needs a non-empty target");
        assert!(
            patch.1 <= 64 && hemi.1 <= 32,
            "GgxProblem: too many azimuths"
        );
        // Patches, strongest component first; a component within a fraction of the width of an
        // existing patch of about its width gets none (its integrand is smooth on that one).
        let mut order: Vec<usize> = (0..comps.len()).collect();
        let energy = |c: &Comp| crate::model::Ggx::energy(c.c, c.p);
        order.sort_by(|&a, &b| {
            energy(&comps[b])
                .total_cmp(&energy(&comps[a]))
                .then(a.cmp(&b))
        });
        let mut axes: Vec<([f64; 3], f64, f64)> = Vec::new();
        let mut axis_of = vec![NO_AXIS; comps.len()];
        for &j in &order {
            let c = &comps[j];
            let a2 = 2.0 / (c.p + 2.0);
            let covered = axes.iter().any(|&(n, b2, _)| {
                let ratio = (a2 / b2).sqrt();
                let width = PATCH_SHARE_ANGLE * a2.min(b2).sqrt();
                (1.0 / PATCH_SHARE_WIDTH..PATCH_SHARE_WIDTH).contains(&ratio)
                    && 1.0 - dot(n, c.n) < 0.5 * width * width
            });
            if !covered {
                axis_of[j] = axes.len() as u32;
                axes.push((c.n, a2, 1.0 / (PI * a2)));
            }
        }
        GgxProblem {
            axes,
            axis_of,
            comps: comps.to_vec(),
            a2: comps
                .iter()
                .map(|c| {
                    let a2 = 2.0 / (c.p + 2.0);
                    (a2, 1.0 / (PI * a2))
                })
                .collect(),
            integral,
            fine: OnceLock::new(),
            coarse: OnceLock::new(),
            patch,
            hemi,
        }
    }

    #[inline]
    fn weight(&self, hz: f64) -> f64 {
        match self.integral {
            ErrorIntegral::Eq4 => 1.0,
            ErrorIntegral::Eq3 => eq3_weight(hz),
        }
    }

    /// `(T, Σ_j (q_j τ)² + q_grid²)` in every lane (directions above the horizon).
    /// `kernels` (one lane per patch) is scratch: every patch's axis is a component's, so its
    /// kernel is kept from `T`'s sum rather than computed again (same values, same sums).
    #[inline(always)]
    fn target_and_density(
        &self,
        h: [&Lane; 3],
        taper: &Lane,
        kernels: &mut [Lane],
    ) -> (Lane, Lane) {
        let mut t = [0.0; LANES];
        let mut q = [0.0; LANES];
        for ((c, &(a2, _)), &slot) in self.comps.iter().zip(&self.a2).zip(&self.axis_of) {
            let x = dot_lanes(c.n, h);
            let mut g = [0.0; LANES];
            for l in 0..LANES {
                g[l] = kernel_a2(x[l], a2);
                t[l] += c.c * g[l];
            }
            if slot != NO_AXIS {
                kernels[slot as usize] = g;
            }
        }
        for (g, &(_, _, inv)) in kernels.iter().zip(&self.axes) {
            for l in 0..LANES {
                let qj = g[l] * inv * taper[l];
                q[l] += qj * qj;
            }
        }
        for l in 0..LANES {
            let qh = (1.0 - taper[l] + HEMI_FLOOR) / TAU;
            q[l] += qh * qh;
        }
        (t, q)
    }

    /// Pads `own.nodes` and sets `T` and `Σ q²` at each node.
    #[inline(always)]
    fn finish_patch(&self, own: &mut Patch) {
        let Patch {
            nodes,
            t,
            qsum,
            kernels,
        } = own;
        nodes.taper_pushed();
        nodes.pad();
        t.clear();
        qsum.clear();
        kernels.clear();
        kernels.resize(self.axes.len(), [0.0; LANES]);
        for i in (0..nodes.hx.len()).step_by(LANES) {
            let (tl, ql) = self.target_and_density(nodes.h(i), lane(&nodes.taper, i), kernels);
            t.extend_from_slice(&tl);
            qsum.extend_from_slice(&ql);
        }
    }

    fn fine(&self) -> &NodeSet {
        self.fine
            .get_or_init(|| node_set(self, self.patch, self.hemi))
    }

    fn coarse(&self) -> &NodeSet {
        self.coarse
            .get_or_init(|| node_set(self, PATCH_COARSE, HEMI_COARSE))
    }

    /// The isotropic candidate's own patch at `set`'s resolution, written into `own`.
    #[inline(always)]
    fn candidate_patch(&self, set: &NodeSet, cand: &Cand, own: &mut Patch) {
        let nodes = &mut own.nodes;
        nodes.clear();
        for_patch_nodes(cand.n, cand.a2, set.patch, |h, w| {
            if h[2] > 0.0 {
                nodes.push(h, w, self.weight(h[2]));
            }
        });
        self.finish_patch(own);
    }
}

thread_local! {
    /// The buffers of a candidate's own patch, reused by every moments and error call of this
    /// thread (a fit makes thousands per texel). Taken out and put back rather than borrowed
    /// in a closure, which would not be compiled with the caller's AVX2 ([`LaneLobe`]).
    static OWN_PATCH: Cell<Patch> = Cell::new(Patch::default());
}

/// A candidate's own patch: its nodes (weights with the eq. 3 weight apart), `T` and the
/// target's `Σ q²` there.
#[derive(Default)]
struct Patch {
    nodes: Nodes,
    t: Vec<f64>,
    qsum: Vec<f64>,
    /// Scratch of [`GgxProblem::target_and_density`].
    kernels: Vec<Lane>,
}

/// The target's nodes of one resolution: every target patch and the grid, each node weighted
/// by its own density's share (power heuristic), nodes with a share below [`MIN_SHARE`]
/// dropped.
#[multiversion(targets("x86_64+avx2"))]
fn node_set(prob: &GgxProblem, patch: (usize, usize), hemi: (usize, usize)) -> NodeSet {
    let capacity = prob.axes.len() * patch.0 * patch.1 + 3 * hemi.0 * hemi.1;
    let mut raw = Nodes::with_capacity(capacity);
    // Whose node: target patch `j` (an index of `axes`), or the grid ([`NO_AXIS`]).
    let mut own: Vec<u32> = Vec::with_capacity(capacity + LANES);
    for (j, &(n, a2, _)) in prob.axes.iter().enumerate() {
        for_patch_nodes(n, a2, patch, |h, w| {
            if h[2] > 0.0 {
                raw.push(h, w, prob.weight(h[2]));
                own.push(j as u32);
            }
        });
    }
    // The grid: Gauss–Legendre on the horizon band `[0, HORIZON_BAND]` (where it takes
    // over from the tapered patches) with twice the azimuths, and on the rest of `H_z`.
    for (lo, hi, n_z, n_phi) in [
        (0.0, HORIZON_BAND, hemi.0, 2 * hemi.1),
        (HORIZON_BAND, 1.0, hemi.0 / 2, hemi.1),
    ] {
        let dphi = TAU / n_phi as f64;
        for &(u, wu) in gauss_legendre_01(n_z) {
            let hz = lo + (hi - lo) * u;
            let r = (1.0 - hz * hz).max(0.0).sqrt();
            for &(sp, cp) in azimuths(n_phi) {
                let h = [r * cp, r * sp, hz];
                if h[2] > 0.0 {
                    raw.push(h, (hi - lo) * wu * dphi, prob.weight(hz));
                    own.push(NO_AXIS);
                }
            }
        }
    }
    raw.taper_pushed();
    raw.pad();
    own.resize(raw.hx.len(), NO_AXIS);
    let padded = raw.hx.len();
    let mut set = NodeSet {
        nodes: Nodes::with_capacity(raw.len),
        wq: Vec::with_capacity(raw.len + LANES),
        qsum: Vec::with_capacity(raw.len + LANES),
        t: Vec::with_capacity(raw.len + LANES),
        w_alone: Vec::with_capacity(raw.len + LANES),
        a: 0.0,
        patch,
    };
    // `T` and `Σ q²` at every node ([`GgxProblem::target_and_density`]), then the node's own
    // density squared, `q_own²` (its patch's kernel, kept from that sum, or the grid's), and
    // `w q_own² w3` alone and over `Σ q²`, in lanes; then the nodes whose share is not
    // negligible are kept.
    let (mut t, mut qsum) = (vec![0.0; padded], vec![0.0; padded]);
    let (mut q_own, mut wq, mut w_alone) =
        (vec![0.0; padded], vec![0.0; padded], vec![0.0; padded]);
    let mut kernels = vec![[0.0; LANES]; prob.axes.len()];
    for i in (0..padded).step_by(LANES) {
        let h = raw.h(i);
        let (taper, w, w3) = (lane(&raw.taper, i), lane(&raw.w, i), lane(&raw.w3, i));
        let (tl, qs) = prob.target_and_density(h, taper, &mut kernels);
        let (mut g, mut inv) = ([0.0; LANES], [1.0; LANES]);
        let mut in_patch = [false; LANES];
        for l in 0..LANES {
            let j = own[i + l] as usize;
            if let (Some(k), Some(&(_, _, b_inv))) = (kernels.get(j), prob.axes.get(j)) {
                (g[l], inv[l], in_patch[l]) = (k[l], b_inv, true);
            }
        }
        for l in 0..LANES {
            let q_patch = g[l] * inv[l] * taper[l];
            let q_grid = (1.0 - taper[l] + HEMI_FLOOR) / TAU;
            let q = select(in_patch[l], q_patch, q_grid);
            t[i + l] = tl[l];
            qsum[i + l] = qs[l];
            q_own[i + l] = q * q;
            wq[i + l] = w[l] * q_own[i + l] * w3[l];
            w_alone[i + l] = wq[i + l] / qs[l];
        }
    }
    for i in 0..raw.len {
        if q_own[i] <= MIN_SHARE * qsum[i] {
            continue;
        }
        let h = [raw.hx[i], raw.hy[i], raw.hz[i]];
        set.nodes.push_tapered(h, raw.taper[i], raw.w[i], raw.w3[i]);
        set.wq.push(wq[i]);
        set.qsum.push(qsum[i]);
        set.t.push(t[i]);
        set.w_alone.push(w_alone[i]);
    }
    set.nodes.pad();
    while set.wq.len() < set.nodes.hx.len() {
        set.wq.push(0.0);
        set.qsum.push(1.0);
        set.t.push(0.0);
        set.w_alone.push(0.0);
    }
    let n = set.nodes.len;
    set.a = (0..n)
        .map(|i| set.wq[i] / set.qsum[i] * set.t[i] * set.t[i])
        .sum();
    set
}

/// A candidate lobe in [`for_joined_lanes`]: `[D, D τ, …]` in every lane (the rest is the
/// model's own). A trait, not a closure: closures do not inherit the AVX2 of the function
/// [`multiversion`] compiles them in, and these must be inlined there.
trait LaneLobe {
    fn at(&self, h: [&Lane; 3], taper: &Lane) -> [Lane; 4];
}

impl LaneLobe for Cand {
    /// `[D, D τ, ∂D/∂x, ∂D/∂ln p]` in every lane, zero where `N·H ≤ 0`.
    #[inline(always)]
    fn at(&self, h: [&Lane; 3], taper: &Lane) -> [Lane; 4] {
        let x = dot_lanes(self.n, h);
        let mut out = [[0.0; LANES]; 4];
        for l in 0..LANES {
            let x = x[l];
            let a2 = self.a2;
            let q = denom(x, a2);
            let iq = 1.0 / q;
            let d = self.a2_pi * iq * iq;
            // ∂D/∂x = 4 α² β x / (π Q³); ∂D/∂α = 2α (Q − 2α² x²)/(π Q³), dα/d ln p = −α p/(2(p+2)).
            let dx = self.dx_k * x * d * iq;
            let dlnp = self.dlnp_k * (q - 2.0 * a2 * x * x) * d * iq;
            // Q > 0 for every |x| ≤ 1, so the values are finite before the select.
            let keep = |v: f64| zero_unless_above_zero(x, v);
            out[0][l] = keep(d);
            out[1][l] = keep(d * taper[l]);
            out[2][l] = keep(dx);
            out[3][l] = keep(dlnp);
        }
        out
    }
}

/// What [`for_joined_lanes`] sums (a trait for the reason [`LaneLobe`] is one).
trait LaneSum {
    /// `(valid lanes, weight, H, T, candidate values)`.
    fn add(&mut self, valid: usize, w: &Lane, h: [&Lane; 3], t: &Lane, cv: &[Lane; 4]);
}

/// `Σ w (T − k D)²`: the error itself.
struct SquaredError {
    k: f64,
    e: f64,
}

impl LaneSum for SquaredError {
    #[inline(always)]
    fn add(&mut self, valid: usize, w: &Lane, _: [&Lane; 3], t: &Lane, cv: &[Lane; 4]) {
        let mut term = [0.0; LANES];
        for l in 0..LANES {
            let r = t[l] - self.k * cv[0][l];
            term[l] = w[l] * r * r;
        }
        for &v in &term[..valid] {
            self.e += v;
        }
    }
}

/// The moments of an isotropic candidate, `dn` its normal's derivatives; with `GRADIENT`
/// false, `A`, `B` and `C` alone (the same sums, so the same bits), for
/// [`TexelError::value_moments`].
struct MomentSum<const GRADIENT: bool> {
    m: Moments,
    dn: [[f64; 3]; 2],
}

impl<const GRADIENT: bool> LaneSum for MomentSum<GRADIENT> {
    #[inline(always)]
    fn add(&mut self, valid: usize, w: &Lane, h: [&Lane; 3], t: &Lane, cv: &[Lane; 4]) {
        let [d, _, dx, dlnp] = cv;
        // The terms in lanes, then summed in node order. Terms where D = 0 are ±0 and leave
        // the sums as they are.
        let mut term = [[0.0; LANES]; 9];
        for l in 0..LANES {
            let (w, t, d) = (w[l], t[l], d[l]);
            term[0][l] = w * t * t;
            term[1][l] = w * t * d;
            term[2][l] = w * d * d;
        }
        if GRADIENT {
            let (h0, h1) = (dot_lanes(self.dn[0], h), dot_lanes(self.dn[1], h));
            for l in 0..LANES {
                let (w, t, d) = (w[l], t[l], d[l]);
                let g = [dx[l] * h0[l], dx[l] * h1[l], dlnp[l]];
                for i in 0..3 {
                    term[3 + i][l] = w * t * g[i];
                    term[6 + i][l] = w * 2.0 * d * g[i];
                }
            }
        }
        let m = &mut self.m;
        for l in 0..valid {
            m.a += term[0][l];
            m.b += term[1][l];
            m.c += term[2][l];
            if GRADIENT {
                for i in 0..3 {
                    m.db[i] += term[3 + i][l];
                    m.dc[i] += term[6 + i][l];
                }
            }
        }
    }
}

/// Sums over the nodes of `set` joined with the candidate's own patch `own`, [`LANES`] at a
/// time, the power-heuristic share folded into the weight; the stored nodes first, each part
/// in node order.
#[inline(always)]
fn for_joined_lanes(set: &NodeSet, own: &Patch, cand: &impl LaneLobe, sum: &mut impl LaneSum) {
    let stored = &set.nodes;
    for i in (0..stored.len).step_by(LANES) {
        let h = stored.h(i);
        let cv = cand.at(h, lane(&stored.taper, i));
        let (wq, qs) = (lane(&set.wq, i), lane(&set.qsum, i));
        let mut w = [0.0; LANES];
        for l in 0..LANES {
            w[l] = wq[l] / (qs[l] + cv[1][l] * cv[1][l]);
        }
        sum.add(stored.valid(i), &w, h, lane(&set.t, i), &cv);
    }
    let nodes = &own.nodes;
    for i in (0..nodes.len).step_by(LANES) {
        let h = nodes.h(i);
        let cv = cand.at(h, lane(&nodes.taper, i));
        let (wp, w3, qs) = (lane(&nodes.w, i), lane(&nodes.w3, i), lane(&own.qsum, i));
        let mut w = [0.0; LANES];
        for l in 0..LANES {
            let q2 = cv[1][l] * cv[1][l];
            w[l] = wp[l] * q2 / (qs[l] + q2) * w3[l];
        }
        sum.add(nodes.valid(i), &w, h, lane(&own.t, i), &cv);
    }
}

/// [`TexelError::moments`] (or, without `GRADIENT`, [`TexelError::value_moments`]) on `set`
/// joined with the candidate's patch; inlined into the two AVX2 clones below.
#[inline(always)]
fn joined_moments<const GRADIENT: bool>(
    prob: &GgxProblem,
    set: &NodeSet,
    n: [f64; 3],
    p: f64,
    dn: [[f64; 3]; 2],
) -> Moments {
    let cand = Cand::new(n, p);
    let mut own = OWN_PATCH.take();
    prob.candidate_patch(set, &cand, &mut own);
    let mut sum = MomentSum::<GRADIENT> {
        m: Moments::default(),
        dn,
    };
    for_joined_lanes(set, &own, &cand, &mut sum);
    OWN_PATCH.set(own);
    sum.m
}

/// [`TexelError::moments`] on `set` joined with the candidate's patch.
#[multiversion(targets("x86_64+avx2"))]
fn moments_on(prob: &GgxProblem, set: &NodeSet, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments {
    joined_moments::<true>(prob, set, n, p, dn)
}

/// [`TexelError::value_moments`] on `set` joined with the candidate's patch.
#[multiversion(targets("x86_64+avx2"))]
fn value_moments_on(prob: &GgxProblem, set: &NodeSet, n: [f64; 3], p: f64) -> Moments {
    joined_moments::<false>(prob, set, n, p, [[0.0; 3]; 2])
}

/// `A`, `B` and `∂B` of the travel phase on the coarse target nodes alone
/// ([`TexelError::approx_moments`]).
#[multiversion(targets("x86_64+avx2"))]
fn approx_b(prob: &GgxProblem, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments {
    let set = prob.coarse();
    let cand = Cand::new(n, p);
    let mut m = Moments {
        a: set.a,
        ..Moments::default()
    };
    let nodes = &set.nodes;
    for i in (0..nodes.len).step_by(LANES) {
        let h = nodes.h(i);
        let [d, _, dx, dlnp] = cand.at(h, &[1.0; LANES]);
        let (h0, h1) = (dot_lanes(dn[0], h), dot_lanes(dn[1], h));
        let (wa, t) = (lane(&set.w_alone, i), lane(&set.t, i));
        // Terms where D = 0 are ±0 and leave the sums as they are.
        let mut term = [[0.0; LANES]; 4];
        for l in 0..LANES {
            let w = wa[l] * t[l];
            term[0][l] = w * d[l];
            term[1][l] = w * dx[l] * h0[l];
            term[2][l] = w * dx[l] * h1[l];
            term[3][l] = w * dlnp[l];
        }
        for l in 0..nodes.valid(i) {
            m.b += term[0][l];
            for j in 0..3 {
                m.db[j] += term[1 + j][l];
            }
        }
    }
    m
}

/// [`TexelError::direct_errors`]: `Σ w (T − k D)²` on the accurate nodes joined with each
/// candidate's patch.
#[multiversion(targets("x86_64+avx2"))]
fn direct_errors(prob: &GgxProblem, candidates: &[([f64; 3], f64, f64)]) -> Vec<f64> {
    let set = prob.fine();
    let mut out = Vec::with_capacity(candidates.len());
    let mut own = OWN_PATCH.take();
    for &(n, p, k) in candidates {
        let cand = Cand::new(n, p);
        prob.candidate_patch(set, &cand, &mut own);
        let mut sum = SquaredError { k, e: 0.0 };
        for_joined_lanes(set, &own, &cand, &mut sum);
        out.push(sum.e);
    }
    OWN_PATCH.set(own);
    out
}

/// An anisotropic GGX candidate (SPEC §7, the lobe `KHR_materials_anisotropy` carries): unit
/// normal `n`, unit tangent `t ⟂ n` (the direction of `α_t`), `b = n × t`, and `α_t, α_b`.
#[derive(Clone, Copy, Debug)]
struct AnisoCand {
    n: [f64; 3],
    t: [f64; 3],
    b: [f64; 3],
    at: f64,
    ab: f64,
    /// `1/(π α_t α_b)`.
    inv: f64,
}

impl AnisoCand {
    /// `D(H) = 1 / (π α_t α_b ((H·t/α_t)² + (H·b/α_b)² + (H·N)²)²)` for `N·H > 0`, else 0, in
    /// every lane ([`crate::model::ggx::ndf_aniso`], with `1/(π α_t α_b)` computed once).
    #[inline(always)]
    fn d(&self, h: [&Lane; 3]) -> Lane {
        let (z, x, y) = (
            dot_lanes(self.n, h),
            dot_lanes(self.t, h),
            dot_lanes(self.b, h),
        );
        let mut d = [0.0; LANES];
        for l in 0..LANES {
            let (x, y, z) = (x[l] / self.at, y[l] / self.ab, z[l]);
            let q = x * x + y * y + z * z;
            let v = self.inv / (q * q);
            d[l] = zero_unless_above_zero(z, v);
        }
        d
    }
}

impl LaneLobe for AnisoCand {
    /// `[D, D τ, 0, 0]`.
    #[inline(always)]
    fn at(&self, h: [&Lane; 3], taper: &Lane) -> [Lane; 4] {
        let d = self.d(h);
        let mut dt = [0.0; LANES];
        for l in 0..LANES {
            dt[l] = d[l] * taper[l];
        }
        [d, dt, [0.0; LANES], [0.0; LANES]]
    }
}

impl GgxProblem {
    /// The error `e = ∫ (T − k D)² w dω` of the anisotropic GGX lobe `k D(H; n, t, α_t, α_b)`
    /// (SPEC §7; `t` a unit tangent orthogonal to the unit normal `n`) against this target,
    /// on the accurate nodes joined with the candidate's own patch, as
    /// [`TexelError::direct_errors`] does for an isotropic lobe.
    ///
    /// The candidate's patch is the isotropic patch of `α = 1` with its slopes stretched by
    /// `(α_t, α_b)` along `(t, b)`: anisotropic GGX is that linear transform of the slope
    /// distribution (Heitz 2014, §5.3), so its own integrand is resolved exactly as an
    /// isotropic lobe's is on its patch (for `α_t = α_b = α` the nodes and weights are the
    /// isotropic patch's). A node of slope `m₁` moves to slope `(α_t m₁ₓ, α_b m₁ᵧ)`, and with
    /// `dω = cos³θ d²m` its weight is multiplied by `α_t α_b (cos θ' / cos θ₁)³`. The share
    /// density is `D τ`, as an isotropic candidate's.
    pub fn aniso_error(&self, n: [f64; 3], t: [f64; 3], alpha_t: f64, alpha_b: f64, k: f64) -> f64 {
        aniso_error_of(self, n, t, alpha_t, alpha_b, k)
    }
}

/// [`GgxProblem::aniso_error`].
#[multiversion(targets("x86_64+avx2"))]
fn aniso_error_of(
    prob: &GgxProblem,
    n: [f64; 3],
    t: [f64; 3],
    alpha_t: f64,
    alpha_b: f64,
    k: f64,
) -> f64 {
    let b = cross(n, t);
    let cand = AnisoCand {
        n,
        t,
        b,
        at: alpha_t,
        ab: alpha_b,
        inv: 1.0 / (PI * alpha_t * alpha_b),
    };
    let set = prob.fine();
    let (n_v, n_phi) = set.patch;
    let mut own = OWN_PATCH.take();
    let nodes = &mut own.nodes;
    nodes.clear();
    let trig = azimuths(n_phi);
    let wphi = TAU / n_phi as f64;
    for &(v, wv) in gauss_legendre_01(n_v) {
        let c1 = 1.0 - v;
        if c1 <= 0.0 {
            continue;
        }
        let tan1 = (1.0 - c1 * c1).max(0.0).sqrt() / c1;
        let w1 = wphi * wv;
        // The azimuths in lanes (a square root and two divisions per node), then the nodes
        // above the horizon pushed in order; padding lanes repeat the last azimuth.
        for chunk in trig.chunks(LANES) {
            let (mut sp, mut cp) = ([0.0; LANES], [0.0; LANES]);
            for l in 0..LANES {
                (sp[l], cp[l]) = chunk[l.min(chunk.len() - 1)];
            }
            let mut h = [[0.0; LANES]; 3];
            let mut w = [0.0; LANES];
            for l in 0..LANES {
                let (x, y) = (alpha_t * tan1 * cp[l], alpha_b * tan1 * sp[l]);
                let c = 1.0 / (x * x + y * y + 1.0).sqrt();
                for i in 0..3 {
                    h[i][l] = c * (x * t[i] + y * b[i] + n[i]);
                }
                let ratio = c / c1;
                w[l] = w1 * alpha_t * alpha_b * ratio * ratio * ratio;
            }
            for l in 0..chunk.len() {
                if h[2][l] <= 0.0 {
                    continue;
                }
                nodes.push([h[0][l], h[1][l], h[2][l]], w[l], prob.weight(h[2][l]));
            }
        }
    }
    prob.finish_patch(&mut own);
    let mut sum = SquaredError { k, e: 0.0 };
    for_joined_lanes(set, &own, &cand, &mut sum);
    OWN_PATCH.set(own);
    sum.e
}

#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl TexelError for GgxProblem {
    fn comps(&self) -> &[Comp] {
        &self.comps
    }

    fn integral(&self) -> ErrorIntegral {
        self.integral
    }

    fn target(&self, h: [f64; 3]) -> f64 {
        self.comps
            .iter()
            .zip(&self.a2)
            .map(|(c, &(a2, _))| c.c * kernel_a2(dot(c.n, h), a2))
            .sum()
    }

    fn target_energy(&self) -> f64 {
        self.fine().a
    }

    fn approx_target_energy(&self) -> f64 {
        self.coarse().a
    }

    /// `A` here is the quadrature of `∫T²` on the nodes joined with the candidate's patch, so
    /// that `A − 2kB + k²C` is the quadrature of `(T − f)²` (module doc).
    fn moments(&self, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments {
        moments_on(self, self.fine(), n, p, dn)
    }

    /// Without the gradient's sums (two thirds of a stored node's terms).
    fn value_moments(&self, n: [f64; 3], p: f64) -> Moments {
        value_moments_on(self, self.fine(), n, p)
    }

    /// The travel phase's error: `A` and `B` on the coarse target nodes alone (no candidate
    /// patch, so the shares are fixed), `C = ∫ D² dω` in closed form
    /// ([`crate::model::ggx::d_squared_integral`], times `w(N_z)` for eq. 3): cheap, and
    /// exact for `C` while the lobe clears the horizon.
    fn approx_moments(&self, _a: f64, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments {
        let mut m = approx_b(self, n, p, dn);
        let c_of = |p: f64| crate::model::ggx::d_squared_integral((2.0 / (p + 2.0)).sqrt());
        let (c, h) = (c_of(p), 1e-4f64);
        let dc_dlnp = (c_of(p * h.exp()) - c_of(p * (-h).exp())) / (2.0 * h);
        let (w3, dw3) = match self.integral {
            ErrorIntegral::Eq4 => (1.0, 0.0),
            ErrorIntegral::Eq3 => {
                let z = n[2].clamp(1e-3, 1.0 - 1e-3);
                (
                    eq3_weight(z),
                    (eq3_weight(z + 1e-3) - eq3_weight(z - 1e-3)) / 2e-3,
                )
            }
        };
        m.c = c * w3;
        m.dc = [c * dw3 * dn[0][2], c * dw3 * dn[1][2], dc_dlnp * w3];
        m
    }

    fn direct_errors(&self, candidates: &[([f64; 3], f64, f64)]) -> Vec<f64> {
        direct_errors(self, candidates)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lobe::normalize;
    use crate::model::ggx::ndf;
    use crate::model::{Ggx, LobeModel};

    /// [`TexelError::value_moments`] gives the bits of [`TexelError::moments`]' `A`, `B`, `C`
    /// (the fitter ranks starts by one and polishes on the other), for simple and general
    /// targets and under both integrals.
    #[test]
    fn value_moments_are_the_moments_values() {
        let comps = |spread: f64, p: f64| -> Vec<Comp> {
            (0..5)
                .map(|i| {
                    let a = i as f64 * 1.3;
                    Comp {
                        n: normalize([spread * a.cos(), spread * a.sin(), 1.0]),
                        p: p * (1.0 + 0.3 * i as f64),
                        c: 1.0 + 0.1 * i as f64,
                    }
                })
                .collect()
        };
        for (spread, p) in [(0.02, 200.0), (0.4, 8.0), (1.5, 0.8)] {
            for integral in [ErrorIntegral::Eq4, ErrorIntegral::Eq3] {
                let prob =
                    GgxProblem::new(&comps(spread, p), integral, QuadratureOptions::default());
                for (n, q) in [([0.0, 0.0, 1.0], p), ([0.1, -0.2, 0.97], 0.5 * p)] {
                    let n = normalize(n);
                    let dn = [[0.3, 0.1, -0.02], [-0.1, 0.4, 0.05]];
                    let (m, v) = (prob.moments(n, q, dn), prob.value_moments(n, q));
                    for (a, b) in [(m.a, v.a), (m.b, v.b), (m.c, v.c)] {
                        assert_eq!(
                            a.to_bits(),
                            b.to_bits(),
                            "spread {spread} p {p} {integral:?}"
                        );
                    }
                    assert!(m.c > 0.0 && m.a > 0.0);
                }
            }
        }
    }

    /// Brute-force `∫_{H_z>0} (T − k D)² w dω`: the midpoint rule on a grid in `(θ, φ)` about
    /// `+Z` graded towards every lobe by summing over patches of a partition of unity would be
    /// complex; instead a product grid in `(H_z, φ)` fine enough for `α ≥ 0.05`.
    pub(crate) fn brute_force(
        comps: &[Comp],
        n: [f64; 3],
        k: f64,
        alpha: f64,
        integral: ErrorIntegral,
    ) -> f64 {
        let nt = 3000;
        let np = 3000;
        let mut sum = 0.0;
        for i in 0..nt {
            let z = (i as f64 + 0.5) / nt as f64;
            let r = (1.0 - z * z).sqrt();
            let w3 = match integral {
                ErrorIntegral::Eq4 => 1.0,
                ErrorIntegral::Eq3 => eq3_weight(z),
            };
            for j in 0..np {
                let phi = (j as f64 + 0.5) * TAU / np as f64;
                let h = [r * phi.cos(), r * phi.sin(), z];
                let t: f64 = comps
                    .iter()
                    .map(|c| c.c * Ggx::kernel(dot(c.n, h), c.p))
                    .sum();
                let f = k * ndf(dot(n, h), alpha);
                sum += (t - f) * (t - f) * w3;
            }
        }
        sum * TAU / (nt * np) as f64
    }

    fn comp(n: [f64; 3], p: f64) -> Comp {
        Comp {
            n: normalize(n),
            p,
            c: Ggx::amplitude(1.0, 1.0, p),
        }
    }

    fn alpha(p: f64) -> f64 {
        (2.0 / (p + 2.0)).sqrt()
    }

    /// An isotropic candidate scores the same through [`GgxProblem::aniso_error`] as through
    /// [`TexelError::direct_errors`] (the stretched patch is the isotropic one), and an
    /// anisotropic one matches a brute-force grid.
    #[test]
    fn anisotropic_error_matches_isotropic_and_brute_force() {
        let comps = vec![comp([0.3, 0.0, 1.0], 200.0), comp([-0.3, 0.0, 1.0], 200.0)];
        let prob = GgxProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
        let n = [0.0, 0.0, 1.0];
        let t = [1.0, 0.0, 0.0];
        for &(p, k) in &[(20.0, 1.0), (60.0, 0.8)] {
            let a = alpha(p);
            let iso = prob.direct_errors(&[(n, p, k)])[0];
            let an = prob.aniso_error(n, t, a, a, k);
            assert!((an / iso - 1.0).abs() < 1e-9, "p {p}: {an} vs {iso}");
        }
        let brute = |t: [f64; 3], at: f64, ab: f64, k: f64| {
            let b = cross(n, t);
            let (nt, np) = (3000, 3000);
            let mut sum = 0.0;
            for i in 0..nt {
                let z = (i as f64 + 0.5) / nt as f64;
                let r = (1.0 - z * z).sqrt();
                for j in 0..np {
                    let phi = (j as f64 + 0.5) * TAU / np as f64;
                    let h = [r * phi.cos(), r * phi.sin(), z];
                    let tv: f64 = comps
                        .iter()
                        .map(|c| c.c * Ggx::kernel(dot(c.n, h), c.p))
                        .sum();
                    let (x, y) = (dot(t, h) / at, dot(b, h) / ab);
                    let q = x * x + y * y + z * z;
                    let f = k / (PI * at * ab * q * q);
                    sum += (tv - f) * (tv - f);
                }
            }
            sum * TAU / (nt * np) as f64
        };
        let a_t = prob.target_energy();
        for &(t, at, ab, k) in &[
            ([1.0, 0.0, 0.0], 0.45, 0.12, 1.0),
            (normalize([1.0, 1.0, 0.0]), 0.3, 0.15, 0.9),
            ([0.0, 1.0, 0.0], 0.5, 0.2, 1.0),
        ] {
            let q = prob.aniso_error(n, t, at, ab, k);
            let bf = brute(t, at, ab, k);
            assert!(
                (q - bf).abs() < 2e-3 * a_t,
                "t {t:?} α {at}/{ab}: {q} vs {bf} (∫T² {a_t})"
            );
        }
        // The lobe stretched along the two components' axis beats the one across it.
        let along = prob.aniso_error(n, [1.0, 0.0, 0.0], 0.45, 0.12, 1.0);
        let across = prob.aniso_error(n, [0.0, 1.0, 0.0], 0.45, 0.12, 1.0);
        assert!(along < 0.7 * across, "{along} vs {across}");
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
            (
                vec![
                    comp([0.05, 0.0, 1.0], 60.0),
                    comp([-0.05, 0.1, 1.0], 40.0),
                    comp([0.0, -0.1, 1.0], 80.0),
                ],
                normalize([0.02, 0.0, 1.0]),
                30.0,
            ),
            (
                vec![
                    comp([0.1, 0.0, 1.0], 400.0),
                    comp([-0.1, 0.05, 1.0], 100.0),
                    comp([0.0, -0.2, 1.0], 30.0),
                ],
                normalize([0.0, 0.0, 1.0]),
                60.0,
            ),
        ];
        let mut worst: f64 = 0.0;
        for integral in [ErrorIntegral::Eq4, ErrorIntegral::Eq3] {
            for (comps, n, p) in &cases {
                let prob = GgxProblem::new(comps, integral, QuadratureOptions::default());
                let m = prob.moments(*n, *p, [[0.0; 3]; 2]);
                let q = m.error(1.0);
                let b = brute_force(comps, *n, 1.0, alpha(*p), integral);
                let a = brute_force(comps, *n, 0.0, alpha(*p), integral);
                let d = prob.direct_errors(&[(*n, *p, 1.0)])[0];
                eprintln!(
                    "{integral:?} rel err {:.2e}, err/A {:.2e} (E/A {:.3}); A {:.2e}; direct {:.2e}",
                    q / b - 1.0,
                    (q - b) / a,
                    q / a,
                    prob.target_energy() / a - 1.0,
                    (d - q) / a
                );
                worst = worst.max(((q - b) / a).abs());
                assert!(((d - q) / a).abs() < 1e-9);
                assert!((prob.target_energy() / a - 1.0).abs() < 3e-3);
            }
        }
        assert!(worst < 3e-4, "worst |Δe|/A = {worst:.2e}");
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let comps = vec![comp([0.3, 0.0, 1.0], 60.0), comp([-0.2, 0.1, 1.0], 90.0)];
        let prob = GgxProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
        crate::error::checks::gradient_matches_finite_differences(&prob);
    }
}
