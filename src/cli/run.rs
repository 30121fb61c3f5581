//! `lamarck run` and `lamarck resume`: drive an experiment into its database, with progress
//! and signal handling, and print the summary.

use super::common::{print_lines, runtime, threads_or_default};
use super::exit::{Interrupted, usage};
use super::{progress, tables};
use lamarck::evolve::{self, Lineage, Outcome, Progress};
use lamarck::scenario::{Scenario, Task};
use lamarck::shutdown::Shutdown;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// `lamarck run`'s arguments.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    /// SQLite database file; created if missing.
    #[arg(long, default_value = "lamarck.db")]
    db: PathBuf,
    /// Override the scenario's master seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Compute threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Run only this task of `lamarck tasks` (for job arrays).
    #[arg(long)]
    task_index: Option<usize>,
}

/// `lamarck resume`'s arguments.
#[derive(clap::Args)]
pub struct ResumeArgs {
    /// SQLite database file written by `lamarck run`.
    #[arg(long)]
    db: PathBuf,
    /// Compute threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

pub fn run(a: RunArgs) -> anyhow::Result<ExitCode> {
    let mut s = Scenario::load(&a.scenario)?;
    if let Some(seed) = a.seed {
        s.seed = seed;
    }
    let tasks = s.tasks();
    let tasks = match a.task_index {
        None => tasks,
        Some(i) => vec![tasks.get(i).cloned().ok_or_else(|| {
            usage(format!(
                "--task-index {i} is out of range: {} has tasks 0 to {}",
                a.scenario.display(),
                tasks.len() - 1
            ))
        })?],
    };
    let threads = threads_or_default(a.threads)?;
    runtime()?.block_on(async move {
        let lineage = Lineage::open(&a.db).await?;
        lineage.check_scenario(&s).await?;
        drive(lineage, s, tasks, &a.db, threads).await
    })
}

pub fn resume(a: ResumeArgs) -> anyhow::Result<ExitCode> {
    let threads = threads_or_default(a.threads)?;
    let db = a.db;
    runtime()?.block_on(async move {
        if !db.exists() {
            return Err(usage(format!(
                "database {} does not exist; start a run with `lamarck run SCENARIO --db {}`",
                db.display(),
                db.display()
            )));
        }
        // An empty file is no database yet: opening it to write would give it a schema, and
        // resume would then refuse it anyway for holding no runs.
        if std::fs::metadata(&db).is_ok_and(|m| m.is_file() && m.len() == 0) {
            return Err(usage(format!(
                "database {} is empty (0 bytes): it holds no run to resume; start one with \
                 `lamarck run SCENARIO --db {}`",
                db.display(),
                db.display()
            )));
        }
        let lineage = Lineage::open(&db).await?;
        let (scenario, tasks) = lineage.unfinished().await?;
        drive(lineage, scenario, tasks, &db, threads).await
    })
}

async fn drive(
    lineage: Lineage,
    scenario: Scenario,
    tasks: Vec<Task>,
    db: &Path,
    threads: usize,
) -> anyhow::Result<ExitCode> {
    let shutdown = Shutdown::new();
    let progress = Arc::new(Progress::default());
    // Robots stop between trials; the store is finished below.
    let signals = shutdown.on_signals(|| {
        eprintln!("\nstopping: finishing the store, unfinished robots will be re-run on resume ...")
    })?;
    let ticker = tokio::spawn(progress::show(progress.clone(), shutdown.clone()));
    let t0 = Instant::now();
    let n_tasks = tasks.len();
    let scenario = Arc::new(scenario);
    let outcome = evolve::run_tasks(
        scenario.clone(),
        tasks,
        lineage.clone(),
        threads,
        shutdown,
        progress.clone(),
    )
    .await;
    ticker.abort();
    signals.abort();
    lineage.flush().await?;
    eprintln!();
    let summary = tables::status_lines(lineage.store()).await;
    lineage.close().await;
    match outcome? {
        Outcome::Finished if progress.robots_total.load(Ordering::Relaxed) == 0 => {
            print_lines([format!(
                "nothing to do: the {n_tasks} run(s) asked for are already finished in {}",
                db.display()
            )])?;
            print_lines(summary?)?;
            Ok(ExitCode::SUCCESS)
        }
        Outcome::Finished => {
            let trials = progress.trials_done.load(Ordering::Relaxed);
            let secs = t0.elapsed().as_secs_f64();
            print_lines([format!(
                "finished {n_tasks} run(s) of {} in {:.1} s: {} robots, {} trials ({:.1} trials/s) on {threads} thread(s), {:.0} % busy",
                scenario.name,
                secs,
                progress.robots_done.load(Ordering::Relaxed),
                trials,
                trials as f64 / secs.max(1e-9),
                // Thread utilisation: time inside compute jobs over threads × wall time.
                100.0 * progress.compute_ns.load(Ordering::Relaxed) as f64
                    / 1e9
                    / (threads as f64 * secs.max(1e-9))
            )])?;
            print_lines(summary?)?;
            print_lines([format!("database: {}", db.display())])?;
            Ok(ExitCode::SUCCESS)
        }
        Outcome::Interrupted => Err(Interrupted {
            db: db.to_path_buf(),
        }
        .into()),
    }
}
