//! One robot's whole lifetime (50 trials × 500 steps) for the filled 5×5 body on rugged
//! ground, with BO and with DDPG, and the share of it spent in physics.
//!
//! The physics share is measured on the lifetime's own episodes: for BO, each trial's episode
//! is timed as it runs (what is left is the GP and the acquisition); for DDPG, whose learning
//! runs inside its episodes, the genomes it tried are re-run afterwards as plain episodes, which
//! is the physics (and brain) part of the same 50 episodes.

use crate::body::Body;
use crate::episode::EpisodeSpec;
use crate::evolve::inheritance::random_genome;
use crate::learn::bo::{BoConfig, BoLearner};
use crate::learn::ddpg::{DdpgConfig, DdpgLearner};
use crate::learn::{Learner, Lifetime, Seed, TrialKind, live};
use crate::seed;
use crate::terrain::{RuggedProfile, Terrain};
use serde::Serialize;
use std::time::Instant;

/// Figures of one learner's lifetime.
#[derive(Debug, Clone, Serialize)]
pub struct LifetimeFigures {
    /// Wall time of the BO lifetime, seconds.
    pub bo_s: f64,
    /// Share of the BO lifetime spent in physics (episodes), 0-1.
    pub bo_physics_share: f64,
    /// Wall time of the DDPG lifetime, seconds.
    pub rl_s: f64,
    /// Share of the DDPG lifetime spent in physics, 0-1.
    pub rl_physics_share: f64,
    /// Wall time of the BO lifetime's episodes, seconds.
    pub bo_physics_s: f64,
    /// Wall time of plain episodes of the DDPG lifetime's trial genomes, seconds.
    pub rl_physics_s: f64,
}

/// Measures both lifetimes once.
pub fn figures() -> LifetimeFigures {
    let body = Body::parse(super::world::FILLED_BODY).expect("a valid body");
    let terrain = Terrain::Rugged(RuggedProfile::random(&mut seed::rng(11)));
    let life = Lifetime {
        body,
        terrain,
        spec: EpisodeSpec::default(),
    };
    let inputs = life.spec.inputs();
    let p = crate::brain::param_count(inputs);
    let genome = random_genome(p, &mut seed::rng(12));
    let start = Seed {
        genome: genome.clone(),
        kind: TrialKind::Initial,
        source: None,
    };
    let t = Instant::now();
    let mut bo = BoLearner::new(BoConfig::default(), p, vec![start.clone()], 13)
        .expect("default settings and an in-box genome");
    let mut bo_physics_s = 0.0;
    while let Some(trial) = bo.ask() {
        let e = Instant::now();
        let f = bo.evaluate(&trial, &life);
        bo_physics_s += e.elapsed().as_secs_f64();
        bo.tell(f);
    }
    let bo_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let mut rl = DdpgLearner::new(
        DdpgConfig::default(),
        life.body.actuators().len(),
        inputs,
        start,
        14,
    );
    let trials = live(&mut rl as &mut dyn Learner, &life);
    let rl_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    for trial in &trials {
        std::hint::black_box(life.evaluate(&trial.genome));
    }
    let rl_physics_s = t.elapsed().as_secs_f64();

    LifetimeFigures {
        bo_s,
        bo_physics_share: bo_physics_s / bo_s,
        rl_s,
        rl_physics_share: (rl_physics_s / rl_s).min(1.0),
        bo_physics_s,
        rl_physics_s,
    }
}
