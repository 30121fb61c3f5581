//! The replays the robot page has rendered, kept by (database, robot, trial) so a replay is
//! simulated once however many times it is asked for, with the renderings (and the replay GIF
//! downloads) run a few at a time, so a burst of replay requests queues instead of starving
//! the pages.

use super::error::PageError;
use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};
use tokio::sync::{OnceCell, Semaphore};

/// Replays kept (each is an SVG of some 100-400 kB).
const CAPACITY: usize = 64;

/// (database index, robot id, trial index).
pub type Key = (usize, i64, u32);

type Cell = Arc<OnceCell<Arc<String>>>;

/// Rendered replay fragments, the oldest dropped beyond [`CAPACITY`].
#[derive(Debug)]
pub struct ReplayCache {
    permits: Arc<Semaphore>,
    entries: Mutex<(HashMap<Key, Cell>, VecDeque<Key>)>,
}

impl ReplayCache {
    /// A cache whose renderings run at most `permits` at a time.
    pub fn new(permits: usize) -> ReplayCache {
        ReplayCache {
            permits: Arc::new(Semaphore::new(permits.max(1))),
            entries: Mutex::new((HashMap::new(), VecDeque::new())),
        }
    }

    /// The fragment for `key`, rendering it with `make` unless it is cached or being
    /// rendered. `make` gives `Ok` for an answer to keep and `Err` for one to show but not
    /// keep (a failure to read the database may pass: the next request renders again).
    pub async fn get<F>(&self, key: Key, make: F) -> Arc<String>
    where
        F: std::future::Future<Output = Result<String, String>> + Send + 'static,
    {
        let cell = {
            let mut guard = self.entries.lock().expect("not poisoned");
            let (map, order) = &mut *guard;
            match map.get(&key) {
                Some(c) => c.clone(),
                None => {
                    let c: Cell = Arc::new(OnceCell::new());
                    map.insert(key, c.clone());
                    order.push_back(key);
                    while order.len() > CAPACITY {
                        if let Some(old) = order.pop_front() {
                            map.remove(&old);
                        }
                    }
                    c
                }
            }
        };
        // A rendering that failed is said, not kept: the next request renders again.
        match cell
            .get_or_try_init(|| async {
                match self.run(make).await {
                    Ok(Ok(fragment)) => Ok(Arc::new(fragment)),
                    Ok(Err(fragment)) => Err(fragment),
                    Err(e) => Err(e.message),
                }
            })
            .await
        {
            Ok(fragment) => fragment.clone(),
            Err(fragment) => Arc::new(fragment),
        }
    }

    /// Runs a GIF rendering under the same permits as the replays (not cached: each is a
    /// download of a megabyte or so).
    pub async fn gif<F>(&self, make: F) -> Result<Vec<u8>, PageError>
    where
        F: std::future::Future<Output = Result<Vec<u8>, PageError>> + Send + 'static,
    {
        self.run(make).await?
    }

    /// Runs `make` once a permit is free, in a task of its own that holds the permit to its
    /// end. Why a task: a rendering's simulation runs on a blocking thread that cannot be
    /// stopped, so a reader who closes the page must not take the permit with them (six
    /// closed GIF requests once rendered at once on a one-permit server). Waiting for the
    /// permit is given up with the request, so a closed request that never started costs
    /// nothing.
    async fn run<F, T>(&self, make: F) -> Result<T, PageError>
    where
        F: std::future::Future<Output = T> + Send + 'static,
        T: Send + 'static,
    {
        let permit = self
            .permits
            .clone()
            .acquire_owned()
            .await
            .expect("never closed");
        tokio::spawn(async move {
            let out = make.await;
            drop(permit);
            out
        })
        .await
        .map_err(|e| PageError::internal(format!("the replay task failed: {e}")))
    }

