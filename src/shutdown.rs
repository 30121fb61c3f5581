//! A request to stop, shared by everything that must stop together: `lamarck run` (robots stop
//! between trials, the store is finished, the run stays resumable) and `lamarck serve` (the
//! server stops accepting and ends). One type, so the signals that ask for it (Ctrl-C, and
//! SIGTERM, which is how SLURM pre-empts a job) are listened for in one place.
//!
//! A clone is a handle to the same request. Compute threads poll [`Shutdown::is_requested`]
//! between trials; async code awaits [`Shutdown::requested`].

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use tokio::sync::Notify;

/// A request to stop, shared by its clones.
#[derive(Clone, Debug, Default)]
pub struct Shutdown {
    inner: Arc<Inner>,
}

#[derive(Debug, Default)]
struct Inner {
    asked: AtomicBool,
    woken: Notify,
}

impl Shutdown {
    /// A shutdown nobody has asked for yet.
    pub fn new() -> Shutdown {
        Shutdown::default()
    }

    /// Asks everything holding a clone to stop. Idempotent.
    pub fn request(&self) {
        self.inner.asked.store(true, Ordering::Relaxed);
        self.inner.woken.notify_waiters();
    }

    /// Whether a stop has been asked for.
    pub fn is_requested(&self) -> bool {
        self.inner.asked.load(Ordering::Relaxed)
    }

    /// Resolves once a stop has been asked for (at once if it already was).
    pub async fn requested(&self) {
        let woken = self.inner.woken.notified();
        tokio::pin!(woken);
        // Registered before the check, so a request between the check and the wait still wakes
        // this waiter.
        woken.as_mut().enable();
        if self.is_requested() {
            return;
        }
        woken.await;
    }

    /// Requests the stop on Ctrl-C or SIGTERM, calling `say` first (to tell the user what
    /// happens next). The handlers are installed before this returns, so a signal from then on
    /// is never the default action's kill; call it inside a tokio runtime. Abort the returned
    /// task to stop listening.
    pub fn on_signals(
        &self,
        say: impl FnOnce() + Send + 'static,
    ) -> std::io::Result<tokio::task::JoinHandle<()>> {
        use tokio::signal::unix::{SignalKind, signal};
        let mut interrupt = signal(SignalKind::interrupt())?;
        let mut term = signal(SignalKind::terminate())?;
        let this = self.clone();
        Ok(tokio::spawn(async move {
            tokio::select! {
                _ = interrupt.recv() => {}
                _ = term.recv() => {}
            }
            say();
            this.request();
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn every_clone_sees_a_request_made_before_or_while_it_waits() {
        let shutdown = Shutdown::new();
        let waiter = shutdown.clone();
        assert!(!waiter.is_requested());
        let waiting = tokio::spawn(async move { waiter.requested().await });
        tokio::task::yield_now().await;
        shutdown.request();
        tokio::time::timeout(std::time::Duration::from_secs(10), waiting)
            .await
            .expect("a waiter woken by the request")
            .unwrap();
        // Asked already: a late waiter returns at once.
        shutdown.clone().requested().await;
        assert!(shutdown.is_requested());
    }
}
