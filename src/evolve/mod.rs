//! The evolution engine (SPEC §6, ARCHITECTURE): one [`supervisor`] per run, all runs of an
//! experiment concurrent in one process; one [`robot`] actor per robot; CPU work on the
//! bounded [`pool`]; every result written through the single-writer lineage store.

mod environment;
mod error;
mod experiment;
pub(crate) mod inheritance;
pub(crate) mod lineage;
mod member;
pub(crate) mod pool;
mod progress;
pub(crate) mod robot;
mod schedule;
mod selection;
mod supervisor;

pub use error::EvolveError;
pub use experiment::{Outcome, run_tasks};
pub use inheritance::{mutate_genome, random_genome};
pub use lineage::{Lineage, canonical_text, scenario_hash};
pub use member::Member;
pub use pool::{ComputePool, MAX_THREADS};
pub use progress::{Progress, RunProgress};
