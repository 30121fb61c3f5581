//! Runs the tasks of a scenario: one supervisor per run, all concurrent in one process, on one
//! compute pool and one store writer; every run's status recorded however it ends.

use super::error::EvolveError;
use super::lineage::Lineage;
use super::pool::ComputePool;
use super::progress::Progress;
use super::schedule::PrioritySemaphore;
use super::supervisor::{self, RunContext};
use crate::scenario::{Scenario, Task};
use crate::shutdown::Shutdown;
use std::sync::Arc;
use std::sync::atomic::Ordering;

/// How an experiment ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Every run reached its last generation.
    Finished,
    /// Cancelled; the store holds every finished robot and the runs can be resumed.
    Interrupted,
}

/// Runs (or resumes) the given tasks of a scenario concurrently, until they finish or `shutdown`
/// is requested (by a signal, or here when one run fails, to stop the others between trials).
pub async fn run_tasks(
    scenario: Arc<Scenario>,
    tasks: Vec<Task>,
    lineage: Lineage,
    threads: usize,
    shutdown: Shutdown,
    progress: Arc<Progress>,
) -> Result<Outcome, EvolveError> {
    let pool = ComputePool::new(threads, progress.compute_ns.clone());
    // Lowest run ids first, so runs finish in order (see `schedule`).
    let permits = 2 * pool.threads();
    let lifetimes = PrioritySemaphore::new(permits);
    let runs = PrioritySemaphore::new(super::schedule::active_runs(permits));
    let mut contexts = Vec::new();
    for task in tasks {
        progress.runs_total.fetch_add(1, Ordering::Relaxed);
        let Some(run_id) = lineage.open_run(&scenario, &task).await? else {
            progress.runs_finished.fetch_add(1, Ordering::Relaxed);
            continue; // finished already
        };
        progress.robots_total.fetch_add(
            (scenario.evolution.generations * scenario.evolution.population) as u64,
            Ordering::Relaxed,
        );
        contexts.push(Arc::new(RunContext {
            scenario: scenario.clone(),
            task,
            run_id,
            lineage: lineage.clone(),
            pool: pool.clone(),
            lifetimes: lifetimes.clone(),
            runs: runs.clone(),
            shutdown: shutdown.clone(),
        }));
    }
    let mut set = tokio::task::JoinSet::new();
    for ctx in contexts {
        let progress = progress.clone();
        set.spawn(async move {
            let r = supervisor::supervise(ctx.clone(), progress).await;
            (ctx, r)
        });
    }
    let mut outcome = Outcome::Finished;
    let mut first_error = None;
    // Every run is joined and its status recorded even after a failure (a full disk, a
    // panicked actor): the first error is returned, and each run is left resumable.
    while let Some(joined) = set.join_next().await {
        let (run_id, r) = match joined {
            Ok((ctx, r)) => (Some(ctx.run_id), r),
            Err(e) => (None, Err(EvolveError::Actor(e.to_string()))),
        };
        if let Some(id) = run_id {
            progress.run_ended(id);
        }
        let status = match &r {
            Ok(true) => crate::store::RunState::Finished,
            _ => crate::store::RunState::Interrupted,
        };
        match r {
            Ok(true) => {
                progress.runs_finished.fetch_add(1, Ordering::Relaxed);
            }
            Ok(false) => outcome = Outcome::Interrupted,
            Err(e) => {
                // Stop the other runs between trials; what they finished stays stored.
                shutdown.request();
                first_error.get_or_insert(e);
            }
        }
        if let Some(id) = run_id
            && let Err(e) = lineage.set_status(id, status).await
        {
            shutdown.request();
            first_error.get_or_insert(e);
        }
    }
    lineage.flush().await?;
    match first_error {
        Some(e) => Err(e),
        None => Ok(outcome),
    }
}
