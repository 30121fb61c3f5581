//! One driver for every lifetime: build a learner from its settings, restore one from stored
//! trials, step it one trial at a time, and re-run one stored trial.
//!
//! Why one: `lamarck learn`, the robot actor, the lifetime benchmark and `lamarck replay` each
//! used to write the ask/evaluate/tell loop and pick the learner type themselves, and the
//! replay re-implemented DDPG's evaluation (and its final-episode rule) to watch an episode.
//! Now the loop is [`step`], the choice of learner is [`build`] (or [`restore`]), and a replay
//! watches the very [`Learner::evaluate`] a lifetime runs, through its observer, so a picture
//! cannot drift from what was learned. As in argmin's executor, the learner is a state machine
//! and this module only drives it. A new learner setting is a field of [`BoConfig`] or
//! [`DdpgConfig`]; it reaches every caller through [`LearnerSpec`], and a new input of the
//! learners' constructors is added in [`build`] and [`restore`] only.

use super::bo::{BoConfig, BoError, BoLearner};
use super::ddpg::{DdpgConfig, DdpgError, DdpgLearner};
use super::{Learner, Lifetime, Observer, Seed, Trial, TrialKind};
use crate::brain::{GenomeError, param_count};
use crate::exit::{Exit, ExitClass};
use thiserror::Error;

/// Which learner a lifetime uses, with its settings.
#[derive(Clone, Debug, PartialEq)]
pub enum LearnerSpec {
    /// Bayesian optimisation (SPEC §5.1).
    Bo(BoConfig),
    /// DDPG reinforcement learning (SPEC §5.2).
    Rl(DdpgConfig),
}

impl LearnerSpec {
    /// Trials per lifetime.
    pub fn trials(&self) -> usize {
        match self {
            LearnerSpec::Bo(c) => c.trials,
            LearnerSpec::Rl(c) => c.episodes,
        }
    }

    /// Whether trial `index` is a plain episode of its stored genome, so that it re-runs on its
    /// own: every BO trial, and DDPG's final re-run of the best genome. Any other trial is a
    /// learning episode whose outcome depends on the trials before it.
    pub fn stands_alone(&self, index: usize) -> bool {
        match self {
            LearnerSpec::Bo(_) => true,
            LearnerSpec::Rl(c) => c.is_final(index),
        }
    }
}

/// Why a learner could not be built, restored or re-run.
#[derive(Debug, Error, PartialEq)]
pub enum LearnError {
    /// The BO learner refused its inputs.
    #[error(transparent)]
    Bo(#[from] BoError),
    /// The DDPG learner refused its inputs, or its re-run disagreed with the stored trials.
    #[error(transparent)]
    Ddpg(#[from] DdpgError),
    /// DDPG continues one actor, so it starts from one genome.
    #[error("a DDPG lifetime starts from exactly one seed genome, but {0} were given")]
    DdpgSeeds(usize),
    /// Re-running a trial that is not stored.
    #[error("there is no trial {index}: {stored} trials are stored")]
    NoTrial {
        /// The trial asked for.
        index: usize,
        /// How many are stored.
        stored: usize,
    },
    /// A stored genome that cannot drive the brain.
    #[error("trial {index}: {source}")]
    Genome {
        /// The trial.
        index: usize,
        /// What is wrong with its genome.
        source: GenomeError,
    },
    /// The learner restored from the earlier trials proposes another genome than the stored one.
    #[error(
        "re-running the lifetime up to trial {index} gave another genome than trial {index}'s stored one"
    )]
    GenomeMismatch {
        /// The trial.
        index: usize,
    },
}

/// A learner refusing its inputs, or a re-run disagreeing with the stored trials: the user's
/// input (a scenario, genome or database that does not fit).
impl ExitClass for LearnError {
    fn exit_class(&self) -> Exit {
        Exit::Usage
    }
}

