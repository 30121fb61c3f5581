//! Speed of the soft-voxel world: microseconds per simulation step and milliseconds per
//! 500-step episode driven by a random-genome brain through [`episode::run`], for a filled
//! 5×5 body on flat and rugged ground and for random bodies on rugged ground.
//!
//! Everything is seeded, so two runs time the same work; the figures still vary with machine
//! load, which is why they are reported, never asserted.
//!
//! It also reports the world's validity figures (docs/WORLD.md): creep of constant actions,
//! mirror handedness and landscape roughness, over random bodies drawn from seeds no test uses.

use super::validity::{self, CreepFigures, LandscapeFigures, MirrorFigures};
use crate::body::Body;
use crate::brain::{Brain, param_count};
use crate::episode::{self, EpisodeSpec};
use crate::seed;
use crate::terrain::{RuggedProfile, Terrain};
use crate::world::World;
use rand::RngExt;
use serde::Serialize;
use std::time::Instant;

/// The filled, mixed 5×5 body timed in the first two figures: every type in every row.
pub const FILLED_BODY: &str = "13241/24132/31423/42314/14243";
/// Seed of the rugged profile, genomes, actions and random bodies.
pub const SEED: u64 = 2026;
/// Seed of the creep measure's bodies.
pub const CREEP_SEED: u64 = 1010;
/// Seed of the mirror and landscape measures' bodies.
pub const CONTROLLER_BODY_SEED: u64 = 1011;
/// Seed of the mirror measure's clock-only controllers.
pub const MIRROR_SEED: u64 = 1012;
/// Seeds of the landscape measure's genomes and noise.
pub const LANDSCAPE_SEEDS: [u64; 2] = [1013, 1014];

/// Timings of one configuration.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct StepFigures {
    /// Microseconds per simulation step (`World::step` alone, actions changed every 5 steps).
    pub step_us: f64,
    /// Milliseconds per 500-step episode, brain and sensing included.
    pub episode_ms: f64,
}

/// The world's benchmark figures.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct WorldFigures {
    /// Filled 5×5 body on flat ground.
    pub flat_filled: StepFigures,
    /// Creep of constant actions (random bodies × 3 actions, 500 steps, flat ground).
    pub creep: CreepFigures,
    /// Mirror handedness of clock-only controllers.
    pub mirror: MirrorFigures,
    /// Landscape roughness: rank correlations at σ = 0.01, 0.1, 0.3.
    pub landscape: LandscapeFigures,
    /// The same body on a rugged profile.
    pub rugged_filled: StepFigures,
    /// Mean over random valid bodies on the rugged profile.
    pub rugged_random: StepFigures,
}

/// Times one body on one terrain: `step_us` over one episode's steps with random actions,
/// `episode_ms` over one full episode with a random-genome brain.
fn time_body(body: &Body, terrain: &Terrain, rng: &mut rand_chacha::ChaCha8Rng) -> StepFigures {
    let spec = EpisodeSpec::default();
    let mut world = World::new(body, terrain, &spec.world);
    let mut actions = vec![1.0f32; world.actuator_count()];
    let mut stepping = 0.0f64;
    for t in 0..spec.steps {
        if t % spec.control_every == 0 {
            for a in actions.iter_mut() {
                *a = rng.random_range(0.6..1.6);
            }
            world.set_actions(&actions);
        }
        let start = Instant::now();
        world.step();
        stepping += start.elapsed().as_secs_f64();
    }
    let genome: Vec<f64> = (0..param_count(spec.inputs()))
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let mut brain = Brain::decode(&genome, spec.inputs()).expect("genome is in the box");
    let start = Instant::now();
    let fitness = episode::run(body, terrain, &spec, &mut brain, None);
    let episode_s = start.elapsed().as_secs_f64();
    std::hint::black_box(fitness);
    StepFigures {
        step_us: stepping * 1e6 / spec.steps as f64,
        episode_ms: episode_s * 1e3,
    }
}

