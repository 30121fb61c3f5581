//! Why a run could not go on.

use crate::exit::{Exit, ExitClass};
use thiserror::Error;

/// Why a run could not go on.
#[derive(Debug, Error)]
pub enum EvolveError {
    /// The lineage store failed.
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
    /// The database holds something this scenario cannot continue.
    #[error("{0}")]
    Mismatch(String),
    /// The database's runs were simulated in another world version: continuing them here
    /// would mix two worlds in one run.
    #[error(
        "{path}: its runs were simulated by world version {stored}, but this build simulates \
         world version {current}; continuing them would mix two worlds in one run. Resume it \
         with the build that wrote it, or run the scenario into a new database (reading \
         commands still work on this one)"
    )]
    OtherWorld {
        /// The database.
        path: std::path::PathBuf,
        /// Its world version.
        stored: u32,
        /// This build's.
        current: u32,
    },
    /// A robot actor panicked.
    #[error("a robot actor failed: {0}")]
    Actor(String),
}

/// The user's input: a database that cannot be used, or one holding another scenario; anything
/// else (a full disk, a failed actor) is a runtime failure after which the run resumes.
impl ExitClass for EvolveError {
    fn exit_class(&self) -> Exit {
        match self {
            EvolveError::Store(e) => e.exit_class(),
            EvolveError::Mismatch(_) | EvolveError::OtherWorld { .. } => Exit::Usage,
            EvolveError::Actor(_) => Exit::Runtime,
        }
    }
}