    /// Whether `key` is rendered and kept.
    pub fn is_cached(&self, key: &Key) -> bool {
        let guard = self.entries.lock().expect("not poisoned");
        guard.0.get(key).is_some_and(|c| c.initialized())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::time::Duration;

    #[tokio::test(flavor = "multi_thread", worker_threads = 4)]
    async fn renderings_run_at_most_permits_at_once_and_one_key_renders_once() {
        let cache = Arc::new(ReplayCache::new(2));
        let (running, most, made) = (
            Arc::new(AtomicUsize::new(0)),
            Arc::new(AtomicUsize::new(0)),
            Arc::new(AtomicUsize::new(0)),
        );
        let mut jobs = Vec::new();
        // 8 requests: keys 0..4, each asked twice.
        for i in 0..8u32 {
            let (cache, running, most, made) =
                (cache.clone(), running.clone(), most.clone(), made.clone());
            jobs.push(tokio::spawn(async move {
                cache
                    .get((0, 1, i % 4), async move {
                        let now = running.fetch_add(1, Ordering::SeqCst) + 1;
                        most.fetch_max(now, Ordering::SeqCst);
                        made.fetch_add(1, Ordering::SeqCst);
                        tokio::time::sleep(Duration::from_millis(30)).await;
                        running.fetch_sub(1, Ordering::SeqCst);
                        Ok(format!("replay {}", i % 4))
                    })
                    .await
            }));
        }
        for (i, j) in jobs.into_iter().enumerate() {
            assert_eq!(*j.await.unwrap(), format!("replay {}", i % 4));
        }
        assert_eq!(made.load(Ordering::SeqCst), 4, "each key rendered once");
        let most = most.load(Ordering::SeqCst);
        assert!(
            (1..=2).contains(&most),
            "{most} renderings at once with two permits"
        );
        assert!((0..4).all(|k| cache.is_cached(&(0, 1, k))));
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_closed_request_keeps_its_permit_until_its_rendering_ends() {
        let cache = Arc::new(ReplayCache::new(1));
        let (running, most, finished) = (
            Arc::new(AtomicUsize::new(0)),
            Arc::new(AtomicUsize::new(0)),
            Arc::new(AtomicUsize::new(0)),
        );
        let job = || {
            let (running, most, finished) = (running.clone(), most.clone(), finished.clone());
            async move {
                let now = running.fetch_add(1, Ordering::SeqCst) + 1;
                most.fetch_max(now, Ordering::SeqCst);
                tokio::time::sleep(Duration::from_millis(200)).await;
                running.fetch_sub(1, Ordering::SeqCst);
                finished.fetch_add(1, Ordering::SeqCst);
                Ok(Vec::new())
            }
        };
        let first = {
            let (cache, make) = (cache.clone(), job());
            tokio::spawn(async move { cache.gif(make).await })
        };
        tokio::time::sleep(Duration::from_millis(50)).await;
        // The reader closes the page while its GIF renders.
        first.abort();
        cache.gif(job()).await.unwrap();
        assert_eq!(
            most.load(Ordering::SeqCst),
            1,
            "two renderings at once on one permit"
        );
        assert_eq!(
            finished.load(Ordering::SeqCst),
            2,
            "the closed request's rendering ran to its end"
        );
    }

    #[tokio::test]
    async fn a_failed_rendering_is_shown_but_rendered_again_next_time() {
        let cache = ReplayCache::new(1);
        let shown = cache
            .get((0, 1, 0), async {
                Err("the database is locked".to_string())
            })
            .await;
        assert_eq!(*shown, "the database is locked");
        assert!(!cache.is_cached(&(0, 1, 0)));
        let shown = cache
            .get((0, 1, 0), async { Ok("replay".to_string()) })
            .await;
        assert_eq!(*shown, "replay");
        assert!(cache.is_cached(&(0, 1, 0)));
    }

    #[tokio::test]
    async fn the_oldest_replays_are_dropped_beyond_the_capacity() {
        let cache = ReplayCache::new(1);
        for k in 0..(CAPACITY as u32 + 3) {
            cache.get((0, 1, k), async { Ok(String::new()) }).await;
        }
        assert!(!cache.is_cached(&(0, 1, 0)) && !cache.is_cached(&(0, 1, 2)));
        assert!(cache.is_cached(&(0, 1, 3)) && cache.is_cached(&(0, 1, CAPACITY as u32 + 2)));
    }
}