/// A learner for the robot of `life` that starts from `seeds` (BO evaluates them first; DDPG
/// takes exactly one) and derives all its randomness from `rng_seed`. The genome dimension,
/// actuator count and inputs per actuator come from `life`, so they cannot disagree with the
/// episodes the learner will run. A fresh learner is one [`restore`]d from no trials, so the
/// two cannot drift apart.
pub fn build(
    spec: &LearnerSpec,
    life: &Lifetime,
    seeds: Vec<Seed>,
    rng_seed: u64,
) -> Result<Box<dyn Learner>, LearnError> {
    restore(spec, life, seeds, rng_seed, &[])
}

/// The learner [`build`] makes, continued from its stored trials (told ones first; a trailing
/// untold one is asked again). BO trusts stored suggestions and checks the rest; DDPG re-runs
/// every stored episode in `life` and checks each genome and fitness bit for bit, since its
/// critic and buffer are not stored.
pub fn restore(
    spec: &LearnerSpec,
    life: &Lifetime,
    seeds: Vec<Seed>,
    rng_seed: u64,
    stored: &[Trial],
) -> Result<Box<dyn Learner>, LearnError> {
    let inputs = life.spec.inputs();
    Ok(match spec {
        LearnerSpec::Bo(c) => Box::new(BoLearner::restore(
            c.clone(),
            param_count(inputs),
            seeds,
            rng_seed,
            stored,
        )?),
        LearnerSpec::Rl(c) => Box::new(DdpgLearner::restore(
            c.clone(),
            life.body.actuators().len(),
            inputs,
            one_seed(seeds)?,
            rng_seed,
            stored,
            life,
        )?),
    })
}

fn one_seed(mut seeds: Vec<Seed>) -> Result<Seed, LearnError> {
    match seeds.len() {
        1 => Ok(seeds.remove(0)),
        n => Err(LearnError::DdpgSeeds(n)),
    }
}

/// One trial: asks the learner, evaluates the trial in `life` (showing the episode to
/// `observer` if given), tells the fitness. Returns the told trial, or `None` once the budget
/// is spent.
pub fn step(
    learner: &mut dyn Learner,
    life: &Lifetime,
    observer: Option<Observer<'_>>,
) -> Option<Trial> {
    let mut trial = learner.ask()?;
    let fitness = learner.evaluate(&trial, life, observer);
    learner.tell(fitness);
    trial.fitness = Some(fitness);
    Some(trial)
}

/// Runs a learner's whole lifetime in this thread; returns its trials.
pub fn live(learner: &mut dyn Learner, life: &Lifetime) -> Vec<Trial> {
    while step(learner, life, None).is_some() {}
    learner.trials().to_vec()
}

/// The seeds a stored lifetime started from: its leading initial and inherited trials, which
/// both learners evaluate (or, for DDPG, start from) before anything they propose.
pub fn seeds_of(stored: &[Trial]) -> Vec<Seed> {
    stored
        .iter()
        .take_while(|t| matches!(t.kind, TrialKind::Initial | TrialKind::Inherited))
        .map(|t| Seed {
            genome: t.genome.clone(),
            kind: t.kind,
            source: t.source,
        })
        .collect()
}

/// How a stored trial was re-run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rerun {
    /// The re-run's fitness (equal to the stored one when the store is sound).
    pub fitness: f64,
    /// True for a learning episode, re-run by the learner after re-running every trial before
    /// it; false for a trial that stands alone (one plain episode of its genome).
    pub learning: bool,
}

