//! The single SQLite writer: one tokio task owning the writes, fed by cloneable handles over
//! an mpsc channel, each request answered on its own oneshot (the shape of mini-redis).
//!
//! Why a task: SQLite allows one writer at a time; funnelling every write through one task
//! means no lock contention between robot actors, commands are applied in the order they
//! were sent (a generation before its robots, a robot before `finish_generation`), and
//! robots that finish together are committed in one transaction (one fsync instead of many).

use super::rows::{
    GenerationRow, GenerationStats, GenerationTiming, NewRobot, NewRun, NewTrial, RunState,
};
use super::write::RobotIds;
use super::{Store, StoreError};
use std::path::PathBuf;
use std::sync::Arc;
use tokio::sync::{mpsc, oneshot};

/// Requests queued before the senders wait (back-pressure when the disk is slow).
const QUEUE: usize = 1024;

/// Most robots committed in one transaction.
const MAX_BATCH: usize = 256;

type Reply<T> = oneshot::Sender<Result<T, StoreError>>;

/// A request to the writer task.
enum Command {
    CreateRun(Option<i64>, NewRun, Reply<i64>),
    SetRunStatus(i64, RunState, Reply<()>),
    InsertGeneration(GenerationRow, Reply<()>),
    FinishGeneration(
        i64,
        u32,
        GenerationStats,
        Option<GenerationTiming>,
        Reply<()>,
    ),
    InsertRobot(NewRobot, Vec<NewTrial>, Reply<RobotIds>),
    /// Answered once every earlier request is committed.
    Flush(Reply<()>),
    /// Stops taking requests, commits every queued one, then answers.
    Shutdown(Reply<()>),
}

/// The writer task. Use [`LineageStore::spawn`]; talk to it through [`StoreHandle`].
pub struct LineageStore {
    store: Store,
    rx: mpsc::Receiver<Command>,
}

/// A cloneable handle to the writer task. Every method returns once its request is
/// committed (or has failed), with the same result the [`Store`] method would give.
#[derive(Clone, Debug)]
pub struct StoreHandle {
    tx: mpsc::Sender<Command>,
    /// For the `WriterStopped` message.
    path: Arc<PathBuf>,
}

impl LineageStore {
    /// Starts the writer task on the current tokio runtime. The task ends after
    /// [`StoreHandle::shutdown`], or when every handle is dropped (after committing what
    /// was queued).
    pub fn spawn(store: Store) -> StoreHandle {
        Self::spawn_joinable(store).0
    }

    /// [`LineageStore::spawn`], also returning the writer task's join handle, which resolves
    /// when the task has ended: how a caller (or a test) can tell that dropping every handle
    /// let the writer finish rather than leaving it waiting.
    pub fn spawn_joinable(store: Store) -> (StoreHandle, tokio::task::JoinHandle<()>) {
        let (tx, rx) = mpsc::channel(QUEUE);
        let path = Arc::new(store.path().to_path_buf());
        let task = tokio::spawn(LineageStore { store, rx }.run());
        (StoreHandle { tx, path }, task)
    }

    async fn run(mut self) {
        let mut next: Option<Command> = None;
        loop {
            let cmd = match next.take() {
                Some(c) => c,
                None => match self.rx.recv().await {
                    Some(c) => c,
                    None => return,
                },
            };
            match cmd {
                Command::InsertRobot(robot, trials, reply) => {
                    let mut batch = vec![(robot, trials, reply)];
                    // Take whatever robots are already queued; stop at the first other
                    // request so order is kept.
                    while batch.len() < MAX_BATCH {
                        match self.rx.try_recv() {
                            Ok(Command::InsertRobot(r, t, reply)) => batch.push((r, t, reply)),
                            Ok(other) => {
                                next = Some(other);
                                break;
                            }
                            Err(_) => break,
                        }
                    }
                    self.commit_robots(batch).await;
                }
                Command::Shutdown(reply) => {
                    // Refuse new requests, but commit every one already sent.
                    self.rx.close();
                    while let Some(c) = self.rx.recv().await {
                        self.apply(c).await;
                    }
                    let _ = reply.send(Ok(()));
                    return;
                }
                other => self.apply(other).await,
            }
        }
    }

