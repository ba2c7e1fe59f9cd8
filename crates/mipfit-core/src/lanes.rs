//! Lane arithmetic for the error integrals' node loops.
//!
//! The fitter's time is in loops over quadrature nodes (`crate::error`). They run [`LANES`]
//! nodes side by side: each node's arithmetic is written as plain scalar expressions over
//! `[f64; LANES]` arrays, which the compiler turns into SIMD (SSE2 everywhere, and AVX2 where
//! the `multiversion` crate finds it at run time). Nothing is fused (Rust never contracts
//! `a * b + c` into an FMA) and sums over nodes stay sequential, so a result is bit for bit the
//! same whatever the CPU and the thread count.
//!
//! [`exp`] and [`ln`] are written here because libm's are scalar calls that stop the loops from
//! vectorizing; they are branch-free polynomials of adds, multiplies and bit operations, so they
//! vectorize and give the same bits on every CPU. (Tried before: the same functions as *scalar*
//! replacements were 2.3× slower than glibc's; their gain is the lanes.) Crates that offer SIMD
//! `exp`/`ln` (`wide`, `sleef`) either need nightly `std::simd` or fix the vector width at build
//! time, where this code has one width and run-time dispatch.

/// Nodes evaluated side by side.
pub(crate) const LANES: usize = 4;
/// One value per lane.
pub(crate) type Lane = [f64; LANES];

/// The lanes of `v` from index `i`.
///
/// # Panics
/// If `v` has fewer than `i + LANES` values (buffers are padded to a multiple of [`LANES`]).
#[inline(always)]
pub(crate) fn lane(v: &[f64], i: usize) -> &Lane {
    v[i..i + LANES].try_into().expect("padded to LANES")
}

/// `a·h` in every lane, in [`crate::lobe::dot`]'s order.
#[inline(always)]
pub(crate) fn dot_lanes(a: [f64; 3], h: [&Lane; 3]) -> Lane {
    let mut out = [0.0; LANES];
    for l in 0..LANES {
        out[l] = a[0] * h[0][l] + a[1] * h[1][l] + a[2] * h[2][l];
    }
    out
}

/// `v` where `keep`, else `+0.0`: the value of `if keep { v } else { 0.0 }`, bit for bit, as a
/// bit mask. A select of two floats after costly arithmetic (a division) is one LLVM tends to
/// turn into a branch per lane, which makes the whole lane loop scalar; the mask keeps it
/// vectorized (measured: the GGX candidate's loop went from scalar `vdivsd` to `vdivpd`).
#[inline(always)]
pub(crate) fn select_or_zero(keep: bool, v: f64) -> f64 {
    f64::from_bits(v.to_bits() & (keep as u64).wrapping_neg())
}

/// `if x <= 0.0 { 0.0 } else { v }` (NaN keeps `v`), bit for bit, by [`select_or_zero`]: a
/// lobe's value, zero behind its equator.
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // `x <= 0` is the condition that zeroes, NaN kept.
pub(crate) fn zero_unless_above_zero(x: f64, v: f64) -> f64 {
    select_or_zero(!(x <= 0.0), v)
}

