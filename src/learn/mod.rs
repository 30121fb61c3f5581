//! Lifetime learning (SPEC §5) behind one ask/tell interface, stepped one trial at a time by
//! one driver ([`driver`]).
//!
//! A learner is a state machine stepped from outside (as in argmin and egobox): `ask` names the
//! next trial, the caller has it evaluated (`evaluate`, on the compute pool), then `tell`s the
//! fitness. Evaluation is a learner method because a DDPG trial *is* learning: its updates
//! happen inside the episode, through the episode's per-control-step callback. For BO it is a
//! plain episode of the trial's genome.
//!
//! Nobody outside this module writes that loop or picks a learner type: the CLI, the robot
//! actor, the benchmarks and `lamarck replay` all go through [`driver::build`],
//! [`driver::restore`], [`driver::step`] and [`driver::rerun`], so a trial is evaluated by the
//! same code whether it is being learned, benchmarked or re-simulated for a picture.

pub mod acquisition;
pub mod bo;
pub mod calibrate;
pub mod ddpg;
pub mod driver;
pub mod gp;
mod matrix;
mod nn;

pub use driver::{LearnError, LearnerSpec, live};

use crate::body::Body;
use crate::brain::{Brain, GenomeError};
use crate::episode::{self, EpisodeSpec};
use crate::terrain::Terrain;
use crate::world::World;
use serde::{Deserialize, Serialize};

/// Where a trial's genome came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrialKind {
    /// The robot's own genome: a random one in generation 0, or the Darwinian genome.
    Initial,
    /// A parent's learned sample, re-evaluated on this body (Lamarckian).
    Inherited,
    /// Proposed by the acquisition function (BO).
    Suggested,
    /// One DDPG episode; the genome is the actor at the episode's start.
    Episode,
}

impl TrialKind {
    /// The name stored in the database.
    pub fn as_str(self) -> &'static str {
        match self {
            TrialKind::Initial => "initial",
            TrialKind::Inherited => "inherited",
            TrialKind::Suggested => "suggested",
            TrialKind::Episode => "episode",
        }
    }

    /// Parses a stored name.
    pub fn parse(s: &str) -> Option<TrialKind> {
        Some(match s {
            "initial" => TrialKind::Initial,
            "inherited" => TrialKind::Inherited,
            "suggested" => TrialKind::Suggested,
            "episode" => TrialKind::Episode,
            _ => return None,
        })
    }
}

/// A genome to start from, with where it came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Seed {
    /// The genome in `[-1, 1]^P`.
    pub genome: Vec<f64>,
    /// `Initial` or `Inherited`.
    pub kind: TrialKind,
    /// For inherited seeds: the index of the parent's trial it copies.
    pub source: Option<usize>,
}

/// One trial of a robot's lifetime.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// 0-based index within the lifetime.
    pub index: usize,
    /// Where the genome came from.
    pub kind: TrialKind,
    /// For inherited trials: the parent's trial index.
    pub source: Option<usize>,
    /// The evaluated genome (for DDPG: the actor at the start of the episode).
    pub genome: Vec<f64>,
    /// The fitness, once told.
    pub fitness: Option<f64>,
}

/// What a robot lives in: its body, the generation's terrain and the episode settings.
#[derive(Clone, Debug)]
pub struct Lifetime {
    /// The robot's body.
    pub body: Body,
    /// The generation's ground.
    pub terrain: Terrain,
    /// Episode settings, including the goal direction and sensor.
    pub spec: EpisodeSpec,
}

/// Watches an episode: called with the world after it is built and after every simulation
/// step (not only at control steps, so a replay can render any frame interval).
pub type Observer<'a> = &'a mut dyn FnMut(&World);

impl Lifetime {
    /// Fitness of one fixed-genome episode of a genome a learner proposed.
    ///
    /// # Panics
    /// If the genome does not fit the brain: learners only propose genomes inside the box, of
    /// the length they were built for. Genomes read from elsewhere go through [`Lifetime::run`].
    pub fn evaluate(&self, genome: &[f64]) -> f64 {
        self.run(genome, None)
            .expect("learners only propose genomes inside the box")
    }

    /// Fitness of one fixed-genome episode, shown to `observer` if given; an error if the
    /// genome does not fit the brain (a stored genome can be anything).
    pub fn run(&self, genome: &[f64], observer: Option<Observer<'_>>) -> Result<f64, GenomeError> {
        let mut brain = Brain::decode(genome, self.spec.inputs())?;
        Ok(episode::run(
            &self.body,
            &self.terrain,
            &self.spec,
            &mut brain,
            observer,
        ))
    }
}