    /// Applies one request (robots one at a time; used while draining at shutdown).
    async fn apply(&mut self, cmd: Command) {
        let s = &self.store;
        match cmd {
            Command::CreateRun(id, run, reply) => {
                let _ = reply.send(s.create_run_with_id(id, &run).await);
            }
            Command::SetRunStatus(id, state, reply) => {
                let _ = reply.send(s.set_run_status(id, state).await);
            }
            Command::InsertGeneration(row, reply) => {
                let _ = reply.send(s.insert_generation(&row).await);
            }
            Command::FinishGeneration(id, g, stats, timing, reply) => {
                let _ = reply.send(
                    s.finish_generation_timed(id, g, &stats, timing.as_ref())
                        .await,
                );
            }
            Command::InsertRobot(robot, trials, reply) => {
                let _ = reply.send(s.insert_robot(&robot, &trials).await);
            }
            Command::Flush(reply) => {
                let _ = reply.send(Ok(()));
            }
            Command::Shutdown(reply) => {
                // A second shutdown while draining: everything before it is committed.
                let _ = reply.send(Ok(()));
            }
        }
    }

    /// Commits a batch in one transaction; if that fails, stores each robot on its own so
    /// only the faulty one gets the error and the others are kept.
    async fn commit_robots(&mut self, batch: Vec<(NewRobot, Vec<NewTrial>, Reply<RobotIds>)>) {
        if batch.len() > 1 {
            let (items, replies): (Vec<_>, Vec<_>) = batch
                .into_iter()
                .map(|(r, t, reply)| ((r, t), reply))
                .unzip();
            match self.store.insert_robots(&items).await {
                Ok(ids) => {
                    for (reply, ids) in replies.into_iter().zip(ids) {
                        let _ = reply.send(Ok(ids));
                    }
                }
                Err(_) => {
                    for ((robot, trials), reply) in items.into_iter().zip(replies) {
                        let _ = reply.send(self.store.insert_robot(&robot, &trials).await);
                    }
                }
            }
        } else {
            for (robot, trials, reply) in batch {
                let _ = reply.send(self.store.insert_robot(&robot, &trials).await);
            }
        }
    }
}

impl StoreHandle {
    async fn call<T>(&self, make: impl FnOnce(Reply<T>) -> Command) -> Result<T, StoreError> {
        let (reply, answer) = oneshot::channel();
        self.tx
            .send(make(reply))
            .await
            .map_err(|_| self.stopped())?;
        answer.await.map_err(|_| self.stopped())?
    }

    fn stopped(&self) -> StoreError {
        StoreError::WriterStopped {
            path: self.path.to_path_buf(),
        }
    }

    /// [`Store::create_run`] through the writer.
    pub async fn create_run(&self, run: NewRun) -> Result<i64, StoreError> {
        self.call(|r| Command::CreateRun(None, run, r)).await
    }

    /// [`Store::create_run_with_id`] through the writer.
    pub async fn create_run_with_id(&self, id: i64, run: NewRun) -> Result<i64, StoreError> {
        self.call(|r| Command::CreateRun(Some(id), run, r)).await
    }

    /// [`Store::set_run_status`] through the writer.
    pub async fn set_run_status(&self, run_id: i64, status: RunState) -> Result<(), StoreError> {
        self.call(|r| Command::SetRunStatus(run_id, status, r))
            .await
    }

    /// [`Store::insert_generation`] through the writer.
    pub async fn insert_generation(&self, row: GenerationRow) -> Result<(), StoreError> {
        self.call(|r| Command::InsertGeneration(row, r)).await
    }

    /// [`Store::finish_generation_timed`] through the writer.
    pub async fn finish_generation(
        &self,
        run_id: i64,
        generation: u32,
        stats: GenerationStats,
        timing: Option<GenerationTiming>,
    ) -> Result<(), StoreError> {
        self.call(|r| Command::FinishGeneration(run_id, generation, stats, timing, r))
            .await
    }

    /// [`Store::insert_robot`] through the writer: robots queued together share a
    /// transaction, but each robot is still all-or-nothing.
    pub async fn insert_robot(
        &self,
        robot: NewRobot,
        trials: Vec<NewTrial>,
    ) -> Result<RobotIds, StoreError> {
        self.call(|r| Command::InsertRobot(robot, trials, r)).await
    }

    /// Returns once every request sent before it (from any handle) is committed.
    pub async fn flush(&self) -> Result<(), StoreError> {
        self.call(Command::Flush).await
    }

    /// Commits every request sent before it, stops the writer and returns. Later requests
    /// (from any clone) fail with [`StoreError::WriterStopped`].
    pub async fn shutdown(&self) -> Result<(), StoreError> {
        self.call(Command::Shutdown).await
    }
}
