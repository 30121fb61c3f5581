//! The compute pool: CPU work (episodes, BO suggestions, DDPG updates) runs on blocking
//! threads, at most `threads` jobs at once, never on the async workers, so actors, the store
//! and signal handling stay responsive however loaded the machine is.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;
use tokio::sync::Semaphore;

/// A bounded pool of blocking compute threads; cheap to clone.
#[derive(Clone)]
pub struct ComputePool {
    /// One permit per job allowed to run at once. Tokio's semaphore is FIFO-fair, so robots
    /// take turns trial by trial instead of one robot starving the others.
    permits: Arc<Semaphore>,
    threads: usize,
    /// Nanoseconds spent inside jobs, summed over threads: with the wall time it gives the
    /// share of the machine that actors, the store and scheduling cost.
    busy_ns: Arc<AtomicU64>,
}

impl ComputePool {
    /// A pool running at most `threads` jobs at once (at least 1).
    pub fn new(threads: usize, busy_ns: Arc<AtomicU64>) -> ComputePool {
        let threads = threads.max(1);
        ComputePool {
            permits: Arc::new(Semaphore::new(threads)),
            threads,
            busy_ns,
        }
    }

    /// Jobs that may run at once.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `job` on a blocking thread once a permit is free and returns its result.
    pub async fn run<F, R>(&self, job: F) -> R
    where
        F: FnOnce() -> R + Send + 'static,
        R: Send + 'static,
    {
        let permit = self
            .permits
            .clone()
            .acquire_owned()
            .await
            .expect("the pool's semaphore is never closed");
        let busy = self.busy_ns.clone();
        let out = tokio::task::spawn_blocking(move || {
            let t = Instant::now();
            let out = job();
            busy.fetch_add(t.elapsed().as_nanos() as u64, Ordering::Relaxed);
            drop(permit);
            out
        })
        .await;
        match out {
            Ok(r) => r,
            Err(e) => std::panic::resume_unwind(e.into_panic()),
        }
    }
}
