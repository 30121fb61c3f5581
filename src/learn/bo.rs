//! Bayesian optimisation as a lifetime learner (SPEC §5.1).
//!
//! A [`BoLearner`] first evaluates its seeds in the given order (the Darwinian genome, the
//! Lamarckian inherited samples, or generation 0's random genome), then asks the GP + UCB
//! acquisition for one suggestion per trial until the budget is spent. The GP is fit only on
//! this lifetime's told trials, never on a parent's fitness values.
//!
//! Determinism and resume: suggestion `i` draws only from `seed::rng(seed::child(rng_seed, i))`
//! and depends only on the told trials before it, so [`BoLearner::restore`] from stored trials
//! continues exactly as the uninterrupted learner would.

use super::acquisition::{self, LbfgsbStarts, Polish, Ucb, Unconverged};
use super::gp::Gp;
use super::{Learner, Seed, Trial, TrialKind};
use crate::exit::{Exit, ExitClass};
use crate::seed;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// BO settings; every field has the SPEC default, so a scenario may set any one alone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoConfig {
    /// Trials per lifetime, seeds included.
    pub trials: usize,
    /// Matérn 5/2 length scale (fixed: no hyper-parameter fitting).
    pub length_scale: f64,
    /// Initial diagonal jitter (raised ×100 only if the Cholesky factorisation fails).
    pub alpha: f64,
    /// UCB exploration weight κ in `μ + κσ`.
    pub kappa: f64,
    /// Uniform random candidates scored per suggestion.
    pub candidates: usize,
    /// Random L-BFGS-B starts per suggestion, besides the best candidate.
    pub restarts: usize,
    /// Where L-BFGS-B starts (default `best-and-random`; the authors' bayes_opt
    /// `random-only`). Left out of the canonical text at its default, as is the next field.
    #[serde(skip_serializing_if = "is_default")]
    pub lbfgsb_starts: LbfgsbStarts,
    /// What happens to an L-BFGS-B run that does not converge (default `keep`; the authors'
    /// bayes_opt with scipy's finite differences `drop`).
    #[serde(skip_serializing_if = "is_default")]
    pub lbfgsb_unconverged: Unconverged,
}

/// Whether a value is its type's default (for `skip_serializing_if`).
fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

impl Default for BoConfig {
    fn default() -> Self {
        BoConfig {
            trials: 50,
            length_scale: 10.0,
            alpha: 1e-10,
            kappa: 3.0,
            candidates: 10_000,
            restarts: 1,
            lbfgsb_starts: LbfgsbStarts::BestAndRandom,
            lbfgsb_unconverged: Unconverged::Keep,
        }
    }
}

/// Most random candidates per suggestion: 100 times the default. A typo beyond it would make
/// one suggestion take hours (they are drawn and scored per trial).
pub const MAX_CANDIDATES: usize = 1_000_000;
/// Most L-BFGS-B restarts per suggestion, for the same reason.
pub const MAX_RESTARTS: usize = 1_000;

impl BoConfig {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), BoError> {
        let bad = |field: &'static str, value: String, valid: &str| {
            Err(BoError::Config {
                field,
                value,
                valid: valid.to_string(),
            })
        };
        if self.trials == 0 {
            return bad("trials", "0".into(), "at least 1");
        }
        if !(self.length_scale.is_finite() && self.length_scale > 0.0) {
            return bad(
                "length_scale",
                self.length_scale.to_string(),
                "a positive finite number",
            );
        }
        if !(self.alpha.is_finite() && self.alpha > 0.0) {
            return bad("alpha", self.alpha.to_string(), "a positive finite number");
        }
        if !(self.kappa.is_finite() && self.kappa >= 0.0) {
            return bad(
                "kappa",
                self.kappa.to_string(),
                "a non-negative finite number",
            );
        }
        if !(1..=MAX_CANDIDATES).contains(&self.candidates) {
            return bad(
                "candidates",
                self.candidates.to_string(),
                &format!("1 to {MAX_CANDIDATES} (100 times the default)"),
            );
        }
        if self.restarts > MAX_RESTARTS {
            return bad(
                "restarts",
                self.restarts.to_string(),
                &format!("0 to {MAX_RESTARTS} (each is one L-BFGS-B run per suggestion)"),
            );
        }
        Ok(())
    }
}

