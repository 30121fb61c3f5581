//! What the server holds between requests: the databases (each opened once through the
//! store's read-only open), what never changes about a run (its scenario and condition,
//! decoded by the store once), the SQL page's turns and the replay cache.

use super::cache::ReplayCache;
use super::error::{PageError, ServeError};
use super::lockdown;
use super::request::parse;
use crate::scenario::{Condition, Scenario};
use crate::store::{RunRow, Store};
use sqlx::sqlite::SqlitePool;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use tokio::sync::Semaphore;

/// One database given with `--db`.
#[derive(Debug)]
pub struct Db {
    /// Position in `--db` (the `{d}` of the URLs).
    pub index: usize,
    /// The file.
    pub path: PathBuf,
    /// The store's read model, opened read-only (with its immutable fallback for a file in a
    /// directory this process cannot write).
    pub store: Store,
    /// The store's side pool for the SQL page, locked down by [`lockdown::lock_down`].
    pub sql: SqlitePool,
}

impl Db {
    /// The file name, for headings.
    pub fn name(&self) -> String {
        self.path.file_name().map_or_else(
            || self.path.display().to_string(),
            |n| n.to_string_lossy().into(),
        )
    }
}

/// What a run's stored scenario says (decoded once by the store: it never changes).
#[derive(Clone, Debug)]
pub struct RunInfo {
    /// The run's condition.
    pub condition: Condition,
    /// The run's scenario.
    pub scenario: Scenario,
}

/// The server's state.
#[derive(Debug)]
pub struct AppState {
    /// The databases, in `--db` order.
    pub dbs: Vec<Db>,
    /// Rendered replays.
    pub replays: ReplayCache,
    /// Turns of the SQL page: [`lockdown::AT_ONCE`] queries at a time, across all databases.
    pub sql_turns: Arc<Semaphore>,
    infos: Mutex<HashMap<(usize, i64), RunInfo>>,
}

impl AppState {
    /// Opens every database read-only; a file given twice is refused.
    pub async fn open(paths: &[PathBuf]) -> Result<AppState, ServeError> {
        if paths.is_empty() {
            return Err(ServeError::NoDatabase);
        }
        let mut dbs: Vec<Db> = Vec::new();
        for (index, path) in paths.iter().enumerate() {
            if dbs.iter().any(|d| crate::store::same_file(&d.path, path)) {
                return Err(ServeError::Duplicate(path.display().to_string()));
            }
            let store = Store::open_read_only(path).await?;
            let sql = store
                .side_pool(lockdown::AT_ONCE as u32, |conn, _| {
                    Box::pin(lockdown::lock_down(conn))
                })
                .await?;
            dbs.push(Db {
                index,
                path: path.clone(),
                store,
                sql,
            });
        }
        Ok(AppState {
            dbs,
            replays: ReplayCache::new(replay_permits()),
            sql_turns: Arc::new(Semaphore::new(lockdown::AT_ONCE)),
            infos: Mutex::new(HashMap::new()),
        })
    }

    /// The database of a `{d}` path segment, or a 400/404 naming the valid ones.
    pub fn db(&self, raw: &str) -> Result<&Db, PageError> {
        let n = self.dbs.len();
        let valid = format!("a database index from 0 to {}", n - 1);
        let i: usize = parse("database", raw, &valid)?;
        self.dbs.get(i).ok_or_else(|| {
            PageError::not_found(format!(
                "there is no database {i}; this server has {n} ({})",
                self.dbs
                    .iter()
                    .map(|d| format!("{} = {}", d.index, d.name()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })
    }

    /// The run's scenario and condition, decoded by the store from its row once.
    pub fn run_info(&self, db: &Db, run: &RunRow) -> Result<RunInfo, PageError> {
        let key = (db.index, run.id);
        if let Some(i) = self.infos.lock().expect("not poisoned").get(&key) {
            return Ok(i.clone());
        }
        let decoded = db.store.decode_run(run.clone())?;
        let info = RunInfo {
            condition: decoded.condition,
            scenario: decoded.scenario,
        };
        self.infos
            .lock()
            .expect("not poisoned")
            .insert(key, info.clone());
        Ok(info)
    }
}

/// At most this many replays simulate at once: half the cores (at least one), so a burst
/// of replay requests leaves a core to answer pages.
fn replay_permits() -> usize {
    std::thread::available_parallelism().map_or(1, |n| (n.get() / 2).max(1))
}
