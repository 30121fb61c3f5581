//! One generation of the engine at paper scale (100 robots × 50 trials × 500 steps, BO, rugged
//! ground) on 2 threads and on 1: wall time, speed-up, and the share of the wall time that is
//! not compute (actors, the store, scheduling and the idle tail of the generation).

use crate::evolve::lineage::Lineage;
use crate::evolve::{Progress, run_tasks};
use crate::scenario::Scenario;
use crate::shutdown::Shutdown;
use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// Figures of one generation on one thread count.
#[derive(Debug, Clone, Serialize)]
pub struct GenerationRun {
    /// Compute threads.
    pub threads: usize,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// Time spent inside compute jobs (episodes, suggestions), summed over threads, seconds.
    pub compute_s: f64,
    /// 1 - compute time / (wall time × threads): what is not learning or physics.
    pub overhead_share: f64,
}

/// Both thread counts.
#[derive(Debug, Clone, Serialize)]
pub struct GenerationFigures {
    /// On 2 threads.
    pub two_threads: GenerationRun,
    /// On 1 thread.
    pub one_thread: GenerationRun,
    /// Wall time on 1 thread / on 2.
    pub speedup: f64,
}

/// The benchmark's scenario: paper scale, one generation, one condition.
pub const SCENARIO: &str = r#"
name = "bench-generation"
seed = 3
repetitions = 1

[evolution]
population = 100
generations = 1

[[condition]]
learner = "bo"
inheritance = "lamarckian"
environment = "rugged"
change = 0.1
"#;

async fn one(threads: usize, scenario: &Scenario) -> GenerationRun {
    let dir =
        std::env::temp_dir().join(format!("lamarck-bench-{}-{threads}.db", std::process::id()));
    let _ = std::fs::remove_file(&dir);
    let lineage = Lineage::open(&dir).await.expect("a temporary database");
    let progress = Arc::new(Progress::default());
    let t = Instant::now();
    run_tasks(
        Arc::new(scenario.clone()),
        scenario.tasks(),
        lineage.clone(),
        threads,
        Shutdown::new(),
        progress.clone(),
    )
    .await
    .expect("the benchmark run");
    let wall_s = t.elapsed().as_secs_f64();
    lineage.close().await;
    for suffix in ["", "-wal", "-shm"] {
        let _ = std::fs::remove_file(format!("{}{suffix}", dir.display()));
    }
    let compute = progress.compute_ns.load(Ordering::Relaxed) as f64 * 1e-9;
    GenerationRun {
        threads,
        wall_s,
        compute_s: compute,
        overhead_share: 1.0 - compute / (wall_s * threads as f64),
    }
}

/// Runs the generation on 2 threads, then on 1.
pub fn figures() -> GenerationFigures {
    let scenario = Scenario::parse(SCENARIO, "bench").expect("a valid scenario");
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("a runtime");
    let two = rt.block_on(one(2, &scenario));
    let single = rt.block_on(one(1, &scenario));
    GenerationFigures {
        speedup: single.wall_s / two.wall_s,
        two_threads: two,
        one_thread: single,
    }
}