/// Why a BO learner could not be built.
#[derive(Debug, Error, PartialEq)]
pub enum BoError {
    /// A configuration field out of range.
    #[error("bo.{field} = {value} is invalid; it must be {valid}")]
    Config {
        /// The field name.
        field: &'static str,
        /// Its value.
        value: String,
        /// What is valid.
        valid: String,
    },
    /// A genome dimension of 0.
    #[error("the genome dimension is 0; BO needs at least 1 parameter")]
    ZeroDimension,
    /// A seed genome of the wrong length.
    #[error("seed {index} has {got} parameters; the genome has {dim}")]
    SeedLength {
        /// Seed index.
        index: usize,
        /// Its length.
        got: usize,
        /// The genome dimension.
        dim: usize,
    },
    /// A seed coordinate outside `[-1, 1]` or not finite.
    #[error("seed {index} has parameter {param} = {value}; parameters must lie in [-1, 1]")]
    SeedOutOfBox {
        /// Seed index.
        index: usize,
        /// Coordinate index.
        param: usize,
        /// The value.
        value: f64,
    },
    /// A seed whose kind is neither initial nor inherited.
    #[error("seed {index} has kind {kind:?}; seeds are initial or inherited")]
    SeedKind {
        /// Seed index.
        index: usize,
        /// Its kind.
        kind: TrialKind,
    },
    /// Stored trials that are not what this learner would have produced.
    #[error("stored trial {position} does not fit this learner: {why}")]
    Restore {
        /// Position in the stored list.
        position: usize,
        /// What is wrong.
        why: String,
    },
}

/// A BO configuration or seed that does not fit: the user's input.
impl ExitClass for BoError {
    fn exit_class(&self) -> Exit {
        Exit::Usage
    }
}

/// A Bayesian-optimisation lifetime learner.
#[derive(Clone, Debug)]
pub struct BoLearner {
    config: BoConfig,
    dim: usize,
    /// Seeds to evaluate first, already cut to the trial budget.
    seeds: Vec<Seed>,
    rng_seed: u64,
    /// Told trials, then at most one asked but untold trial (fitness `None`) at the end.
    trials: Vec<Trial>,
}

impl BoLearner {
    /// A learner over `[-1, 1]^dim` that evaluates `seeds` first (only the first
    /// `config.trials` of them if there are more), then suggestions. `rng_seed` is the robot's
    /// learning stream (`seed::derive(.., Purpose::Learning)`).
    pub fn new(
        config: BoConfig,
        dim: usize,
        mut seeds: Vec<Seed>,
        rng_seed: u64,
    ) -> Result<Self, BoError> {
        config.validate()?;
        if dim == 0 {
            return Err(BoError::ZeroDimension);
        }
        for (index, s) in seeds.iter().enumerate() {
            if s.genome.len() != dim {
                return Err(BoError::SeedLength {
                    index,
                    got: s.genome.len(),
                    dim,
                });
            }
            if let Some((param, &value)) = s
                .genome
                .iter()
                .enumerate()
                .find(|(_, v)| !(-1.0..=1.0).contains(*v))
            {
                return Err(BoError::SeedOutOfBox {
                    index,
                    param,
                    value,
                });
            }
            if !matches!(s.kind, TrialKind::Initial | TrialKind::Inherited) {
                return Err(BoError::SeedKind {
                    index,
                    kind: s.kind,
                });
            }
        }
        seeds.truncate(config.trials);
        Ok(BoLearner {
            config,
            dim,
            seeds,
            rng_seed,
            trials: Vec::new(),
        })
    }

