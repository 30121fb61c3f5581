//! A robot's DDPG lifetime behind the ask/tell [`Learner`] interface: the learning episodes,
//! the closing plain episode of the best start-of-episode actor, and the restore that re-runs
//! a stored lifetime.

use super::{Agent, DdpgConfig, DdpgError, LearningController};
use crate::brain::check_genome;
use crate::episode;
use crate::learn::{Learner, Lifetime, Observer, Seed, Trial, TrialKind, best_of};

/// A robot's DDPG lifetime behind the ask/tell [`Learner`] interface.
#[derive(Clone, Debug)]
pub struct DdpgLearner {
    config: DdpgConfig,
    start: Seed,
    agent: Agent,
    trials: Vec<Trial>,
    pending: Option<Trial>,
    /// The fitness of `pending` once evaluated, so evaluating it again does not learn twice.
    evaluated: Option<f64>,
}

impl DdpgLearner {
    /// A learner for a robot with `n_act` actuated voxels and `inputs` inputs each, starting
    /// from `start`, with every random stream derived from `rng_seed`. An error names a bad
    /// setting, a robot without actuators, an input count other than 30 or 31, or a start
    /// genome that does not fit the brain.
    pub fn new(
        config: DdpgConfig,
        n_act: usize,
        inputs: usize,
        start: Seed,
        rng_seed: u64,
    ) -> Result<DdpgLearner, DdpgError> {
        config
            .validate()
            .map_err(|(field, message)| DdpgError::Config { field, message })?;
        if n_act == 0 {
            return Err(DdpgError::NoActuators);
        }
        if inputs != crate::brain::INPUTS && inputs != crate::brain::INPUTS_WITH_SENSOR {
            return Err(DdpgError::Inputs(inputs));
        }
        check_genome(&start.genome, inputs)?;
        let agent = Agent::new(&config, n_act, inputs, &start.genome, rng_seed);
        Ok(DdpgLearner {
            config,
            start,
            agent,
            trials: Vec::new(),
            pending: None,
            evaluated: None,
        })
    }

    /// Rebuilds an unfinished lifetime by re-running its stored trials in `life` (told ones,
    /// in order; a trailing untold one is dropped and will be asked again). Fails if any
    /// re-run genome or fitness differs from the stored one in any bit.
    #[allow(clippy::too_many_arguments)]
    pub fn restore(
        config: DdpgConfig,
        n_act: usize,
        inputs: usize,
        start: Seed,
        rng_seed: u64,
        stored: &[Trial],
        life: &Lifetime,
    ) -> Result<DdpgLearner, DdpgError> {
        config
            .validate_for(life.spec.control_every)
            .map_err(|(field, message)| DdpgError::Config { field, message })?;
        let mut l = DdpgLearner::new(config, n_act, inputs, start, rng_seed)?;
        let told: Vec<&Trial> = stored.iter().take_while(|t| t.fitness.is_some()).collect();
        if told.len() > l.config.episodes {
            return Err(DdpgError::TooManyTrials {
                stored: told.len(),
                budget: l.config.episodes,
            });
        }
        for s in told {
            let t = l.ask().expect("within the budget");
            if t.genome != s.genome || t.kind != s.kind || t.index != s.index {
                return Err(DdpgError::GenomeMismatch { index: s.index });
            }
            let f = l.evaluate(&t, life, None);
            let stored = s.fitness.expect("told");
            if f.to_bits() != stored.to_bits() {
                return Err(DdpgError::FitnessMismatch {
                    index: s.index,
                    stored,
                    rerun: f,
                });
            }
            l.tell(f);
        }
        Ok(l)
    }

    /// The learning state (actor, critic, buffer).
    pub fn agent(&self) -> &Agent {
        &self.agent
    }

    fn is_final(&self, index: usize) -> bool {
        self.config.is_final(index)
    }
}

impl Learner for DdpgLearner {
    fn ask(&mut self) -> Option<Trial> {
        if let Some(p) = &self.pending {
            return Some(p.clone());
        }
        let index = self.trials.len();
        if index >= self.config.episodes {
            return None;
        }
        let trial = if self.is_final(index) {
            let best = best_of(&self.trials).expect("every earlier trial was told");
            Trial {
                index,
                kind: TrialKind::Episode,
                source: None,
                genome: best.genome.clone(),
                fitness: None,
            }
        } else if index == 0 {
            Trial {
                index,
                kind: self.start.kind,
                source: self.start.source,
                genome: self.start.genome.clone(),
                fitness: None,
            }
        } else {
            Trial {
                index,
                kind: TrialKind::Episode,
                source: None,
                genome: self.agent.genome_f64(),
                fitness: None,
            }
        };
        self.pending = Some(trial.clone());
        Some(trial)
    }

    /// Runs the asked trial: a learning episode, or for the last trial a plain episode of the
    /// best genome. Evaluating the same asked trial again returns the first result without
    /// learning twice (and without showing `observer` anything).
    ///
    /// # Panics
    /// Without a pending `ask`, or for a trial other than the asked one: a caller bug that
    /// [`crate::learn::driver::step`] cannot make.
    fn evaluate(&mut self, trial: &Trial, life: &Lifetime, observer: Option<Observer<'_>>) -> f64 {
        let pending = self
            .pending
            .as_ref()
            .expect("DdpgLearner::evaluate called without a pending ask");
        assert_eq!(
            pending.index, trial.index,
            "DdpgLearner::evaluate must get the trial from the last ask"
        );
        if let Some(f) = self.evaluated {
            return f;
        }
        let f = if self.is_final(trial.index) {
            life.run(&trial.genome, observer)
                .expect("the best genome so far was checked or learned inside the box")
        } else {
            let mut c = LearningController::new(&mut self.agent, self.config.transition_steps);
            episode::run(&life.body, &life.terrain, &life.spec, &mut c, observer)
        };
        self.evaluated = Some(f);
        f
    }

    /// Records `fitness` for the pending trial (asking first if `tell` came without `ask`, as
    /// BO does; the actor then has not learned in that trial); does nothing once the budget is
    /// spent.
    fn tell(&mut self, fitness: f64) {
        if self.pending.is_none() && self.ask().is_none() {
            return;
        }
        let mut t = self.pending.take().expect("ask just made one pending");
        t.fitness = Some(fitness);
        self.trials.push(t);
        self.evaluated = None;
    }

    fn trials(&self) -> &[Trial] {
        &self.trials
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brain::{INPUTS, param_count};

    #[test]
    fn bad_settings_are_rejected_with_their_name() {
        let seed = Seed {
            genome: vec![0.0; param_count(INPUTS)],
            kind: TrialKind::Initial,
            source: None,
        };
        let e = DdpgLearner::new(
            DdpgConfig {
                batch: 0,
                ..DdpgConfig::default()
            },
            2,
            INPUTS,
            seed.clone(),
            1,
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "ddpg.batch is 0, must be at least 1 transition"
        );
        let e = DdpgLearner::new(
            DdpgConfig {
                gamma: 1.5,
                ..DdpgConfig::default()
            },
            2,
            INPUTS,
            seed.clone(),
            1,
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("ddpg.gamma is 1.5, must be a number in [0, 1]"),
            "{e}"
        );
        let e = DdpgLearner::new(DdpgConfig::default(), 0, INPUTS, seed.clone(), 1).unwrap_err();
        assert_eq!(e, DdpgError::NoActuators);
        let e = DdpgLearner::new(DdpgConfig::default(), 2, 31, seed, 1).unwrap_err();
        assert!(matches!(e, DdpgError::Genome(_)), "{e}");
    }
}
