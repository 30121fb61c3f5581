//! Counters that the running experiment updates and the CLI shows.

use std::collections::BTreeMap;
use std::sync::atomic::AtomicU64;
use std::sync::{Arc, Mutex};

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
    /// Where each run in progress stands, by run id (a run leaves when it ends).
    runs: Mutex<BTreeMap<i64, RunProgress>>,
}

/// Where one run in progress stands: what a per-run progress line shows.
#[derive(Clone, Debug, PartialEq)]
pub struct RunProgress {
    /// Run id.
    pub run_id: i64,
    /// The condition's name and the repetition, e.g. `bo-lamarckian-rugged-c10 #3`.
    pub label: String,
    /// The generation being made (0-based).
    pub generation: usize,
    /// Generations of the run.
    pub generations: usize,
    /// Robots of this generation stored so far (read back or finished).
    pub robots: usize,
    /// Robots per generation.
    pub population: usize,
}

impl Progress {
    /// Records where a run's generation starts: `robots` of its `population` are stored.
    pub fn generation_started(&self, run: RunProgress) {
        self.lock().insert(run.run_id, run);
    }

    /// Counts one more stored robot of the run's current generation.
    pub fn robot_stored(&self, run_id: i64) {
        if let Some(r) = self.lock().get_mut(&run_id) {
            r.robots += 1;
        }
    }

    /// The run has finished, stopped or failed: it has no line any more.
    pub fn run_ended(&self, run_id: i64) {
        self.lock().remove(&run_id);
    }

    /// The runs in progress, lowest run id first (the ones the scheduler serves first).
    pub fn runs(&self) -> Vec<RunProgress> {
        self.lock().values().cloned().collect()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, BTreeMap<i64, RunProgress>> {
        // A panic while holding this lock cannot leave the map half-updated (each update is
        // one insert, increment or remove), so a poisoned lock is still a valid map.
        self.runs.lock().unwrap_or_else(|e| e.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(id: i64, generation: usize) -> RunProgress {
        RunProgress {
            run_id: id,
            label: format!("c #{id}"),
            generation,
            generations: 10,
            robots: 0,
            population: 4,
        }
    }

    #[test]
    fn runs_are_listed_lowest_id_first_and_leave_when_they_end() {
        let p = Progress::default();
        p.generation_started(run(7, 0));
        p.generation_started(run(2, 3));
        p.robot_stored(2);
        p.robot_stored(2);
        p.robot_stored(99); // not in progress: ignored
        let runs = p.runs();
        assert_eq!(runs.iter().map(|r| r.run_id).collect::<Vec<_>>(), [2, 7]);
        assert_eq!((runs[0].generation, runs[0].robots), (3, 2));
        // The next generation starts from the robots it read back.
        p.generation_started(RunProgress {
            robots: 1,
            ..run(2, 4)
        });
        assert_eq!(p.runs()[0].robots, 1);
        p.run_ended(2);
        assert_eq!(p.runs(), vec![run(7, 0)]);
    }
}
