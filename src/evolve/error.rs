//! Why a run could not go on.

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
    /// A robot actor panicked.
    #[error("a robot actor failed: {0}")]
    Actor(String),
}

impl EvolveError {
    /// Whether the error is the user's input (exit code 2): a database that cannot be used, or
    /// one holding another scenario; anything else (a full disk, a failed actor) is a runtime
    /// failure after which the run resumes.
    pub fn is_usage(&self) -> bool {
        match self {
            EvolveError::Store(e) => e.is_usage(),
            EvolveError::Mismatch(_) => true,
            EvolveError::Actor(_) => false,
        }
    }
}
