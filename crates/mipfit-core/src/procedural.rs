//! Procedural normal maps for tests, benchmarks and the demo: stripes (the patent's FIG. 1B),
//! V-grooves, hemispherical bumps and seeded value noise.
//!
//! Each builds a height field and differentiates it, so that the normals are integrable (as
//! real baked maps are); all are OpenGL convention (+Y up, row 0 at the top).

use crate::chain::LobeMap;
use crate::lobe::Lobe;

/// A procedural pattern.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pattern {
    /// Vertical stripes: a sinusoidal corrugation across x, `period` texels, slopes up to
    /// `tilt_deg` degrees (the patent's FIG. 1B has vertical stripes on a rabbit).
    Stripes { period: f64, tilt_deg: f64 },
    /// Vertical V-grooves: flat lands and two facets tilted by ±`tilt_deg`, `period` texels.
    Grooves { period: f64, tilt_deg: f64 },
    /// Hemispherical bumps of radius `period/2.5` on a square grid of `period` texels.
    Bumps { period: f64 },
    /// Value noise with `octaves` octaves, feature size `period` texels, peak slope about
    /// `tilt_deg` degrees; `seed` selects the noise.
    Noise {
        period: f64,
        tilt_deg: f64,
        octaves: u32,
        seed: u64,
    },
}

impl Pattern {
    /// Short name for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Pattern::Stripes { .. } => "stripes",
            Pattern::Grooves { .. } => "grooves",
            Pattern::Bumps { .. } => "bumps",
            Pattern::Noise { .. } => "noise",
        }
    }
}

fn unit(v: [f64; 3]) -> [f32; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [(v[0] / l) as f32, (v[1] / l) as f32, (v[2] / l) as f32]
}

use crate::random::hash01 as hash;

fn value_noise(x: f64, y: f64, seed: u64) -> (f64, f64, f64) {
    // Smooth (C¹) value noise with analytic gradient.
    let (xi, yi) = (x.floor(), y.floor());
    let (fx, fy) = (x - xi, y - yi);
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let ds = |t: f64| 6.0 * t * (1.0 - t);
    let v = |i: f64, j: f64| {
        hash(
            seed ^ ((i as i64 as u64).wrapping_mul(73856093)
                ^ (j as i64 as u64).wrapping_mul(19349663)),
        )
    };
    let (a, b, c, d) = (
        v(xi, yi),
        v(xi + 1.0, yi),
        v(xi, yi + 1.0),
        v(xi + 1.0, yi + 1.0),
    );
    let (sx, sy) = (s(fx), s(fy));
    let val = a + (b - a) * sx + (c - a) * sy + (a - b - c + d) * sx * sy;
    let gx = ds(fx) * ((b - a) + (a - b - c + d) * sy);
    let gy = ds(fy) * ((c - a) + (a - b - c + d) * sx);
    (val, gx, gy)
}

/// The normal at texel centre `(x + ½, y + ½)` of `pattern`.
pub fn normal(pattern: &Pattern, x: u32, y: u32) -> [f32; 3] {
    let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
    match *pattern {
        Pattern::Stripes { period, tilt_deg } => {
            let s = tilt_deg.to_radians().tan();
            let dh = s * (std::f64::consts::TAU * px / period).cos();
            unit([-dh, 0.0, 1.0])
        }
        Pattern::Grooves { period, tilt_deg } => {
            let t = (px / period).fract();
            let s = tilt_deg.to_radians().tan();
            let dh = if t < 0.25 {
                0.0
            } else if t < 0.625 {
                -s
            } else {
                s
            };
            unit([-dh, 0.0, 1.0])
        }
        Pattern::Bumps { period } => {
            let r = period / 2.5;
            let cx = (px / period).floor() * period + period * 0.5;
            let cy = (py / period).floor() * period + period * 0.5;
            let (dx, dy) = (px - cx, py - cy);
            let d2 = dx * dx + dy * dy;
            if d2 >= r * r * 0.98 {
                [0.0, 0.0, 1.0]
            } else {
                // Height sqrt(r² − d²); image rows grow downwards, +Y is up: y flips sign.
                let hz = (r * r - d2).sqrt();
                unit([dx / hz, -dy / hz, 1.0])
            }
        }
        Pattern::Noise {
            period,
            tilt_deg,
            octaves,
            seed,
        } => {
            let (mut gx, mut gy) = (0.0, 0.0);
            let mut amp = 1.0;
            let mut freq = 1.0 / period;
            for o in 0..octaves.max(1) {
                let (_, nx, ny) =
                    value_noise(px * freq, py * freq, seed.wrapping_add(o as u64 * 7919));
                gx += amp * nx * freq;
                gy += amp * ny * freq;
                amp *= 0.5;
                freq *= 2.0;
            }
            // Peak derivative of one octave is 1.5 per feature: scale to about tilt_deg.
            let s = tilt_deg.to_radians().tan() * period / 1.5;
            unit([-gx * s, gy * s, 1.0])
        }
    }
}

/// A `width × height` map of `pattern` with constant power `p` and scale `k`.
pub fn lobe_map(pattern: &Pattern, width: u32, height: u32, p: f32, k: f32) -> LobeMap {
    let mut lobes = Vec::with_capacity(width as usize * height as usize);
    for y in 0..height {
        for x in 0..width {
            lobes.push(Lobe {
                n: normal(pattern, x, y),
                k,
                p,
            });
        }
    }
    LobeMap {
        width,
        height,
        lobes,
    }
}

/// The patterns the tests and the quality table use.
pub fn standard_patterns() -> Vec<Pattern> {
    vec![
        Pattern::Stripes {
            period: 16.0,
            tilt_deg: 30.0,
        },
        Pattern::Grooves {
            period: 16.0,
            tilt_deg: 25.0,
        },
        Pattern::Bumps { period: 24.0 },
        Pattern::Noise {
            period: 16.0,
            tilt_deg: 25.0,
            octaves: 3,
            seed: 7,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_are_unit_and_deterministic() {
        for p in standard_patterns() {
            let a = lobe_map(&p, 32, 16, 64.0, 1.0);
            let b = lobe_map(&p, 32, 16, 64.0, 1.0);
            assert_eq!(a, b);
            for l in &a.lobes {
                let len = (l.n[0] * l.n[0] + l.n[1] * l.n[1] + l.n[2] * l.n[2]).sqrt();
                assert!((len - 1.0).abs() < 1e-5 && l.n[2] > 0.0);
            }
        }
    }
}
