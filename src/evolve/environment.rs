//! The environment of each generation of a run (SPEC §4): rugged profiles that change between
//! generations with probability c per step, or flat ground whose goal flips every generation.
//! Derived from the run's environment seed alone, so every run of one repetition in one
//! environment family sees the same sequence (paired comparisons), and a resumed run
//! recomputes exactly what it stored.

use crate::episode::Goal;
use crate::scenario::{EnvironmentKind, Scenario, Task};
use crate::seed::{self, Purpose};
use crate::terrain::{RuggedProfile, Terrain};
use serde::{Deserialize, Serialize};

/// The environment of one generation: shared by every robot in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Environment {
    /// The ground.
    pub terrain: Terrain,
    /// The goal direction.
    pub goal: Goal,
}

/// The environments of generations `0..=generation`, computed from the run's environment seed
/// (cheap: a profile is 100 steps).
pub fn environments(scenario: &Scenario, task: &Task, upto: usize) -> Vec<Environment> {
    let c = &task.condition;
    let env_seed = scenario.environment_seed(c, task.repetition);
    let mut out: Vec<Environment> = Vec::with_capacity(upto + 1);
    for g in 0..=upto {
        let mut rng = seed::rng(seed::derive(env_seed, g as u64, 0, Purpose::Environment));
        let env = match c.environment {
            EnvironmentKind::Rugged => {
                let profile = match out.last() {
                    None => RuggedProfile::random_with(scenario.terrain.flat_start, &mut rng),
                    Some(Environment {
                        terrain: Terrain::Rugged(prev),
                        ..
                    }) => prev.changed_with(scenario.terrain.flat_start, c.change, &mut rng),
                    Some(_) => unreachable!("rugged runs only have rugged terrain"),
                };
                Environment {
                    terrain: Terrain::Rugged(profile),
                    goal: Goal::Right,
                }
            }
            EnvironmentKind::Bidirectional | EnvironmentKind::BidirectionalSensor => Environment {
                terrain: Terrain::Flat,
                goal: if g % 2 == 0 { Goal::Right } else { Goal::Left },
            },
        };
        out.push(env);
    }
    out
}