/// An ask/tell lifetime learner. Both learners keep one contract:
///
/// - `new` checks every input and returns a `thiserror` error naming the bad one; it never
///   panics.
/// - `ask` twice without `tell` returns the same trial; `None` once the budget is spent.
/// - `tell` without a pending `ask` asks first, then records the fitness for that trial (so
///   `tell` alone steps the learner, as the pure-optimiser tests do); once the budget is spent
///   it does nothing.
/// - `evaluate` takes the trial from the last `ask`; evaluating it again does not learn twice.
///
/// Callers step a learner with [`driver::step`] rather than calling these one by one.
pub trait Learner: Send {
    /// The next trial to evaluate, or `None` when the budget is spent. Calling `ask` twice
    /// without `tell` returns the same trial.
    fn ask(&mut self) -> Option<Trial>;
    /// Evaluates the trial from `ask` in `life` and returns its fitness, showing the episode to
    /// `observer` if given. BO runs one episode of the genome; DDPG runs one learning episode.
    fn evaluate(&mut self, trial: &Trial, life: &Lifetime, observer: Option<Observer<'_>>) -> f64 {
        life.run(&trial.genome, observer)
            .expect("learners only propose genomes inside the box")
    }
    /// Records the fitness of the trial from `ask`, asking first if no trial is pending; does
    /// nothing once the budget is spent.
    fn tell(&mut self, fitness: f64);
    /// Every trial so far; told ones have a fitness.
    fn trials(&self) -> &[Trial];
    /// The best told trial (earliest among equals).
    fn best(&self) -> Option<&Trial> {
        best_of(self.trials())
    }
}

/// The best trial with a fitness, the earliest among equals (of a lifetime, or of a filtered
/// part of it such as its inherited trials).
pub fn best_of<'a>(trials: impl IntoIterator<Item = &'a Trial>) -> Option<&'a Trial> {
    let mut best: Option<&Trial> = None;
    for t in trials {
        if let Some(f) = t.fitness
            && best.is_none_or(|b| f > b.fitness.unwrap_or(f64::NEG_INFINITY))
        {
            best = Some(t);
        }
    }
    best
}

/// Lamarckian handover (SPEC §5.1): the parent's `n` best trials by the parent's fitness
/// (earlier first among equals), exact duplicate genomes dropped, as inherited seeds.
pub fn inherit_best(parent: &[Trial], n: usize) -> Vec<Seed> {
    let mut order: Vec<&Trial> = parent.iter().filter(|t| t.fitness.is_some()).collect();
    order.sort_by(|a, b| {
        b.fitness
            .unwrap()
            .total_cmp(&a.fitness.unwrap())
            .then(a.index.cmp(&b.index))
    });
    let mut out: Vec<Seed> = Vec::with_capacity(n);
    for t in order {
        if out.len() == n {
            break;
        }
        if out.iter().any(|s| s.genome == t.genome) {
            continue;
        }
        out.push(Seed {
            genome: t.genome.clone(),
            kind: TrialKind::Inherited,
            source: Some(t.index),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(index: usize, g: f64, f: f64) -> Trial {
        Trial {
            index,
            kind: TrialKind::Suggested,
            source: None,
            genome: vec![g; 3],
            fitness: Some(f),
        }
    }

    #[test]
    fn inheritance_takes_the_best_in_fitness_order_without_duplicates() {
        let parent = vec![
            trial(0, 0.1, 1.0),
            trial(1, 0.2, 5.0),
            trial(2, 0.2, 5.0), // duplicate genome of trial 1
            trial(3, 0.3, 3.0),
            trial(4, 0.4, 5.0),
            trial(5, 0.5, -1.0),
        ];
        let seeds = inherit_best(&parent, 3);
        let src: Vec<usize> = seeds.iter().map(|s| s.source.unwrap()).collect();
        assert_eq!(src, vec![1, 4, 3]);
        assert!(seeds.iter().all(|s| s.kind == TrialKind::Inherited));
        assert_eq!(inherit_best(&parent, 8).len(), 5);
    }

    #[test]
    fn best_prefers_the_earliest_among_equals() {
        let t = vec![trial(0, 0.0, 2.0), trial(1, 0.1, 2.0), trial(2, 0.2, 1.0)];
        assert_eq!(best_of(&t).unwrap().index, 0);
    }
}
