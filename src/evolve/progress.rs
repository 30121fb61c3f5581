//! Counters that the running experiment updates and the CLI shows.

use std::sync::Arc;
use std::sync::atomic::AtomicU64;

/// Counters the CLI turns into a progress bar.
#[derive(Debug, Default)]
pub struct Progress {
    /// Robots finished in this process.
    pub robots_done: AtomicU64,
    /// Robots read back from the store instead of run.
    pub robots_skipped: AtomicU64,
    /// Trials finished in this process.
    pub trials_done: Arc<AtomicU64>,
    /// Generations finished in this process (summed over runs).
    pub generations_done: AtomicU64,
    /// Robots of the whole experiment.
    pub robots_total: AtomicU64,
    /// Runs asked for (finished ones included).
    pub runs_total: AtomicU64,
    /// Runs finished, in this process or before it (found finished in the store).
    pub runs_finished: AtomicU64,
    /// Nanoseconds spent in compute jobs, summed over threads.
    pub compute_ns: Arc<AtomicU64>,
}
