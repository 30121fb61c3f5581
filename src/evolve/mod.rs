//! The evolution engine (SPEC §6, ARCHITECTURE): one [`supervisor`] per run, all runs of an
//! experiment concurrent in one process; one [`robot`] actor per robot; CPU work on the
//! bounded [`pool`]; every result written through the single-writer lineage store.

pub mod environment;
mod error;
mod experiment;
pub mod inheritance;
pub mod lineage;
mod member;
pub mod pool;
mod progress;
pub mod robot;
pub mod schedule;
pub mod selection;
pub mod supervisor;

pub use error::EvolveError;
pub use experiment::{Outcome, run_tasks};
pub use member::Member;
pub use progress::{Progress, RunProgress};
