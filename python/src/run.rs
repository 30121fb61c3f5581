//! `lamarck.run`: runs or continues a scenario into a database as `lamarck run` does, with
//! the GIL released; Ctrl-C stops it the way SIGINT stops the CLI (robots stop between
//! trials, every finished robot is stored, the runs are marked interrupted and resume).

use crate::errors;
use lamarck::evolve::{self, Lineage, Outcome, Progress};
use lamarck::scenario::{Scenario, ScenarioError};
use lamarck::shutdown::Shutdown;
use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// How often the waiting Python thread looks for a signal (Ctrl-C) while the run computes.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Runs (or continues) every run of the scenario at `scenario` into the database at `db`
/// (created if missing), as `lamarck run SCENARIO --db DB` does. Returns a summary dict.
/// Ctrl-C (KeyboardInterrupt) stops it cleanly: every finished robot is stored, the
/// interrupted runs continue with the same call (or `lamarck resume --db DB`), and the
/// KeyboardInterrupt is raised once the store is closed.
#[pyfunction]
#[pyo3(signature = (scenario, db, threads = None, seed = None, task_index = None))]
pub fn run<'py>(
    py: Python<'py>,
    scenario: PathBuf,
    db: PathBuf,
    threads: Option<i64>,
    seed: Option<&Bound<'py, PyAny>>,
    task_index: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let threads = crate::args::threads(threads)?;
    let mut s = Scenario::load(&scenario).map_err(|e| match &e {
        ScenarioError::Read { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        _ => PyValueError::new_err(e.to_string()),
    })?;
    if let Some(seed) = seed {
        s.seed = crate::args::seed(seed)?;
    }
    let mut tasks = s.tasks();
    if let Some(i) = task_index {
        let n = tasks.len();
        tasks = vec![tasks.get(i).cloned().ok_or_else(|| {
            PyValueError::new_err(format!(
                "task_index {i} is out of range: {} has tasks 0 to {}",
                scenario.display(),
                n - 1
            ))
        })?];
    }
    let shutdown = Shutdown::new();
    let progress = Arc::new(Progress::default());
    let waiting = std::thread::current();
    let t0 = Instant::now();
    let worker = {
        let (shutdown, progress, db) = (shutdown.clone(), progress.clone(), db.clone());
        std::thread::spawn(move || {
            let outcome = (|| {
                let rt = tokio::runtime::Builder::new_multi_thread()
                    .worker_threads(2)
                    .enable_all()
                    .build()
                    .map_err(|e| {
                        errors::DatabaseError::new_err(format!(
                            "cannot start the run's runtime: {e}"
                        ))
                    });
                let rt = match rt {
                    Ok(rt) => rt,
                    Err(e) => return Err(Failure::Py(e)),
                };
                rt.block_on(async move {
                    let lineage = Lineage::open(&db).await?;
                    lineage.check_scenario(&s).await?;
                    let outcome = evolve::run_tasks(
                        Arc::new(s),
                        tasks,
                        lineage.clone(),
                        threads,
                        shutdown,
                        progress,
                    )
                    .await;
                    let flushed = lineage.flush().await;
                    lineage.close().await;
                    let outcome = outcome?;
                    flushed?;
                    Ok(outcome)
                })
                .map_err(Failure::Evolve)
            })();
            waiting.unpark();
            outcome
        })
    };
    // Wait with the GIL released, taking it back every SIGNAL_POLL to let Python see Ctrl-C.
    let mut interrupt: Option<PyErr> = None;
    loop {
        if worker.is_finished() {
            break;
        }
        py.detach(|| std::thread::park_timeout(SIGNAL_POLL));
        if interrupt.is_none()
            && let Err(e) = py.check_signals()
        {
            shutdown.request();
            interrupt = Some(e);
        }
    }
    let outcome = py
        .detach(|| worker.join())
        .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("the run's thread panicked"))?;
    let outcome = match outcome {
        Ok(o) => o,
        Err(Failure::Py(e)) => return Err(e),
        Err(Failure::Evolve(e)) => return Err(errors::evolve(e)),
    };
    if let Some(e) = interrupt {
        if outcome == Outcome::Interrupted {
            eprintln!(
                "interrupted: every finished robot is stored in {}; the same lamarck.run call \
                 (or `lamarck resume --db {}`) continues it",
                db.display(),
                db.display()
            );
        }
        return Err(e);
    }
    let out = PyDict::new(py);
    out.set_item("finished", outcome == Outcome::Finished)?;
    out.set_item("db", db)?;
    out.set_item("runs", progress.runs_total.load(Ordering::Relaxed))?;
    out.set_item("robots", progress.robots_done.load(Ordering::Relaxed))?;
    out.set_item("trials", progress.trials_done.load(Ordering::Relaxed))?;
    out.set_item("seconds", t0.elapsed().as_secs_f64())?;
    out.set_item("threads", threads)?;
    Ok(out)
}

/// Why the run's thread stopped early.
enum Failure {
    Py(PyErr),
    Evolve(evolve::EvolveError),
}
