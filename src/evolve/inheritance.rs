//! What an offspring receives from its parent (SPEC §5-6): Darwinian offspring a mutated copy
//! of the parent's genome, Lamarckian offspring the parent's learned trials.

use crate::learn::{Seed, Trial, TrialKind, inherit_best};
use crate::scenario::{Inheritance, LearnerKind};
use rand::{Rng, RngExt};

/// A uniform random genome in `[-1, 1]^p` (generation 0).
pub fn random_genome<R: Rng + ?Sized>(p: usize, rng: &mut R) -> Vec<f64> {
    (0..p).map(|_| rng.random_range(-1.0..=1.0)).collect()
}

/// Darwinian genome mutation: Gaussian noise σ per gene, clipped to the box.
pub fn mutate_genome<R: Rng + ?Sized>(genome: &[f64], sigma: f64, rng: &mut R) -> Vec<f64> {
    genome
        .iter()
        .map(|&g| (g + sigma * crate::seed::standard_normal(rng)).clamp(-1.0, 1.0))
        .collect()
}

/// The starting seeds of an offspring's learner, from its own genome (Darwinian, generation 0)
/// or its parent's trials (Lamarckian): BO inherits the parent's `samples` best trials, DDPG
/// the start parameters of the parent's best episode.
pub fn offspring_seeds(
    inheritance: Inheritance,
    learner: LearnerKind,
    own_genome: Option<&[f64]>,
    parent_trials: &[Trial],
    samples: usize,
) -> Vec<Seed> {
    match (inheritance, own_genome) {
        (Inheritance::Darwinian, Some(g)) | (Inheritance::Lamarckian, Some(g)) => vec![Seed {
            genome: g.to_vec(),
            kind: TrialKind::Initial,
            source: None,
        }],
        (_, None) => {
            let n = match learner {
                LearnerKind::Bo => samples,
                LearnerKind::Rl => 1,
            };
            inherit_best(parent_trials, n)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed;

    #[test]
    fn genome_mutation_has_the_right_spread_and_stays_in_the_box() {
        let mut rng = seed::rng(3);
        let g = vec![0.0; 20_000];
        let m = mutate_genome(&g, 0.1, &mut rng);
        let mean = m.iter().sum::<f64>() / m.len() as f64;
        let sd = (m.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / m.len() as f64).sqrt();
        assert!(mean.abs() < 0.005, "{mean}");
        assert!((sd - 0.1).abs() < 0.003, "{sd}");
        let edge = mutate_genome(&vec![1.0; 1000], 0.5, &mut rng);
        assert!(edge.iter().all(|x| (-1.0..=1.0).contains(x)));
    }
}
