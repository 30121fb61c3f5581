//! The robot actor: one robot's lifetime learning, driven trial by trial on the compute pool.
//!
//! The actor owns its learner; for each trial it moves the learner into a compute job (one
//! [`driver::step`]: ask, evaluate, tell) and takes it back, so no state is shared between
//! threads and the actor can stop between trials when the run is cancelled.

use super::pool::ComputePool;
use crate::body::Body;
use crate::learn::{Lifetime, Seed, Trial, TrialKind, best_of, driver};
use crate::scenario::{LearnerKind, Scenario};
use crate::shutdown::Shutdown;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// Everything a robot actor needs: plain owned data, so the boundary could cross machines.
#[derive(Clone, Debug)]
pub struct RobotOrder {
    /// Generation.
    pub generation: usize,
    /// Slot in the population.
    pub slot: usize,
    /// The body.
    pub body: Body,
    /// The robot's own genome, if it has one (generation 0, Darwinian).
    pub genome: Option<Vec<f64>>,
    /// What its learner starts from.
    pub seeds: Vec<Seed>,
    /// Which learner.
    pub learner: LearnerKind,
    /// The robot's learning seed.
    pub seed: u64,
    /// Body, terrain and episode settings of its lifetime.
    pub life: Lifetime,
}

/// A finished robot.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RobotReport {
    /// Slot in the population.
    pub slot: usize,
    /// Every trial with its fitness.
    pub trials: Vec<Trial>,
    /// Best trial fitness.
    pub fitness: f64,
    /// Before-learning fitness (SPEC §5).
    pub before_fitness: f64,
}

/// Before-learning fitness (SPEC §5): the best inherited trial when there are any (Lamarckian),
/// else trial 0 (Darwinian trial 0, generation 0, the first RL episode).
pub fn before_fitness(trials: &[Trial]) -> f64 {
    before_learning_trial(trials)
        .and_then(|t| t.fitness)
        .unwrap_or(f64::NAN)
}

/// The trial whose fitness is the before-learning fitness: the best inherited trial with a
/// fitness (the earliest among equals), else trial 0. `lamarck audit --before` re-simulates it.
pub fn before_learning_trial(trials: &[Trial]) -> Option<&Trial> {
    best_of(trials.iter().filter(|t| t.kind == TrialKind::Inherited)).or_else(|| trials.first())
}

/// Lives one robot's lifetime. Returns `None` when a shutdown is requested before it finishes (its
/// partial work is dropped: resume re-runs it from its seed).
pub async fn live(
    order: RobotOrder,
    scenario: Arc<Scenario>,
    pool: ComputePool,
    shutdown: Shutdown,
    trials_done: Arc<AtomicU64>,
) -> Option<RobotReport> {
    // Cannot fail: the scenario was validated, seeds are in-box genomes of the body's brain
    // (one for DDPG), and a body always has an actuator. Should it, stopping the run beats
    // storing a lifetime that was not the configured one.
    let mut learner = driver::build(
        &scenario.learner(order.learner),
        &order.life,
        order.seeds,
        order.seed,
    )
    .unwrap_or_else(|e| {
        panic!(
            "robot {} of generation {}: {e}",
            order.slot, order.generation
        )
    });
    let life = Arc::new(order.life);
    loop {
        if shutdown.is_requested() {
            return None;
        }
        let life = life.clone();
        let (back, more) = pool
            .run(move || {
                let told = driver::step(&mut *learner, &life, None).is_some();
                (learner, told)
            })
            .await;
        learner = back;
        if !more {
            break;
        }
        trials_done.fetch_add(1, Ordering::Relaxed);
    }
    let trials = learner.trials().to_vec();
    let fitness = learner
        .best()
        .and_then(|t| t.fitness)
        .unwrap_or(f64::NEG_INFINITY);
    Some(RobotReport {
        slot: order.slot,
        before_fitness: before_fitness(&trials),
        trials,
        fitness,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(index: usize, kind: TrialKind, fitness: f64) -> Trial {
        Trial {
            index,
            kind,
            source: None,
            genome: vec![],
            fitness: Some(fitness),
        }
    }

    #[test]
    fn the_before_learning_trial_is_the_best_inherited_one_else_trial_0() {
        use TrialKind::*;
        let lamarckian = [
            trial(0, Inherited, 3.0),
            trial(1, Inherited, 5.0),
            trial(2, Inherited, 5.0),
            trial(3, Suggested, 9.0),
        ];
        let t = before_learning_trial(&lamarckian).unwrap();
        assert_eq!(
            t.index, 1,
            "the earliest of the best inherited, not the best trial"
        );
        assert_eq!(before_fitness(&lamarckian), 5.0);
        let darwinian = [trial(0, Initial, -1.0), trial(1, Suggested, 4.0)];
        assert_eq!(before_learning_trial(&darwinian).unwrap().index, 0);
        assert_eq!(before_fitness(&darwinian), -1.0);
        assert!(before_learning_trial(&[]).is_none() && before_fitness(&[]).is_nan());
    }
}
