//! A small deterministic random-number generator with a plain, serialisable state.
//!
//! xoshiro256** (Blackman & Vigna, 2018), seeded through SplitMix64. The state is four public
//! `u64`s, so a restart file can store and restore it exactly.

use xdem_core::Real;

/// xoshiro256** generator.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Rng {
    /// The generator state; any value except all zeros.
    pub state: [u64; 4],
}

impl Rng {
    /// A generator seeded from `seed` with SplitMix64.
    pub fn seed_from_u64(seed: u64) -> Self {
        let mut x = seed;
        let mut next = || {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        Self {
            state: [next(), next(), next(), next()],
        }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.state;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> Real {
        (self.next_u64() >> 11) as Real * (1.0 / (1u64 << 53) as Real)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: Real, hi: Real) -> Real {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal deviate (Box–Muller).
    pub fn normal(&mut self) -> Real {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproducible_and_uniform() {
        let mut a = Rng::seed_from_u64(42);
        let mut b = Rng::seed_from_u64(42);
        for _ in 0..10 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
        let saved = a.clone();
        let x = a.uniform();
        let mut restored = saved;
        assert_eq!(restored.uniform(), x);
        let n = 100_000;
        let mean: Real = (0..n).map(|_| a.uniform()).sum::<Real>() / n as Real;
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
        let var: Real = (0..n).map(|_| a.normal().powi(2)).sum::<Real>() / n as Real;
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
    }
}
