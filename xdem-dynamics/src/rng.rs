//! The seeded random generator of insertion and packing, with a plain, serialisable state.
//!
//! The generator is xoshiro256** (Blackman & Vigna, 2018) from the `rand_xoshiro` crate, seeded
//! through SplitMix64 as that crate does. [`Rng`] adds the few deviates the DEM draws (uniform on
//! [0, 1) with 53 bits, a range, a Box–Muller normal), each a fixed formula so that a seed gives
//! the same particles on every machine and build, and it implements `rand_core`'s `Rng` trait,
//! so `rand`'s distributions can draw from it too. Its state is four `u64`s
//! ([`Rng::state`]), so a restart file can store and restore it exactly.

use rand_core::{Infallible, SeedableRng, TryRng};
use rand_xoshiro::Xoshiro256StarStar;
use xdem_core::Real;

/// The DEM's random generator: xoshiro256** with the deviates insertion uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng {
    generator: Xoshiro256StarStar,
}

/// The serialised form: the generator's four state words (as since the first checkpoint layout).
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename = "Rng")]
struct SavedRng {
    state: [u64; 4],
}

impl serde::Serialize for Rng {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        SavedRng {
            state: self.state(),
        }
        .serialize(serializer)
    }
}

impl<'de> serde::Deserialize<'de> for Rng {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let saved = SavedRng::deserialize(deserializer)?;
        if saved.state == [0; 4] {
            return Err(serde::de::Error::custom(
                "random generator state of all zeros (xoshiro256** never reaches it)",
            ));
        }
        Ok(Self::from_state(saved.state))
    }
}

impl Rng {
    /// A generator seeded from `seed` with SplitMix64.
    pub fn seed_from_u64(seed: u64) -> Self {
        Self {
            generator: Xoshiro256StarStar::seed_from_u64(seed),
        }
    }

    /// The generator's state: four words, any value except all zeros.
    pub fn state(&self) -> [u64; 4] {
        let bytes = self.generator.state();
        std::array::from_fn(|k| {
            let mut word = [0u8; 8];
            word.copy_from_slice(&bytes[8 * k..8 * k + 8]);
            u64::from_le_bytes(word)
        })
    }

    /// A generator continuing from `state` (as returned by [`Self::state`]). A state of all
    /// zeros, which xoshiro256** never reaches, is mapped to another seed by the generator.
    pub fn from_state(state: [u64; 4]) -> Self {
        let mut seed = [0u8; 32];
        for (k, word) in state.iter().enumerate() {
            seed[8 * k..8 * k + 8].copy_from_slice(&word.to_le_bytes());
        }
        Self {
            generator: Xoshiro256StarStar::from_seed(seed),
        }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        rand_core::Rng::next_u64(&mut self.generator)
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

impl TryRng for Rng {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        self.generator.try_next_u32()
    }

    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        self.generator.try_next_u64()
    }

    fn try_fill_bytes(&mut self, dest: &mut [u8]) -> Result<(), Infallible> {
        self.generator.try_fill_bytes(dest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first outputs for seed 42 of the generator the DEM used before it came from
    /// `rand_xoshiro` (SplitMix64 seeding, xoshiro256**): the same seed must give the same
    /// particles as before.
    const SEED_42: [u64; 4] = [
        0x1578_0B2E_0C2E_C716,
        0x6104_D986_6D11_3A7E,
        0xAE17_5332_39E4_99A1,
        0xECB8_AD47_03B3_60A1,
    ];

    #[test]
    fn same_sequence_as_the_earlier_generator() {
        let mut rng = Rng::seed_from_u64(42);
        let first: Vec<u64> = (0..4).map(|_| rng.next_u64()).collect();
        assert_eq!(first, SEED_42);
    }

    #[test]
    fn state_round_trips_and_serialises_as_before() {
        let mut a = Rng::seed_from_u64(7);
        a.next_u64();
        let restored = Rng::from_state(a.state());
        assert_eq!(restored, a);
        let mut bytes = Vec::new();
        ciborium::into_writer(&a, &mut bytes).unwrap();
        let back: Rng = ciborium::from_reader(bytes.as_slice()).unwrap();
        assert_eq!(back, a);
        let zeros = SavedRng { state: [0; 4] };
        let mut bytes = Vec::new();
        ciborium::into_writer(&zeros, &mut bytes).unwrap();
        assert!(ciborium::from_reader::<Rng, _>(bytes.as_slice()).is_err());
    }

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
