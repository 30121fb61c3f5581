//! Calibration of lifetime learning: one lifetime measured the way the authors' code was
//! measured in EvoGym (`../shared/calibration/`), so the two can be set side by side.
//!
//! Why a module of its own: whether a learner *learns* within one lifetime is not visible in
//! its trials alone. A DDPG trial's fitness is a learning episode, during which the actor
//! keeps moving, so a good episode may be a lucky moment of a drifting policy. What a
//! Lamarckian child inherits is a start-of-episode actor, so the measure that matters is the
//! *plain* (non-learning) fitness of the start actors late in the lifetime against the plain
//! fitness of the start genome: [`RlGain`]. For BO every trial is already a plain episode, and
//! the figure is the best fitness so far after a number of trials ([`best_so_far`]).

use super::{LearnError, LearnerSpec, Lifetime, Seed, Trial, best_of, driver};
use serde::Serialize;

/// Trial counts at which [`best_so_far`] is reported (the and the authors' table).
pub const CHECKPOINTS: [usize; 3] = [10, 25, 50];

/// How many late start-of-episode actors the RL gain averages: episodes 39-48 of a 50-episode
/// lifetime, the last ten learning episodes (episode 49 re-runs the best start genome).
pub const GAIN_WINDOW: usize = 10;

/// One measured lifetime.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Measured {
    /// Every trial, as the learner told it.
    pub trials: Vec<Trial>,
    /// Plain-episode fitness of each trial's genome (for RL the start-of-episode actor), in
    /// trial order; for BO equal to the trials' fitness, since a BO trial is a plain episode.
    pub plain: Vec<f64>,
}

/// Runs one lifetime of `spec` on `life` from `start` and measures the plain fitness of every
/// trial's genome (a deterministic world makes that one plain episode per RL trial; BO trials
/// are plain episodes already and are not re-run).
pub fn measure(
    spec: &LearnerSpec,
    life: &Lifetime,
    start: Seed,
    rng_seed: u64,
) -> Result<Measured, LearnError> {
    let mut learner = driver::build(spec, life, vec![start], rng_seed)?;
    let trials = driver::live(&mut *learner, life);
    let plain = trials
        .iter()
        .map(|t| plain_fitness(spec, life, t))
        .collect();
    Ok(Measured { trials, plain })
}

/// The plain-episode fitness of a told trial's genome: a BO trial is a plain episode already
/// (its own fitness), a DDPG trial's start-of-episode actor is run once without learning.
pub fn plain_fitness(spec: &LearnerSpec, life: &Lifetime, trial: &Trial) -> f64 {
    match spec {
        LearnerSpec::Bo(_) => trial.fitness.unwrap_or(f64::NAN),
        LearnerSpec::Rl(_) => life.evaluate(&trial.genome),
    }
}

/// The best trial fitness among the first `n` trials (all of them if fewer).
pub fn best_so_far(trials: &[Trial], n: usize) -> f64 {
    best_of(trials.iter().take(n))
        .and_then(|t| t.fitness)
        .unwrap_or(f64::NEG_INFINITY)
}

/// What one DDPG lifetime learned, in voxels of plain fitness.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RlGain {
    /// Plain fitness of the start genome (trial 0's actor).
    pub start: f64,
    /// Mean plain fitness of the start actors of the last [`GAIN_WINDOW`] learning episodes
    /// (episodes 39-48 of 50) minus `start`.
    pub gain: f64,
    /// The best learning episode's fitness (what the lifetime's fitness rests on).
    pub best_episode: f64,
}

impl RlGain {
    /// The gain of a measured DDPG lifetime: its last trial is the final re-run, the window the
    /// [`GAIN_WINDOW`] trials before it. `None` for a lifetime too short to have a window.
    pub fn of(m: &Measured) -> Option<RlGain> {
        let n = m.trials.len();
        if n < GAIN_WINDOW + 2 {
            return None;
        }
        let window = &m.plain[n - 1 - GAIN_WINDOW..n - 1];
        let late = window.iter().sum::<f64>() / GAIN_WINDOW as f64;
        Some(RlGain {
            start: m.plain[0],
            gain: late - m.plain[0],
            best_episode: best_so_far(&m.trials[..n - 1], n),
        })
    }
}

/// Mean, standard error of the mean and how many values are positive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MeanSe {
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation / √n (0 for one value).
    pub se: f64,
    /// Values above zero.
    pub positive: usize,
    /// Values.
    pub n: usize,
}

impl MeanSe {
    /// Of `xs` (NaN for an empty slice).
    pub fn of(xs: &[f64]) -> MeanSe {
        let n = xs.len();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let se = if n > 1 {
            let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            (var / n as f64).sqrt()
        } else {
            0.0
        };
        MeanSe {
            mean,
            se,
            positive: xs.iter().filter(|&&x| x > 0.0).count(),
            n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::TrialKind;

    fn trials(fs: &[f64]) -> Vec<Trial> {
        fs.iter()
            .enumerate()
            .map(|(i, &f)| Trial {
                index: i,
                kind: TrialKind::Episode,
                source: None,
                genome: vec![],
                fitness: Some(f),
            })
            .collect()
    }

    #[test]
    fn best_so_far_counts_only_the_first_n_trials() {
        let t = trials(&[1.0, 3.0, 2.0, 5.0]);
        assert_eq!(best_so_far(&t, 1), 1.0);
        assert_eq!(best_so_far(&t, 3), 3.0);
        assert_eq!(best_so_far(&t, 50), 5.0);
    }

    #[test]
    fn the_gain_averages_the_ten_start_actors_before_the_final_rerun() {
        // 14 trials: 0 is the start, 1-2 early, 3-12 the window, 13 the final re-run.
        let mut plain = vec![1.0, 9.0, 9.0];
        plain.extend((0..10).map(|i| 2.0 + i as f64)); // mean 6.5
        plain.push(100.0);
        let m = Measured {
            trials: trials(&[0.5, 7.0, 1.0, 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 50.0]),
            plain,
        };
        let g = RlGain::of(&m).unwrap();
        assert_eq!(g.start, 1.0);
        assert_eq!(g.gain, 5.5);
        assert_eq!(
            g.best_episode, 7.0,
            "the final re-run is not a learning episode"
        );
        let short = Measured {
            trials: trials(&[0.0; 5]),
            plain: vec![0.0; 5],
        };
        assert_eq!(RlGain::of(&short), None);
    }

    #[test]
    fn mean_se_of_known_values() {
        let s = MeanSe::of(&[1.0, 2.0, 3.0, -1.0]);
        assert_eq!(s.mean, 1.25);
        // sd = sqrt(((-.25)^2 + .75^2 + 1.75^2 + 2.25^2) / 3) = sqrt(8.75 / 3)
        assert!((s.se - (8.75f64 / 3.0).sqrt() / 2.0).abs() < 1e-12);
        assert_eq!((s.positive, s.n), (3, 4));
    }
}