/// Measures the three configurations and the validity figures; `random_bodies` is how many
/// random bodies the last timing and each validity figure use (100 in `lamarck bench`).
pub fn figures(random_bodies: usize) -> WorldFigures {
    let mut rng = seed::rng(SEED);
    let filled = Body::parse(FILLED_BODY).expect("FILLED_BODY is valid");
    let rugged = Terrain::Rugged(RuggedProfile::random(&mut rng));
    // One untimed episode first, so page faults and cold caches land outside the figures.
    let _ = time_body(&filled, &Terrain::Flat, &mut rng);
    let flat_filled = time_body(&filled, &Terrain::Flat, &mut rng);
    let rugged_filled = time_body(&filled, &rugged, &mut rng);
    let mut sum = StepFigures {
        step_us: 0.0,
        episode_ms: 0.0,
    };
    for _ in 0..random_bodies {
        let body = Body::random(&mut rng);
        let f = time_body(&body, &rugged, &mut rng);
        sum.step_us += f.step_us;
        sum.episode_ms += f.episode_ms;
    }
    let n = random_bodies.max(1) as f64;
    let controlled = validity::random_bodies(random_bodies, CONTROLLER_BODY_SEED);
    WorldFigures {
        flat_filled,
        creep: validity::creep(&validity::random_bodies(random_bodies, CREEP_SEED)),
        mirror: validity::mirror(&controlled, MIRROR_SEED),
        landscape: validity::landscape(&controlled, &LANDSCAPE_SEEDS),
        rugged_filled,
        rugged_random: StepFigures {
            step_us: sum.step_us / n,
            episode_ms: sum.episode_ms / n,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Prints the figures; run with
    /// `cargo test --release --lib bench::world -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn print_figures() {
        let f = figures(100);
        println!("{}", serde_json::to_string_pretty(&f).unwrap());
    }

    #[test]
    fn validity_figures_are_those_of_the_documented_seeds_and_within_bounds() {
        let f = figures(4);
        // The bench's figures are the validity measures of its seeds, not some other sample.
        let bodies = validity::random_bodies(4, CREEP_SEED);
        assert_eq!(f.creep, validity::creep(&bodies));
        let controlled = validity::random_bodies(4, CONTROLLER_BODY_SEED);
        // At least one episode moved far enough to count (else the quantiles are NaN and the
        // comparison below says nothing).
        assert!(f.mirror.episodes > 0, "{:?}", f.mirror);
        assert_eq!(f.mirror, validity::mirror(&controlled, MIRROR_SEED));
        // Four bodies are too few for bounds on the mirror and landscape figures (Spearman over
        // four values is 0.2 to 1.0 here): the mirror's are pinned over 60 bodies in
        // tests/world_physics.rs, the landscape's 100-body figures are docs/WORLD.md's (its
        // print test); this checks the figures are the documented seeds'.
        assert_eq!(
            f.landscape.per_seed,
            LANDSCAPE_SEEDS
                .map(|s| validity::landscape_correlations(&controlled, s))
                .to_vec()
        );
        // Late creep (steps 250-500) of these four bodies: world version 1 had a median of
        // 0.39 and a maximum of 0.74 voxels here, version 2 0.0095 and 0.072.
        assert!(f.creep.late_median_voxels < 0.05, "{:?}", f.creep);
        assert!(f.creep.late_max_voxels < 0.2, "{:?}", f.creep);
        assert!(f.creep.p90_voxels <= f.creep.max_voxels);
        let json = serde_json::to_value(&f).unwrap();
        for key in ["median_voxels", "p90_voxels", "max_voxels"] {
            assert!(json["creep"][key].is_number(), "world.creep.{key}: {json}");
        }
        for key in ["sigma_0_01", "sigma_0_1", "sigma_0_3"] {
            assert!(json["landscape"][key].is_number(), "world.landscape.{key}");
        }
        assert!(json["mirror"].get("median_rel").is_some());
        assert!(json["mirror"].get("p90_rel").is_some());
    }
}