    /// Rebuilds a learner after a crash from the trials stored so far; it then continues
    /// exactly as the uninterrupted learner. Told trials must come first; a trailing untold
    /// trial is dropped and re-derived by the next `ask`. Seed trials are checked against
    /// `seeds`; stored suggestions are trusted (recomputing them would cost a suggestion each).
    pub fn restore(
        config: BoConfig,
        dim: usize,
        seeds: Vec<Seed>,
        rng_seed: u64,
        done_trials: &[Trial],
    ) -> Result<Self, BoError> {
        let mut learner = BoLearner::new(config, dim, seeds, rng_seed)?;
        let told = done_trials
            .iter()
            .position(|t| t.fitness.is_none())
            .unwrap_or(done_trials.len());
        if let Some(p) = done_trials[told..].iter().position(|t| t.fitness.is_some()) {
            return Err(BoError::Restore {
                position: told + p,
                why: format!("it is told but trial {told} before it is not"),
            });
        }
        if told > learner.config.trials {
            return Err(BoError::Restore {
                position: learner.config.trials,
                why: format!("the budget is {} trials", learner.config.trials),
            });
        }
        for (position, t) in done_trials[..told].iter().enumerate() {
            let fail = |why: String| Err(BoError::Restore { position, why });
            if t.index != position {
                return fail(format!("its index is {}", t.index));
            }
            if t.genome.len() != dim {
                return fail(format!("it has {} parameters, not {dim}", t.genome.len()));
            }
            match learner.seeds.get(position) {
                Some(s) => {
                    if s.kind != t.kind || s.source != t.source || s.genome != t.genome {
                        return fail("it differs from seed of the same index".into());
                    }
                }
                None => {
                    if t.kind != TrialKind::Suggested {
                        return fail(format!("kind {:?} where a suggestion is due", t.kind));
                    }
                }
            }
        }
        learner.trials = done_trials[..told].to_vec();
        Ok(learner)
    }

    /// The settings.
    pub fn config(&self) -> &BoConfig {
        &self.config
    }

    /// The next trial's genome: the seed of that index, or a suggestion.
    fn next_trial(&self) -> Trial {
        let index = self.trials.len();
        if let Some(s) = self.seeds.get(index) {
            return Trial {
                index,
                kind: s.kind,
                source: s.source,
                genome: s.genome.clone(),
                fitness: None,
            };
        }
        Trial {
            index,
            kind: TrialKind::Suggested,
            source: None,
            genome: self.suggest(index),
            fitness: None,
        }
    }

    /// The acquisition maximiser given the told trials, drawing from trial `index`'s stream.
    ///
    /// Non-finite fitnesses (which an episode should never produce) are left out of the GP
    /// rather than poisoning it; with no usable trial the suggestion is a uniform random point.
    fn suggest(&self, index: usize) -> Vec<f64> {
        let mut rng = seed::rng(seed::child(self.rng_seed, index as u64));
        let (points, targets): (Vec<Vec<f64>>, Vec<f64>) = self
            .trials
            .iter()
            .filter_map(|t| {
                t.fitness
                    .filter(|f| f.is_finite())
                    .map(|f| (t.genome.clone(), f))
            })
            .unzip();
        let gp = if points.is_empty() {
            None
        } else {
            // Cannot fail: points are validated, targets finite, and the jitter ladder ends in
            // a factorisation; fall back to a random point rather than abort a run if it did.
            Gp::fit(
                &points,
                &targets,
                self.config.length_scale,
                self.config.alpha,
            )
            .ok()
        };
        match gp {
            Some(gp) => {
                let ucb = Ucb::new(&gp, self.config.kappa);
                let polish = Polish {
                    starts: self.config.lbfgsb_starts,
                    unconverged: self.config.lbfgsb_unconverged,
                };
                acquisition::maximise_with(
                    &ucb,
                    self.config.candidates,
                    self.config.restarts,
                    polish,
                    &mut rng,
                )
                .x
            }
            None => {
                let mut x = vec![0.0; self.dim];
                acquisition::uniform_box(&mut rng, &mut x);
                x
            }
        }
    }
}

