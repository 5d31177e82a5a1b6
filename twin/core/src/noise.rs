//! Seeded randomness: one independent stream per use, all derived from the
//! run's seed, so that the same scene and seed give the same run.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The independent random streams of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Initial-pose noise.
    Initial = 1,
    /// Per-run gap-coefficient noise.
    Gap = 2,
    /// Per-step velocity noise on the plant.
    Dynamics = 3,
    /// Camera observation noise.
    Observation = 4,
    /// The controller's own draws.
    Controller = 5,
    /// Emulated sensors.
    Sensors = 6,
}

/// The random number generator of one stream of a run.
#[must_use]
pub fn stream(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream as u64);
    rng
}

/// A seed derived from `seed` and `index` (SplitMix64 of their mix): used for
/// the runs of a Monte Carlo verification and for sub-streams.
#[must_use]
pub fn derive_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed
        ^ index
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A draw from N(0, std^2); exactly 0 when `std` is 0 (and then no draw is
/// taken, so turning one noise off leaves the others' streams unchanged).
pub fn gaussian(rng: &mut ChaCha8Rng, std: f64) -> f64 {
    if std == 0.0 {
        0.0
    } else {
        let z: f64 = StandardNormal.sample(rng);
        std * z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<f64> = (0..4)
            .map(|_| gaussian(&mut stream(7, Stream::Dynamics), 1.0))
            .collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]), "same seed, same draw");
        let mut d = stream(7, Stream::Dynamics);
        let mut o = stream(7, Stream::Observation);
        assert_ne!(gaussian(&mut d, 1.0), gaussian(&mut o, 1.0));
    }

    #[test]
    fn zero_std_takes_no_draw() {
        let mut a = stream(1, Stream::Dynamics);
        let mut b = stream(1, Stream::Dynamics);
        assert_eq!(gaussian(&mut a, 0.0), 0.0);
        assert_eq!(gaussian(&mut a, 1.0), gaussian(&mut b, 1.0));
    }

    #[test]
    fn derived_seeds_differ() {
        let s: std::collections::BTreeSet<u64> = (0..1000).map(|i| derive_seed(42, i)).collect();
        assert_eq!(s.len(), 1000);
    }
}