/// `if keep { a } else { b }`, bit for bit, as a bit mask (for the reason of
/// [`select_or_zero`]).
#[inline(always)]
pub(crate) fn select(keep: bool, a: f64, b: f64) -> f64 {
    let m = (keep as u64).wrapping_neg();
    f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

/// `ln 2` split so that `k · LN2_HI` is exact for `|k| < 2²⁰` (fdlibm's constants).
const LN2_HI: f64 = 0.6931471803691238;
const LN2_LO: f64 = 1.9082149292705877e-10;
/// `1.5 · 2⁵²`: adding it to `|y| < 2⁵¹` rounds `y` to an integer, which then sits in the low
/// bits of the sum.
const SHIFT: f64 = 6_755_399_441_055_744.0;

/// `1/k!` for `k = 0..=13`: the Taylor series of `e^r` to the term whose truncation is below
/// `4·10⁻¹⁸` relative on `|r| ≤ ln 2 / 2`.
const EXP_TAYLOR: [f64; 14] = [
    1.0,
    1.0,
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// `e^x` within 2 ulp for `x ≥ −708`; 0 below (where `e^x < 2.5·10⁻³⁰⁸`), and `e^709` for
/// `x > 709`. Cody–Waite reduction `x = n ln 2 + r`, `|r| ≤ ln 2 / 2`, then the Taylor
/// polynomial by Horner's rule and `2ⁿ` built in the exponent bits.
#[inline(always)]
pub(crate) fn exp(x: f64) -> f64 {
    let xc = x.clamp(-708.0, 709.0);
    let t = xc * std::f64::consts::LOG2_E + SHIFT;
    let n = t - SHIFT;
    let r = (xc - n * LN2_HI) - n * LN2_LO;
    let mut p = EXP_TAYLOR[13];
    for &c in EXP_TAYLOR[..13].iter().rev() {
        p = p * r + c;
    }
    // n ∈ [−1022, 1023]: 2ⁿ is a normal number.
    let k = t.to_bits().wrapping_sub(SHIFT.to_bits()) as i64;
    let scale = f64::from_bits(((k + 1023) as u64) << 52);
    let y = p * scale;
    if x < -708.0 {
        0.0
    } else {
        y
    }
}

/// fdlibm's `log` polynomial: `ln(1 + f) = f − f²/2 + s (f²/2 + R(s²))`, `s = f/(2 + f)`.
const LG: [f64; 7] = [
    0.6666666666666735,
    0.3999999999940942,
    0.2857142874366239,
    0.22222198432149784,
    0.1818357216161805,
    0.15313837699209373,
    0.14798198605116586,
];

/// `ln x` within 1 ulp for positive normal `x` (the error integrals pass cosines in `(0, 1]`;
/// smaller values are taken as `f64::MIN_POSITIVE`). fdlibm's `e_log.c` without its special
/// cases: `x = 2ᵏ m` with `m ∈ [√½, √2)`, read from the bits.
#[inline(always)]
pub(crate) fn ln(x: f64) -> f64 {
    const MANTISSA: u64 = (1 << 52) - 1;
    let x = if x < f64::MIN_POSITIVE {
        f64::MIN_POSITIVE
    } else {
        x
    };
    let bits = x.to_bits();
    let m = f64::from_bits((bits & MANTISSA) | 1.0f64.to_bits());
    // The biased exponent, as a float: its 11 bits put into the mantissa of 2⁵².
    let biased = f64::from_bits(4_503_599_627_370_496.0f64.to_bits() | (bits >> 52))
        - 4_503_599_627_370_496.0;
    let big = m > std::f64::consts::SQRT_2;
    let m = if big { m * 0.5 } else { m };
    let k = biased - 1023.0 + if big { 1.0 } else { 0.0 };
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG[1] + w * (LG[3] + w * LG[5]));
    let t2 = z * (LG[0] + w * (LG[2] + w * (LG[4] + w * LG[6])));
    let r = t2 + t1;
    let hfsq = 0.5 * f * f;
    k * LN2_HI - ((hfsq - (s * (hfsq + r) + k * LN2_LO)) - f)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        ((a - b) / b.abs().max(f64::MIN_POSITIVE) / f64::EPSILON).abs()
    }

    /// The mask selects are the `if` forms they replace, bit for bit: signed zeros, NaN and
    /// infinities included.
    #[test]
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    fn mask_selects_are_the_if_forms() {
        let values = [
            0.0,
            -0.0,
            1.5,
            -2.25,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
        ];
        for &x in &values {
            for &v in &values {
                let same = |a: f64, b: f64| assert_eq!(a.to_bits(), b.to_bits(), "x {x} v {v}");
                same(zero_unless_above_zero(x, v), if x <= 0.0 { 0.0 } else { v });
                for keep in [false, true] {
                    same(select_or_zero(keep, v), if keep { v } else { 0.0 });
                    same(select(keep, v, x), if keep { v } else { x });
                }
            }
        }
    }

    #[test]
    fn exp_is_within_two_ulp_of_libm() {
        let mut worst: f64 = 0.0;
        for i in 0..=200_000 {
            // Dense near 0 (the fitter's arguments are mostly small negatives), then out to −708.
            let x = -708.0 * (i as f64 / 200_000.0).powi(3) + 1e-3 * (i % 7) as f64;
            worst = worst.max(ulps(exp(x), x.exp()));
        }
        for x in [
            0.0,
            1.0,
            -1.0,
            0.5 * std::f64::consts::LN_2,
            1e-300,
            -1e-17,
            700.0,
        ] {
            worst = worst.max(ulps(exp(x), x.exp()));
        }
        assert!(worst <= 2.0, "exp: {worst} ulp");
        assert_eq!(exp(-709.0), 0.0);
        assert_eq!(exp(-1e6), 0.0);
        assert_eq!(exp(0.0), 1.0);
    }

    #[test]
    fn ln_is_within_one_ulp_of_libm() {
        let mut worst: f64 = 0.0;
        for i in 1..=200_000 {
            // Cosines near 1 (sharp lobes), then down to 10⁻³⁰⁰ and up past 1.
            let x = 1.0 - (i as f64 / 200_000.0).powi(4);
            let y = 10f64.powf(-300.0 * i as f64 / 200_000.0);
            let z = 1.0 + i as f64 * 1e-3;
            for v in [x, y, z] {
                if v > 0.0 {
                    let (a, b) = (ln(v), v.ln());
                    // Relative ulps, or absolute ones where ln x is near 0.
                    let e = if b.abs() < 1e-3 {
                        ((a - b) / f64::EPSILON / v).abs()
                    } else {
                        ulps(a, b)
                    };
                    worst = worst.max(e);
                }
            }
        }
        assert!(worst <= 1.0, "ln: {worst} ulp");
        assert_eq!(ln(1.0), 0.0);
        assert_eq!(ln(f64::MIN_POSITIVE / 4.0), f64::MIN_POSITIVE.ln());
    }
}
