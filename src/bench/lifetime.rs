//! One robot's whole lifetime (50 trials × 500 steps) for the filled 5×5 body on rugged
//! ground, with BO and with DDPG, and the share of it spent in physics.
//!
//! Both lifetimes run through the learners' own driver ([`driver::live`]), as in a run. The
//! physics share is measured the same way for both: the genomes the lifetime tried are re-run
//! afterwards as plain episodes. For BO that is exactly the episodes it ran (what is left is
//! the GP and the acquisition); for DDPG, whose learning runs inside its episodes, it is the
//! physics (and brain) part of the same 50 episodes.

use crate::body::Body;
use crate::episode::EpisodeSpec;
use crate::evolve::inheritance::random_genome;
use crate::learn::bo::BoConfig;
use crate::learn::ddpg::DdpgConfig;
use crate::learn::{LearnerSpec, Lifetime, Seed, TrialKind, driver};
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
    /// Wall time of plain episodes of the BO lifetime's trial genomes, seconds.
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
    let p = crate::brain::param_count(life.spec.inputs());
    let start = Seed {
        genome: random_genome(p, &mut seed::rng(12)),
        kind: TrialKind::Initial,
        source: None,
    };
    let (bo_s, bo_physics_s) = lifetime(
        &LearnerSpec::Bo(BoConfig::default()),
        &life,
        start.clone(),
        13,
    );
    let (rl_s, rl_physics_s) = lifetime(&LearnerSpec::Rl(DdpgConfig::default()), &life, start, 14);
    LifetimeFigures {
        bo_s,
        bo_physics_share: (bo_physics_s / bo_s).min(1.0),
        rl_s,
        rl_physics_share: (rl_physics_s / rl_s).min(1.0),
        bo_physics_s,
        rl_physics_s,
    }
}

/// Wall time of one lifetime and of plain episodes of its trial genomes, seconds.
fn lifetime(spec: &LearnerSpec, life: &Lifetime, start: Seed, rng_seed: u64) -> (f64, f64) {
    let t = Instant::now();
    let mut learner =
        driver::build(spec, life, vec![start], rng_seed).expect("default settings, in-box genome");
    let trials = driver::live(&mut *learner, life);
    let total = t.elapsed().as_secs_f64();
    let t = Instant::now();
    for trial in &trials {
        std::hint::black_box(life.evaluate(&trial.genome));
    }
    (total, t.elapsed().as_secs_f64())
}
