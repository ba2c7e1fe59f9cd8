//! Linear MIP-mapping of normals and powers: what a GPU's trilinear filter computes.
//!
//! Based on: US 7,973,799 B2 eq. 2 (`b(Σ w_i N_i, H)`); SPEC §4: `N = normalize(mean N_i)`,
//! `p = p̄`. Known limitation: it keeps the highlight as sharp as level 0 at every distance,
//! which is the aliasing the patent removes.

use crate::footprint::FootprintStats;
use crate::lobe::{narrow, normalize, Lobe};

/// The linear lobe of a footprint.
pub fn lobe(s: &FootprintStats) -> Lobe {
    Lobe {
        n: narrow(normalize(s.n_mean)),
        k: s.k_mean as f32,
        p: s.p_mean as f32,
    }
}
