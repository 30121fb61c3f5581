//! lamarck: evolving voxel soft robots whose controllers learn during their lifetime, with
//! Lamarckian or Darwinian handover of what was learned (de Bruin, Glette, Ellefsen 2026).
//!
//! Modules follow the data flow of the study, each owning one concept:
//! `body` → `terrain` → `world` (rapier2d) → `brain` → `episode` → `learn` (BO, DDPG) →
//! `evolve` (actors) → `store` (SQLite lineage) ← `scenario`; `report` reads the store and
//! `serve` shows it in a browser. Beside them: `ids` (the row-id layout), `seed` (random
//! streams), `stats`, `bench`, `exit` (what an error means for the process) and `shutdown`
//! (the stop request that `run` and `serve` share).
#![warn(missing_docs)]

pub mod bench;
pub mod body;
pub mod brain;
pub mod episode;
pub mod evolve;
pub mod exit;
pub mod ids;
pub mod learn;
pub mod report;
pub mod scenario;
pub mod seed;
pub mod serve;
pub mod shutdown;
pub mod stats;
pub mod store;
pub mod terrain;
pub mod world;

// The types a caller starts from, at the crate root (as rapier re-exports its main types):
// a scenario to run, the store it writes, the robot's body, brain and world, and the errors
// with their exit classes. Everything else is reached through its module.
pub use body::{Body, BodyError};
pub use brain::{Brain, GenomeError};
pub use episode::EpisodeSpec;
pub use evolve::{EvolveError, Lineage, Outcome, Progress, run_tasks};
pub use exit::{Exit, ExitClass};
pub use learn::{LearnError, LearnerSpec};
pub use report::ReportError;
pub use scenario::{Condition, Scenario, ScenarioError, Task};
pub use serve::{ServeConfig, ServeError};
pub use shutdown::Shutdown;
pub use store::{Store, StoreError};
pub use terrain::Terrain;
pub use world::{World, WorldParams};
