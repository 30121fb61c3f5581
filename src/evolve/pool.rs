//! The compute pool: CPU work (episodes, BO suggestions, DDPG updates) runs on blocking
//! threads, at most `threads` jobs at once, never on the async workers, so actors, the store
//! and signal handling stay responsive however loaded the machine is.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;
use tokio::sync::Semaphore;
use tokio::task::JoinError;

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

/// Most compute threads a pool runs. Why a bound: tokio's semaphore panics above its permit
/// limit (2^61), and no machine lamarck runs on has more than a few hundred cores; commands
/// refuse a larger `--threads` with this number in the message.
pub const MAX_THREADS: usize = 4096;

impl ComputePool {
    /// A pool running at most `threads` jobs at once (1 to [`MAX_THREADS`]).
    pub fn new(threads: usize, busy_ns: Arc<AtomicU64>) -> ComputePool {
        let threads = threads.clamp(1, MAX_THREADS);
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

    /// Runs every job on the pool, queued in the given order, and returns their results in
    /// that order however they finish: the batch shape of the analyses that re-simulate many
    /// stored episodes. A job that panics is returned as the panic's `JoinError`, so the caller
    /// can report it instead of the process aborting.
    pub async fn run_all<F, R>(
        &self,
        jobs: impl IntoIterator<Item = F>,
    ) -> Result<Vec<R>, JoinError>
    where
        F: FnOnce() -> R + Send + 'static,
        R: Send + 'static,
    {
        let mut set = tokio::task::JoinSet::new();
        let mut n = 0;
        for (k, job) in jobs.into_iter().enumerate() {
            let pool = self.clone();
            set.spawn(async move { (k, pool.run(job).await) });
            n += 1;
        }
        let mut out: Vec<Option<R>> = (0..n).map(|_| None).collect();
        while let Some(done) = set.join_next().await {
            let (k, r) = done?;
            out[k] = Some(r);
        }
        Ok(out
            .into_iter()
            .map(|r| r.expect("every job reports"))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;
    use std::sync::{Condvar, Mutex};
    use std::time::Duration;

    fn pool(threads: usize) -> ComputePool {
        ComputePool::new(threads, Arc::new(AtomicU64::new(0)))
    }

    /// A gate jobs wait at until the test opens it (or, so a broken pool fails instead of
    /// hanging, until 30 s have passed).
    #[derive(Default)]
    struct Gate {
        open: Mutex<bool>,
        cv: Condvar,
    }

    impl Gate {
        fn wait(&self) -> bool {
            let g = self.open.lock().unwrap();
            let (g, _) = self
                .cv
                .wait_timeout_while(g, Duration::from_secs(30), |open| !*open)
                .unwrap();
            *g
        }
        fn open(&self) {
            *self.open.lock().unwrap() = true;
            self.cv.notify_all();
        }
    }

    /// Lets every spawned task run up to its first wait (a current-thread runtime polls tasks
    /// in spawn order).
    async fn settle() {
        for _ in 0..8 {
            tokio::task::yield_now().await;
        }
    }

    #[test]
    fn jobs_start_in_the_order_they_were_queued() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .build()
            .unwrap();
        rt.block_on(async {
            let pool = pool(1);
            let gate = Arc::new(Gate::default());
            let order = Arc::new(Mutex::new(Vec::new()));
            // Job 0 holds the only permit until the gate opens; 1..=20 queue behind it, queued
            // in index order (each task reaches the semaphore before the next is spawned).
            let mut tasks = Vec::new();
            for i in 0..=20usize {
                let (pool, gate, order) = (pool.clone(), gate.clone(), order.clone());
                tasks.push(tokio::spawn(async move {
                    pool.run(move || {
                        order.lock().unwrap().push(i);
                        if i == 0 {
                            assert!(gate.wait(), "the gate never opened");
                        }
                    })
                    .await
                }));
                settle().await;
            }
            while order.lock().unwrap().is_empty() {
                std::thread::sleep(Duration::from_millis(1)); // job 0 starting on its thread
            }
            settle().await;
            assert_eq!(*order.lock().unwrap(), vec![0], "one job at a time");
            gate.open();
            for t in tasks {
                t.await.unwrap();
            }
            assert_eq!(*order.lock().unwrap(), (0..=20).collect::<Vec<_>>());
        });
    }

    #[test]
    fn never_more_than_threads_jobs_run_at_once_and_threads_do() {
        for threads in [1, 2, 3] {
            let rt = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .build()
                .unwrap();
            let (max, finished) = rt.block_on(async {
                let pool = pool(threads);
                let running = Arc::new(AtomicUsize::new(0));
                let max = Arc::new(AtomicUsize::new(0));
                let full = Arc::new(Gate::default());
                let mut tasks = Vec::new();
                for _ in 0..4 * threads {
                    let (pool, running, max, full) =
                        (pool.clone(), running.clone(), max.clone(), full.clone());
                    tasks.push(tokio::spawn(async move {
                        pool.run(move || {
                            let now = running.fetch_add(1, Ordering::SeqCst) + 1;
                            max.fetch_max(now, Ordering::SeqCst);
                            // The first jobs wait until `threads` of them run together, so
                            // the maximum is reached however the machine schedules them.
                            if now == threads {
                                full.open();
                            }
                            full.wait();
                            std::thread::sleep(Duration::from_millis(2));
                            running.fetch_sub(1, Ordering::SeqCst);
                        })
                        .await
                    }));
                }
                let mut finished = 0;
                for t in tasks {
                    t.await.unwrap();
                    finished += 1;
                }
                (max.load(Ordering::SeqCst), finished)
            });
            assert_eq!(finished, 4 * threads);
            assert_eq!(max, threads, "--threads {threads}: {max} jobs ran at once");
        }
    }

    #[test]
    fn jobs_run_off_the_async_worker_which_stays_free_meanwhile() {
        // On a current-thread runtime the test thread is the only async worker. Two jobs block
        // until an async task on that worker releases them: if a job ran on the worker, or
        // blocked it, the release could not happen and the jobs would report it.
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .unwrap();
        let worker = std::thread::current().id();
        rt.block_on(async {
            let pool = pool(2);
            let gate = Arc::new(Gate::default());
            let started = Arc::new(AtomicUsize::new(0));
            let jobs: Vec<_> = (0..2)
                .map(|_| {
                    let (pool, gate, started) = (pool.clone(), gate.clone(), started.clone());
                    tokio::spawn(async move {
                        pool.run(move || {
                            started.fetch_add(1, Ordering::SeqCst);
                            (std::thread::current().id(), gate.wait())
                        })
                        .await
                    })
                })
                .collect();
            // The async side keeps running (timers fire) while both jobs block.
            while started.load(Ordering::SeqCst) < 2 {
                tokio::time::sleep(Duration::from_millis(1)).await;
            }
            let releaser = {
                let gate = gate.clone();
                tokio::spawn(async move { gate.open() })
            };
            releaser.await.unwrap();
            for j in jobs {
                let (thread, released) = j.await.unwrap();
                assert_ne!(thread, worker, "a job ran on the async worker");
                assert!(released, "a job was not released while it blocked");
            }
        });
    }

    #[test]
    fn run_all_returns_results_in_job_order_however_they_finish() {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .build()
            .unwrap();
        // Early jobs sleep longest, so on 3 threads they finish after later ones.
        let jobs = (0..12u64).map(|i| {
            move || {
                std::thread::sleep(Duration::from_millis(2 * (12 - i)));
                i * i
            }
        });
        let out = rt.block_on(pool(3).run_all(jobs)).unwrap();
        assert_eq!(out, (0..12u64).map(|i| i * i).collect::<Vec<_>>());
        let none: Vec<fn() -> u8> = Vec::new();
        assert!(rt.block_on(pool(2).run_all(none)).unwrap().is_empty());
    }

    #[test]
    fn run_all_returns_a_panicking_job_as_an_error() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .build()
            .unwrap();
        let jobs: Vec<Box<dyn FnOnce() -> u8 + Send>> = vec![
            Box::new(|| 1),
            Box::new(|| panic!("job failed")),
            Box::new(|| 3),
        ];
        let err = rt.block_on(pool(1).run_all(jobs)).unwrap_err();
        assert!(err.is_panic());
    }

    #[test]
    fn a_panicking_job_panics_its_caller_and_frees_its_permit() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .build()
            .unwrap();
        rt.block_on(async {
            let pool = pool(1);
            let p = pool.clone();
            let r = tokio::spawn(async move { p.run(|| panic!("job failed")).await }).await;
            assert!(r.unwrap_err().is_panic());
            assert_eq!(pool.run(|| 7).await, 7, "the permit came back");
        });
    }
}
