//! Counter-based seeds (ARCHITECTURE "Determinism"): every random stream is derived from
//! `(run seed, generation, slot, purpose)`, so no result depends on thread count, scheduling
//! order or how far a previous, interrupted process got.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a random stream is used for; part of its derivation, so streams never overlap.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// The generation's environment (terrain profile).
    Environment = 1,
    /// Parent selection of a generation.
    Selection = 2,
    /// A robot's body: random body or mutation.
    Body = 3,
    /// A robot's initial genome or genome mutation.
    Genome = 4,
    /// A robot's lifetime learning.
    Learning = 5,
    /// Anything a tool outside evolution draws (benchmarks, analyses).
    Analysis = 6,
}

/// SplitMix64's finaliser: a bijective mix, so distinct inputs give distinct outputs.
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of one stream.
pub fn derive(run_seed: u64, generation: u64, slot: u64, purpose: Purpose) -> u64 {
    let mut h = mix(run_seed);
    h = mix(h ^ generation);
    h = mix(h ^ slot);
    mix(h ^ purpose as u64)
}

/// The slot a generation-wide stream is derived with; no robot has it (slots are below
/// [`crate::ids::MAX_INDEX`]).
pub const GENERATION_SLOT: u64 = u64::MAX;

/// The seed of a robot's stream, or with `shared` the one stream of its whole generation (the
/// authors' code hands every robot of a generation the same generator: scenario field
/// `learn.shared_generation_rng`).
pub fn derive_shared(
    run_seed: u64,
    generation: u64,
    slot: u64,
    purpose: Purpose,
    shared: bool,
) -> u64 {
    derive(
        run_seed,
        generation,
        if shared { GENERATION_SLOT } else { slot },
        purpose,
    )
}

/// A sub-seed of a seed, e.g. one per trial of a robot.
pub fn child(seed: u64, index: u64) -> u64 {
    mix(mix(seed) ^ index)
}

/// One standard normal draw (Box-Muller, one of the pair), for genome mutation and DDPG's
/// exploration noise: `rand` no longer ships distributions, and one formula does not justify
/// another crate.
pub fn standard_normal<R: rand::Rng + ?Sized>(rng: &mut R) -> f64 {
    use rand::RngExt;
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1], so ln is finite
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The RNG of one stream.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shared_stream_is_one_per_generation_and_no_robots() {
        let own = |slot| derive_shared(1, 2, slot, Purpose::Learning, false);
        let per_generation = |g, slot| derive_shared(1, g, slot, Purpose::Learning, true);
        assert_eq!(own(3), derive(1, 2, 3, Purpose::Learning));
        assert_eq!(per_generation(2, 0), per_generation(2, 99));
        assert_ne!(per_generation(2, 0), per_generation(3, 0));
        assert!((0..1000).all(|slot| own(slot) != per_generation(2, 0)));
        assert_ne!(
            per_generation(2, 0),
            derive_shared(1, 2, 0, Purpose::Genome, true),
            "purposes stay apart"
        );
    }

    #[test]
    fn streams_differ_by_every_coordinate() {
        let base = derive(1, 2, 3, Purpose::Body);
        assert_ne!(base, derive(2, 2, 3, Purpose::Body));
        assert_ne!(base, derive(1, 3, 3, Purpose::Body));
        assert_ne!(base, derive(1, 2, 4, Purpose::Body));
        assert_ne!(base, derive(1, 2, 3, Purpose::Genome));
        assert_eq!(base, derive(1, 2, 3, Purpose::Body));
        assert_ne!(child(base, 0), child(base, 1));
    }
}
