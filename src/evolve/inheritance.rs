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
        (_, None) => inherit_best(parent_trials, inherited_count(learner, samples)),
    }
}

/// How many of a parent's trials a Lamarckian offspring inherits: BO its `samples` best, DDPG
/// the start parameters of its best episode.
fn inherited_count(learner: LearnerKind, samples: usize) -> usize {
    match learner {
        LearnerKind::Bo => samples,
        LearnerKind::Rl => 1,
    }
}

/// What of a finished robot's lifetime its offspring can still receive: the trials
/// [`offspring_seeds`] would take from it, for a Lamarckian run; none for a Darwinian run
/// (offspring start from a mutated copy of the genome, which the member keeps anyway).
///
/// Why: a parent generation is held in memory until the next one is finished. Keeping every
/// trial was 100 robots × 50 trials × P genes × 8 bytes ≈ 13 MB per run (what grew with every
/// run started, issue 13); keeping what can be inherited is at most `samples` genomes per
/// robot, and `offspring_seeds` gives the same seeds from it (re-picking the best distinct
/// trials among the best distinct trials picks them all, in the same order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Heritage {
    /// The run's inheritance.
    pub inheritance: Inheritance,
    /// The run's learner.
    pub learner: LearnerKind,
    /// How many trials a Lamarckian BO offspring inherits.
    pub samples: usize,
}

impl Heritage {
    /// The trials of `trials` to keep, in the order [`inherit_best`] picks them.
    pub fn keep(&self, trials: &[Trial]) -> Vec<Trial> {
        match self.inheritance {
            Inheritance::Darwinian => Vec::new(),
            Inheritance::Lamarckian => {
                inherit_best(trials, inherited_count(self.learner, self.samples))
                    .into_iter()
                    .filter_map(|s| {
                        let i = s.source?;
                        trials.iter().find(|t| t.index == i).cloned()
                    })
                    .collect()
            }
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

    /// A lifetime with ties and repeated genomes, the cases where re-picking could differ.
    fn lifetime() -> Vec<Trial> {
        let mut rng = seed::rng(11);
        (0..50)
            .map(|i| Trial {
                index: i,
                kind: TrialKind::Suggested,
                source: None,
                // Genomes repeat every 7 trials, fitness values every 5.
                genome: random_genome(4, &mut seed::rng(i as u64 % 7)),
                fitness: Some(f64::from(rng.random_range(0..5u8))),
            })
            .collect()
    }

    #[test]
    fn offspring_of_the_heritable_trials_get_the_seeds_of_the_whole_lifetime() {
        let trials = lifetime();
        for learner in [LearnerKind::Bo, LearnerKind::Rl] {
            for samples in [1, 3, 8, 60] {
                let all = offspring_seeds(Inheritance::Lamarckian, learner, None, &trials, samples);
                let kept = Heritage {
                    inheritance: Inheritance::Lamarckian,
                    learner,
                    samples,
                }
                .keep(&trials);
                assert!(kept.len() <= samples, "{learner:?} {samples}");
                let from_kept =
                    offspring_seeds(Inheritance::Lamarckian, learner, None, &kept, samples);
                assert_eq!(from_kept, all, "{learner:?} {samples}");
                assert!(!all.is_empty());
            }
        }
        let darwinian = Heritage {
            inheritance: Inheritance::Darwinian,
            learner: LearnerKind::Bo,
            samples: 8,
        };
        assert!(darwinian.keep(&trials).is_empty());
    }
}
