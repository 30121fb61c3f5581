//! Which robots get compute first: those of the lowest-numbered runs.
//!
//! Every run's supervisor is started at once, and each robot waits for one of a fixed number
//! of lifetime permits (2 per thread) before it runs. A plain FIFO semaphore hands permits out
//! in arrival order, so all runs advance together and none finishes before the end. Here a
//! freed permit goes to the waiting robot of the lowest run id, so run 1 gets the compute
//! first; while its generation waits for its slowest robot (the barrier), the permits it does
//! not need go to run 2, and so on: just enough runs are active to keep every thread busy,
//! and runs finish one after another. Ids, seeds and results never depend on this order (they
//! are derived from run, generation and slot), so the database is the same.
//!
//! Priority alone still let every run creep forward: each permit a busy run could not use went
//! to the next run, so over hours every run held a partly done generation and then a parent
//! generation in memory (issue 13: resident memory kept growing). So a run also takes one of
//! [`active_runs`] places before it reads or computes anything and keeps it to its end; the
//! places are handed out by the same lowest-run-id-first rule.

/// How many runs may be in progress at once, given `lifetime_permits` robots in flight: one
/// more than the permits. That never idles a permit: a permit is only left idle when no active
/// run has a robot waiting, and an active run without a waiting robot (outside the moment
/// between two of its generations) has all its remaining robots in flight, each holding a
/// permit; `lifetime_permits + 1` such runs would hold more permits than there are.
pub fn active_runs(lifetime_permits: usize) -> usize {
    lifetime_permits + 1
}

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::sync::{Arc, Mutex};
use tokio::sync::oneshot;

/// A counting semaphore whose waiters are served lowest priority value first (FIFO among
/// equals).
#[derive(Debug)]
pub struct PrioritySemaphore {
    state: Mutex<State>,
}

#[derive(Debug)]
struct State {
    free: usize,
    next_seq: u64,
    waiting: BinaryHeap<Waiter>,
}

#[derive(Debug)]
struct Waiter {
    priority: i64,
    seq: u64,
    tx: oneshot::Sender<Permit>,
}

impl PartialEq for Waiter {
    fn eq(&self, other: &Self) -> bool {
        (self.priority, self.seq) == (other.priority, other.seq)
    }
}
impl Eq for Waiter {}
impl PartialOrd for Waiter {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Waiter {
    /// Reversed: the max-heap's top is the lowest (priority, seq).
    fn cmp(&self, other: &Self) -> Ordering {
        (other.priority, other.seq).cmp(&(self.priority, self.seq))
    }
}

/// One permit; dropping it hands it to the best waiter, or frees it.
#[derive(Debug)]
pub struct Permit {
    owner: Arc<PrioritySemaphore>,
}

impl PrioritySemaphore {
    /// A semaphore with `permits` permits.
    pub fn new(permits: usize) -> Arc<PrioritySemaphore> {
        Arc::new(PrioritySemaphore {
            state: Mutex::new(State {
                free: permits,
                next_seq: 0,
                waiting: BinaryHeap::new(),
            }),
        })
    }

    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Waits for a permit; lower `priority` values are served first. Cancel-safe: a
    /// dropped wait never loses a permit (a permit sent to it is dropped, and so passed on).
    pub async fn acquire(self: &Arc<Self>, priority: i64) -> Permit {
        let rx = {
            let mut s = self.state();
            if s.free > 0 {
                s.free -= 1;
                return Permit {
                    owner: self.clone(),
                };
            }
            let (tx, rx) = oneshot::channel();
            let seq = s.next_seq;
            s.next_seq += 1;
            s.waiting.push(Waiter { priority, seq, tx });
            rx
        };
        rx.await
            .expect("a waiter's sender is only dropped after sending")
    }

    /// Passes a released permit to the best live waiter, or returns it to the free count.
    fn release(self: &Arc<Self>) {
        let mut s = self.state();
        while let Some(w) = s.waiting.pop() {
            let permit = Permit {
                owner: self.clone(),
            };
            match w.tx.send(permit) {
                Ok(()) => return,
                // That waiter was dropped: the same permit goes to the next one. Forget it
                // rather than drop it here, which would re-enter `release` under the lock.
                Err(p) => std::mem::forget(p),
            }
        }
        s.free += 1;
    }
}

impl Drop for Permit {
    fn drop(&mut self) {
        self.owner.release();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn freed_permits_go_to_the_lowest_priority_waiting() {
        let sem = PrioritySemaphore::new(1);
        let held = sem.acquire(9).await;
        let order = Arc::new(Mutex::new(Vec::new()));
        let mut tasks = Vec::new();
        for p in [5, 3, 7, 1, 3] {
            let (sem, order) = (sem.clone(), order.clone());
            tasks.push(tokio::spawn(async move {
                let _permit = sem.acquire(p).await;
                order.lock().unwrap().push(p);
            }));
            tokio::task::yield_now().await; // let it queue
        }
        drop(held);
        for t in tasks {
            t.await.unwrap();
        }
        assert_eq!(*order.lock().unwrap(), vec![1, 3, 3, 5, 7]);
    }

    #[tokio::test]
    async fn a_cancelled_wait_loses_no_permit() {
        let sem = PrioritySemaphore::new(1);
        let held = sem.acquire(0).await;
        let waiting = tokio::spawn({
            let sem = sem.clone();
            async move { sem.acquire(1).await }
        });
        tokio::task::yield_now().await;
        waiting.abort();
        let _ = waiting.await;
        drop(held);
        // The one permit is free again: acquiring it does not hang.
        let again = tokio::time::timeout(std::time::Duration::from_secs(5), sem.acquire(2)).await;
        assert!(again.is_ok(), "the permit was lost");
    }
}
