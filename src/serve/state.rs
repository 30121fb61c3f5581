//! What the server holds between requests: the opened databases, what never changes about a
//! run (its scenario and condition), the progress samples the rates come from, and the
//! replay cache.

use super::error::{PageError, ServeError, parse};
use super::replay::ReplayCache;
use super::sql;
use crate::scenario::{Condition, Scenario};
use crate::store::{RunRow, Store};
use sqlx::sqlite::{SqliteConnectOptions, SqlitePool, SqlitePoolOptions};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How long a page query waits for a lock (a reader only waits on a WAL checkpoint).
const BUSY_TIMEOUT: Duration = Duration::from_secs(5);

/// One database given with `--db`.
#[derive(Debug)]
pub struct Db {
    /// Position in `--db` (the `{d}` of the URLs).
    pub index: usize,
    /// The file.
    pub path: PathBuf,
    /// The store's read API (schema checked at open).
    pub store: Store,
    /// A read-only pool for the server's own queries ([`super::queries`]).
    pub pool: SqlitePool,
    /// A read-only pool for the SQL page, locked down by [`sql::lock_down`].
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

/// What a run's stored scenario says (parsed once: it never changes).
#[derive(Clone, Debug)]
pub struct RunInfo {
    /// The run's condition.
    pub condition: Condition,
    /// The run's scenario.
    pub scenario: Scenario,
}

/// A run's robot count at a moment, for its rate.
#[derive(Clone, Copy, Debug)]
struct Sample {
    at: Instant,
    robots: u64,
}

/// The server's state.
#[derive(Debug)]
pub struct AppState {
    /// The databases, in `--db` order.
    pub dbs: Vec<Db>,
    /// Rendered replays.
    pub replays: ReplayCache,
    infos: Mutex<HashMap<(usize, i64), RunInfo>>,
    samples: Mutex<HashMap<(usize, i64), (Sample, Sample)>>,
}

impl AppState {
    /// Opens every database read-only; a file given twice is refused.
    pub async fn open(paths: &[PathBuf]) -> Result<AppState, ServeError> {
        if paths.is_empty() {
            return Err(ServeError::NoDatabase);
        }
        let mut dbs: Vec<Db> = Vec::new();
        for (index, path) in paths.iter().enumerate() {
            let canonical = std::fs::canonicalize(path).ok();
            if dbs
                .iter()
                .any(|d| canonical.is_some() && std::fs::canonicalize(&d.path).ok() == canonical)
            {
                return Err(ServeError::Duplicate(path.display().to_string()));
            }
            let store = Store::open_read_only(path).await?;
            let pool = read_only_pool(path, 4, false)
                .await
                .map_err(|e| open_error(path, e))?;
            let sql = read_only_pool(path, 2, true)
                .await
                .map_err(|e| open_error(path, e))?;
            dbs.push(Db {
                index,
                path: path.clone(),
                store,
                pool,
                sql,
            });
        }
        Ok(AppState {
            dbs,
            replays: ReplayCache::new(replay_permits()),
            infos: Mutex::new(HashMap::new()),
            samples: Mutex::new(HashMap::new()),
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

    /// The run's scenario and condition, parsed from its row once.
    pub fn run_info(&self, db: &Db, run: &RunRow) -> Result<RunInfo, PageError> {
        let key = (db.index, run.id);
        if let Some(i) = self.infos.lock().expect("not poisoned").get(&key) {
            return Ok(i.clone());
        }
        let origin = format!("{} run {} (stored scenario)", db.path.display(), run.id);
        let scenario = Scenario::parse(&run.run.scenario_text, &origin)
            .map_err(|e| PageError::internal(e.to_string()))?;
        let condition: Condition = serde_json::from_str(&run.run.condition_json)
            .map_err(|e| PageError::internal(format!("{origin}: unreadable condition ({e})")))?;
        let info = RunInfo {
            condition,
            scenario,
        };
        self.infos
            .lock()
            .expect("not poisoned")
            .insert(key, info.clone());
        Ok(info)
    }

    /// Records a running run's robot count and returns its rate in robots per minute, from
    /// the first sample this server took (or the last minute's, once there is one), when at
    /// least two seconds lie between them.
    pub fn rate(&self, db: usize, run: i64, robots: u64) -> Option<f64> {
        let now = Sample {
            at: Instant::now(),
            robots,
        };
        let mut samples = self.samples.lock().expect("not poisoned");
        let (base, last) = samples.entry((db, run)).or_insert((now, now));
        if robots < last.robots {
            // The file was replaced: start over.
            *base = now;
        }
        *last = now;
        let secs = now.at.duration_since(base.at).as_secs_f64();
        let rate = (secs >= 2.0).then(|| (now.robots - base.robots) as f64 / secs * 60.0);
        if secs > 120.0 {
            // Keep the window near the last minute or two, so the rate follows the run.
            *base = Sample {
                at: now.at - Duration::from_secs(60),
                robots: now.robots - ((now.robots - base.robots) as f64 * 60.0 / secs) as u64,
            };
        }
        rate
    }
}

/// At most this many replays simulate at once: half the cores (at least one), so a burst
/// of replay requests leaves a core to answer pages.
fn replay_permits() -> usize {
    std::thread::available_parallelism().map_or(1, |n| (n.get() / 2).max(1))
}

fn open_error(path: &Path, e: sqlx::Error) -> ServeError {
    ServeError::Open(crate::store::StoreError::Sqlite {
        path: path.to_path_buf(),
        what: "opening the database read-only".into(),
        source: e,
    })
}

/// A pool of read-only connections (SQLite's read-only open: never a write, never the
/// writer's lock); `locked` pools are the SQL page's.
async fn read_only_pool(path: &Path, n: u32, locked: bool) -> Result<SqlitePool, sqlx::Error> {
    let options = SqliteConnectOptions::new()
        .filename(path)
        .read_only(true)
        .create_if_missing(false)
        .busy_timeout(BUSY_TIMEOUT)
        .statement_cache_capacity(if locked { 0 } else { 100 });
    let mut pool = SqlitePoolOptions::new()
        .max_connections(n)
        .min_connections(0);
    if locked {
        pool = pool.after_connect(|conn, _| Box::pin(sql::lock_down(conn)));
    }
    pool.connect_with(options).await
}
