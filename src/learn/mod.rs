//! Lifetime learning (SPEC §5) behind one ask/tell interface that a robot actor drives one
//! trial at a time.
//!
//! A learner is a state machine stepped from outside (as in argmin and egobox): `ask` names the
//! next trial, the caller has it evaluated (`evaluate`, on the compute pool), then `tell`s the
//! fitness. Evaluation is a learner method because a DDPG trial *is* learning: its updates
//! happen inside the episode, through the episode's per-control-step callback. For BO it is a
//! plain episode of the trial's genome.

pub mod acquisition;
pub mod bo;
pub mod ddpg;
pub mod gp;
pub mod matrix;
pub mod nn;

use crate::body::Body;
use crate::episode::{self, EpisodeSpec};
use crate::terrain::Terrain;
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

impl Lifetime {
    /// Fitness of one fixed-genome episode.
    pub fn evaluate(&self, genome: &[f64]) -> f64 {
        episode::evaluate_genome(&self.body, &self.terrain, &self.spec, genome)
            .expect("learners only propose genomes inside the box")
    }
}

/// An ask/tell lifetime learner.
pub trait Learner: Send {
    /// The next trial to evaluate, or `None` when the budget is spent. Calling `ask` twice
    /// without `tell` returns the same trial.
    fn ask(&mut self) -> Option<Trial>;
    /// Evaluates the trial from `ask` in `life` and returns its fitness. BO runs one episode of
    /// the genome; DDPG runs one learning episode.
    fn evaluate(&mut self, trial: &Trial, life: &Lifetime) -> f64 {
        life.evaluate(&trial.genome)
    }
    /// Records the fitness of the trial from `ask`.
    fn tell(&mut self, fitness: f64);
    /// Every trial so far; told ones have a fitness.
    fn trials(&self) -> &[Trial];
    /// The best told trial (earliest among equals).
    fn best(&self) -> Option<&Trial> {
        best_of(self.trials())
    }
}

/// The best trial with a fitness, the earliest among equals.
pub fn best_of(trials: &[Trial]) -> Option<&Trial> {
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

/// Runs a learner's whole lifetime in this thread; returns its trials.
pub fn live(learner: &mut dyn Learner, life: &Lifetime) -> Vec<Trial> {
    while let Some(trial) = learner.ask() {
        let f = learner.evaluate(&trial, life);
        learner.tell(f);
    }
    learner.trials().to_vec()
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
