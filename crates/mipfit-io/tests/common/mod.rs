//! Helpers shared by the integration tests: deterministic chains and a tiny PRNG.
#![allow(dead_code)]

use mipfit_core::chain::{level_count, level_size};
use mipfit_core::{ChainInfo, Lobe, LobeMap, ParamChain};

/// xorshift64*: small, deterministic, good enough to make test data and mutations.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

pub fn info() -> ChainInfo {
    ChainInfo {
        brdf: Default::default(),
        method: "fit".into(),
        error_integral: "eq4".into(),
        input_convention: "normal-y=up".into(),
        power_source: "power=64".into(),
        extra: Vec::new(),
    }
}

/// A full chain of random unit normals (z > 0) and powers in [1, 1001), all levels, with `k`
/// given per texel by `k(level, texel)`.
pub fn random_chain(w: u32, h: u32, seed: u64, k: impl Fn(usize, usize) -> f32) -> ParamChain {
    let mut rng = Rng::new(seed);
    let levels = (0..level_count(w, h))
        .map(|l| {
            let (lw, lh) = (level_size(w, l), level_size(h, l));
            let lobes = (0..(lw * lh) as usize)
                .map(|t| {
                    let x = rng.f32() * 1.2 - 0.6;
                    let y = rng.f32() * 1.2 - 0.6;
                    let z = (1.0 - x * x - y * y).max(0.05).sqrt();
                    let len = (x * x + y * y + z * z).sqrt();
                    Lobe {
                        n: [x / len, y / len, z / len],
                        k: k(l as usize, t),
                        p: 1.0 + 1000.0 * rng.f32(),
                    }
                })
                .collect();
            LobeMap {
                width: lw,
                height: lh,
                lobes,
            }
        })
        .collect();
    ParamChain {
        levels,
        info: info(),
        aniso: None,
    }
}

/// Bit-exact comparison of two chains (f32 `==` would hide -0.0 vs 0.0).
pub fn assert_chains_bit_equal(a: &ParamChain, b: &ParamChain) {
    assert_eq!(a.info, b.info);
    assert_eq!(a.levels.len(), b.levels.len());
    for (l, (x, y)) in a.levels.iter().zip(&b.levels).enumerate() {
        assert_eq!((x.width, x.height), (y.width, y.height), "level {l}");
        assert_eq!(x.lobes.len(), y.lobes.len(), "level {l}");
        for (t, (p, q)) in x.lobes.iter().zip(&y.lobes).enumerate() {
            let bits = |l: &Lobe| {
                [
                    l.n[0].to_bits(),
                    l.n[1].to_bits(),
                    l.n[2].to_bits(),
                    l.k.to_bits(),
                    l.p.to_bits(),
                ]
            };
            assert_eq!(bits(p), bits(q), "level {l} texel {t}");
        }
    }
}

pub fn u32_at(b: &[u8], off: usize) -> u32 {
    u32::from_le_bytes(b[off..off + 4].try_into().unwrap())
}

pub fn u64_at(b: &[u8], off: usize) -> u64 {
    u64::from_le_bytes(b[off..off + 8].try_into().unwrap())
}
