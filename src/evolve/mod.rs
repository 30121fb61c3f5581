//! The evolution engine (SPEC §6, ARCHITECTURE): one [`supervisor`] per run, all runs of an
//! experiment concurrent in one process; one [`robot`] actor per robot; CPU work on the
//! bounded [`pool`]; every result written through the single-writer lineage store.

pub mod inheritance;
pub mod lineage;
pub mod pool;
pub mod robot;
pub mod selection;
pub mod supervisor;

use crate::body::Body;
use crate::learn::Trial;
use crate::scenario::{Scenario, Task};
use lineage::Lineage;
use pool::ComputePool;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use thiserror::Error;
use tokio::sync::Semaphore;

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

/// A robot of a finished generation, as the next generation needs it.
#[derive(Clone, Debug, PartialEq)]
pub struct Member {
    /// Robot row id.
    pub id: i64,
    /// Slot in its generation.
    pub slot: usize,
    /// Body.
    pub body: Body,
    /// Own genome (generation 0 and Darwinian robots).
    pub genome: Option<Vec<f64>>,
    /// Fitness (best trial).
    pub fitness: f64,
    /// Before-learning fitness.
    pub before_fitness: f64,
    /// Every trial, with fitness.
    pub trials: Vec<Trial>,
}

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
    /// Nanoseconds spent in compute jobs, summed over threads.
    pub compute_ns: Arc<AtomicU64>,
}

/// What one run's supervisor works with.
pub struct RunContext {
    /// The scenario.
    pub scenario: Arc<Scenario>,
    /// This run's condition and repetition.
    pub task: Task,
    /// Row id of the run.
    pub run_id: i64,
    /// The store.
    pub lineage: Lineage,
    /// Where CPU work runs.
    pub pool: ComputePool,
    /// Robots in flight across the process.
    pub lifetimes: Arc<Semaphore>,
    /// Set by Ctrl-C / SIGTERM: stop between trials.
    pub cancel: Arc<AtomicBool>,
}

/// How an experiment ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Every run reached its last generation.
    Finished,
    /// Cancelled; the store holds every finished robot and the runs can be resumed.
    Interrupted,
}

/// Runs (or resumes) the given tasks of a scenario concurrently.
pub async fn run_tasks(
    scenario: Arc<Scenario>,
    tasks: Vec<Task>,
    lineage: Lineage,
    threads: usize,
    cancel: Arc<AtomicBool>,
    progress: Arc<Progress>,
) -> Result<Outcome, EvolveError> {
    let pool = ComputePool::new(threads, progress.compute_ns.clone());
    let lifetimes = Arc::new(Semaphore::new(2 * pool.threads()));
    let mut contexts = Vec::new();
    for task in tasks {
        let Some(run_id) = lineage.open_run(&scenario, &task).await? else {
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
            cancel: cancel.clone(),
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
        let status = match &r {
            Ok(true) => crate::store::RunState::Finished,
            _ => crate::store::RunState::Interrupted,
        };
        match r {
            Ok(true) => {}
            Ok(false) => outcome = Outcome::Interrupted,
            Err(e) => {
                // Stop the other runs between trials; what they finished stays stored.
                cancel.store(true, Ordering::Relaxed);
                first_error.get_or_insert(e);
            }
        }
        if let Some(id) = run_id
            && let Err(e) = lineage.set_status(id, status).await
        {
            cancel.store(true, Ordering::Relaxed);
            first_error.get_or_insert(e);
        }
    }
    lineage.flush().await?;
    match first_error {
        Some(e) => Err(e),
        None => Ok(outcome),
    }
}