/// Re-runs trial `index` of a stored lifetime exactly as the learner ran it, showing the
/// episode to `observer`. A trial that [stands alone](LearnerSpec::stands_alone) is one plain
/// episode of its genome; any other is evaluated by the learner [`restore`]d from the trials
/// before it (for DDPG, re-running and checking each), after checking that it proposes the
/// stored genome. `rng_seed` is the robot's learning seed.
pub fn rerun(
    spec: &LearnerSpec,
    life: &Lifetime,
    rng_seed: u64,
    stored: &[Trial],
    index: usize,
    observer: Option<Observer<'_>>,
) -> Result<Rerun, LearnError> {
    let trial = stored.get(index).ok_or(LearnError::NoTrial {
        index,
        stored: stored.len(),
    })?;
    if spec.stands_alone(index) {
        let fitness = life
            .run(&trial.genome, observer)
            .map_err(|source| LearnError::Genome { index, source })?;
        return Ok(Rerun {
            fitness,
            learning: false,
        });
    }
    let mut learner = restore(spec, life, seeds_of(stored), rng_seed, &stored[..index])?;
    let asked = learner
        .ask()
        .filter(|t| t.index == index && t.genome == trial.genome)
        .ok_or(LearnError::GenomeMismatch { index })?;
    Ok(Rerun {
        fitness: learner.evaluate(&asked, life, observer),
        learning: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::Body;
    use crate::brain::INPUTS;
    use crate::episode::EpisodeSpec;
    use crate::seed;
    use crate::terrain::Terrain;
    use rand::RngExt;

    /// Three actuators on two legs (as in tests/ddpg_learning.rs) and 20-step episodes: a DDPG
    /// episode is 4 transitions, so a whole lifetime here costs a few milliseconds.
    fn life() -> Lifetime {
        Lifetime {
            body: Body::parse("00000/00000/03330/01010/01010").unwrap(),
            terrain: Terrain::Flat,
            spec: EpisodeSpec {
                steps: 20,
                ..EpisodeSpec::default()
            },
        }
    }

    fn start() -> Seed {
        let mut rng = seed::rng(5);
        Seed {
            genome: (0..param_count(INPUTS))
                .map(|_| rng.random_range(-1.0..=1.0))
                .collect(),
            kind: TrialKind::Initial,
            source: None,
        }
    }

    fn specs() -> [LearnerSpec; 2] {
        [
            LearnerSpec::Bo(BoConfig {
                trials: 3,
                candidates: 50,
                ..BoConfig::default()
            }),
            LearnerSpec::Rl(DdpgConfig {
                episodes: 3,
                ..DdpgConfig::default()
            }),
        ]
    }

    #[test]
    fn step_tells_each_trial_in_turn_and_stops_at_the_budget() {
        let life = life();
        for spec in specs() {
            let mut l = build(&spec, &life, vec![start()], 9).unwrap();
            let mut told = Vec::new();
            while let Some(t) = step(&mut *l, &life, None) {
                told.push(t);
            }
            assert_eq!(told.len(), spec.trials(), "{spec:?}");
            assert_eq!(told, l.trials(), "{spec:?}");
            assert!(told.iter().all(|t| t.fitness.is_some_and(f64::is_finite)));
            assert!(step(&mut *l, &life, None).is_none());
        }
    }

    #[test]
    fn restore_from_any_prefix_continues_as_the_uninterrupted_lifetime() {
        let life = life();
        for spec in specs() {
            let full = live(&mut *build(&spec, &life, vec![start()], 9).unwrap(), &life);
            for told in 0..full.len() {
                let mut stored = full[..=told].to_vec();
                stored[told].fitness = None; // asked, not told, when interrupted
                let mut l = restore(&spec, &life, vec![start()], 9, &stored).unwrap();
                assert_eq!(l.trials(), &full[..told], "{spec:?} after {told}");
                assert_eq!(live(&mut *l, &life), full, "{spec:?} after {told}");
            }
        }
    }

    #[test]
    fn both_learners_keep_one_contract_for_tell_without_ask() {
        let life = life();
        for spec in specs() {
            let mut l = build(&spec, &life, vec![start()], 9).unwrap();
            l.tell(1.5);
            assert_eq!(l.trials().len(), 1, "{spec:?}");
            assert_eq!(l.trials()[0].kind, TrialKind::Initial, "{spec:?}");
            assert_eq!(l.trials()[0].fitness, Some(1.5), "{spec:?}");
            for _ in 1..spec.trials() + 2 {
                l.tell(0.5);
            }
            assert_eq!(
                l.trials().len(),
                spec.trials(),
                "{spec:?}: tell past the budget"
            );
            assert!(l.ask().is_none());
        }
    }

    #[test]
    fn bad_settings_and_seeds_are_errors_not_panics() {
        let life = life();
        let rl = LearnerSpec::Rl(DdpgConfig {
            episodes: 1,
            ..DdpgConfig::default()
        });
        let e = build(&rl, &life, vec![start()], 1).err().unwrap();
        assert!(e.to_string().starts_with("ddpg.episodes is 1"), "{e}");
        let [bo, rl] = specs();
        let e = build(&rl, &life, vec![start(), start()], 1).err().unwrap();
        assert_eq!(e, LearnError::DdpgSeeds(2));
        let e = build(&rl, &life, vec![], 1).err().unwrap();
        assert_eq!(e, LearnError::DdpgSeeds(0));
        let mut short = start();
        short.genome.pop();
        let e = build(&bo, &life, vec![short], 1).err().unwrap();
        assert!(
            matches!(e, LearnError::Bo(BoError::SeedLength { .. })),
            "{e}"
        );
    }

    #[test]
    fn rerun_reproduces_every_stored_trial_and_shows_each_simulation_step() {
        let life = life();
        for spec in specs() {
            let mut l = build(&spec, &life, vec![start()], 9).unwrap();
            let stored = live(&mut *l, &life);
            for (i, t) in stored.iter().enumerate() {
                let mut seen = 0;
                let r = rerun(&spec, &life, 9, &stored, i, Some(&mut |_| seen += 1)).unwrap();
                assert_eq!(
                    r.fitness.to_bits(),
                    t.fitness.unwrap().to_bits(),
                    "{spec:?} trial {i}"
                );
                assert_eq!(seen, life.spec.steps + 1, "after building and every step");
                let learning = matches!(spec, LearnerSpec::Rl(_)) && i + 1 < stored.len();
                assert_eq!(r.learning, learning, "{spec:?} trial {i}");
            }
            let e = rerun(&spec, &life, 9, &stored, stored.len(), None).unwrap_err();
            assert_eq!(
                e,
                LearnError::NoTrial {
                    index: 3,
                    stored: 3
                }
            );
        }
    }

    #[test]
    fn rerun_refuses_a_learning_episode_the_learner_would_not_have_run() {
        let life = life();
        let [_, rl] = specs();
        let mut l = build(&rl, &life, vec![start()], 9).unwrap();
        let mut stored = live(&mut *l, &life);
        stored[1].genome[0] = -stored[1].genome[0];
        let e = rerun(&rl, &life, 9, &stored, 1, None).unwrap_err();
        assert_eq!(e, LearnError::GenomeMismatch { index: 1 });
        // Another learning seed is another critic: episode 0 already re-runs differently.
        let e = rerun(&rl, &life, 10, &stored, 1, None).unwrap_err();
        assert!(
            matches!(
                e,
                LearnError::Ddpg(DdpgError::FitnessMismatch { index: 0, .. })
            ),
            "{e}"
        );
    }

    #[test]
    fn stored_seeds_are_the_leading_initial_and_inherited_trials() {
        let t = |index, kind| Trial {
            index,
            kind,
            source: None,
            genome: vec![index as f64],
            fitness: Some(0.0),
        };
        let stored = [
            t(0, TrialKind::Inherited),
            t(1, TrialKind::Inherited),
            t(2, TrialKind::Suggested),
            t(3, TrialKind::Inherited),
        ];
        let seeds = seeds_of(&stored);
        assert_eq!(seeds.len(), 2);
        assert_eq!(seeds[1].genome, vec![1.0]);
    }
}