impl Learner for BoLearner {
    fn ask(&mut self) -> Option<Trial> {
        if let Some(last) = self.trials.last()
            && last.fitness.is_none()
        {
            return Some(last.clone());
        }
        if self.trials.len() >= self.config.trials {
            return None;
        }
        let t = self.next_trial();
        self.trials.push(t.clone());
        Some(t)
    }

    /// Records `fitness` for the outstanding trial (asking first if `tell` came without
    /// `ask`); does nothing once the budget is spent.
    fn tell(&mut self, fitness: f64) {
        if self.ask().is_none() {
            return;
        }
        if let Some(last) = self.trials.last_mut() {
            last.fitness = Some(fitness);
        }
    }

    fn trials(&self) -> &[Trial] {
        &self.trials
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> BoConfig {
        BoConfig {
            trials: 6,
            candidates: 200,
            length_scale: 1.0,
            ..BoConfig::default()
        }
    }

    #[test]
    fn defaults_follow_the_spec_and_single_fields_deserialise() {
        let c = BoConfig::default();
        assert_eq!(
            (
                c.trials,
                c.length_scale,
                c.alpha,
                c.kappa,
                c.candidates,
                c.restarts
            ),
            (50, 10.0, 1e-10, 3.0, 10_000, 1)
        );
        let c: BoConfig = serde_json::from_str(r#"{"kappa": 2.5}"#).unwrap();
        assert_eq!(c.kappa, 2.5);
        assert_eq!(c.trials, 50);
    }

    #[test]
    fn bad_settings_and_seeds_are_errors_naming_the_value() {
        let c = BoConfig {
            length_scale: -1.0,
            ..BoConfig::default()
        };
        let e = BoLearner::new(c, 3, vec![], 1).unwrap_err();
        assert!(e.to_string().contains("length_scale = -1"), "{e}");
        let seed = Seed {
            genome: vec![0.0, 1.5, 0.0],
            kind: TrialKind::Initial,
            source: None,
        };
        let e = BoLearner::new(small(), 3, vec![seed], 1).unwrap_err();
        assert!(e.to_string().contains("parameter 1 = 1.5"), "{e}");
        assert_eq!(
            BoLearner::new(small(), 0, vec![], 1).unwrap_err(),
            BoError::ZeroDimension
        );
    }

    #[test]
    fn ask_twice_returns_the_same_trial_and_the_budget_ends_it() {
        let mut l = BoLearner::new(small(), 2, vec![], 5).unwrap();
        for i in 0..6 {
            let a = l.ask().unwrap();
            let b = l.ask().unwrap();
            assert_eq!(a, b);
            assert_eq!(a.index, i);
            assert_eq!(a.kind, TrialKind::Suggested);
            l.tell(-(a.genome[0] - 0.3).powi(2));
        }
        assert!(l.ask().is_none());
        assert_eq!(l.trials().len(), 6);
        assert!(l.trials().iter().all(|t| t.fitness.is_some()));
    }

    #[test]
    fn more_seeds_than_trials_evaluates_only_the_first() {
        let seeds: Vec<Seed> = (0..9)
            .map(|i| Seed {
                genome: vec![i as f64 / 10.0; 2],
                kind: TrialKind::Inherited,
                source: Some(i),
            })
            .collect();
        let mut l = BoLearner::new(small(), 2, seeds, 5).unwrap();
        while let Some(t) = l.ask() {
            l.tell(t.genome[0]);
        }
        let src: Vec<_> = l.trials().iter().map(|t| t.source).collect();
        assert_eq!(src, (0..6).map(Some).collect::<Vec<_>>());
    }
}
