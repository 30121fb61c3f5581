//! The lineage store: one SQLite file holding every run, generation, robot and trial
//! (genome, fitness, environment, seed), the source of truth for `resume`, `status`,
//! `lineage`, `export` and `report`.
//!
//! Shape:
//! - [`Store`] is an sqlx pool over one file with async methods taking and returning plain
//!   owned rows ([`rows`]). It is `Clone` (the pool is shared), so readers can keep one while
//!   the writer task owns another.
//! - [`LineageStore`] is the single writer task (the actor of ARCHITECTURE.md); its
//!   [`StoreHandle`] is what the supervisors and robot actors hold. Robots queued together
//!   are committed in one transaction.
//! - The schema lives in `migrations/` (embedded at compile time by `sqlx::migrate!`, so no
//!   database is needed to build) and is documented with example queries in `docs/schema.md`.
//!   Only the runtime-checked `sqlx::query` API is used, for the same reason.
//!
//! Encodings: genomes are BLOBs of little-endian f64 ([`genome`]); u64 seeds are stored as
//! the i64 with the same bit pattern (`seed as i64`, read back with `as u64`), so seeds above
//! `i64::MAX` appear negative in the `sqlite3` shell.
//!
//! Durability: WAL journal with `synchronous = NORMAL`: a committed robot survives the process
//! being killed (what resume needs); the last commits may be lost on power failure, which
//! resume also handles, as it re-runs whatever is absent.

mod columns;
mod dump;
mod error;
pub mod genome;
mod lock;
pub mod merge;
mod model;
mod query;
mod read;
mod rows;
mod view;
mod write;
mod writer;

pub use columns::{RobotColumns, Table, TrialColumns, Values};
pub use error::StoreError;
pub use lock::{lock_path, writer_present};
pub use model::Run;
pub use query::{csv_field, write_generation_stats_csv};
pub use rows::*;
pub use view::{GenerationMeans, GenerationView, RobotView, TrialView};
pub use write::RobotIds;
pub use writer::{LineageStore, StoreHandle};

use error::classify;
use sqlx::Row;
use sqlx::migrate::{MigrateError, Migrator};
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The schema migrations, embedded at compile time.
static MIGRATOR: Migrator = sqlx::migrate!("./migrations");

/// The first 16 bytes of every SQLite 3 database file.
const SQLITE_HEADER: &[u8; 16] = b"SQLite format 3\0";

/// How long a connection waits for another one's write lock before giving up. Long, because
/// a `status` reader and the writer may overlap on a busy disk; failing is never better.
const BUSY_TIMEOUT: Duration = Duration::from_secs(30);

/// The page size of new databases (existing ones keep theirs). SQLite's default 4 KB fits only
/// one 2 568-byte genome BLOB per page, wasting about a third of the file; the measurements
/// behind this value are in docs/schema.md. It must be set before the first table is created
/// and before WAL is enabled, which sqlx's connect options do (they send `page_size` first).
pub const PAGE_SIZE: u32 = 16384;

/// The oldest schema version readers read as it is, without an upgrade: every migration after
/// it keeps the tables and columns that readers select (0002 moved the trials to `trial_rows`
/// and left a view `trials` with the old columns and values), so `status`, `lineage`,
/// `export`, `report`, `serve` and `merge` read a schema-1 database unchanged.
const READS_AS_IS_FROM: i64 = 1;

/// Connections per pool: one writer at a time anyway (SQLite), a few readers in WAL mode.
const MAX_CONNECTIONS: u32 = 4;

/// A lineage database.
#[derive(Clone, Debug)]
pub struct Store {
    pool: SqlitePool,
    path: Arc<PathBuf>,
    /// The writer lock of a store opened for writing, shared by its clones and released by
    /// [`Store::close`] (or when the last clone is dropped, or the process dies).
    lock: Option<Arc<Mutex<Option<lock::WriterLock>>>>,
    /// Opened read-only as immutable (see [`Store::open_read_only`]): what
    /// [`Store::side_pool`] repeats.
    immutable: bool,
}

impl Store {
    /// Opens the database at `path` for reading and writing, creating it if missing, and
    /// brings its schema up to date (WAL journal, foreign keys on, busy timeout). Before
    /// anything is written to an existing file, its header is checked (so a text file is
    /// reported and left byte-for-byte unchanged) and then, over a read-only connection,
    /// that it is a lamarck store, without migrations newer than this build's, and that it
    /// passes `PRAGMA quick_check` (resume is about to build on it): a database failing any
    /// of these is left unchanged too.
    ///
    /// Only one process may have a database open this way: the first takes an exclusive lock
    /// on `PATH.lock` (see [`lock_path`]) before anything is written or scanned, and any other
    /// gets [`StoreError::Locked`] at once. Readers ([`Store::open_read_only`]) never take it.
    pub async fn open(path: impl AsRef<Path>) -> Result<Store, StoreError> {
        let path = path.as_ref().to_path_buf();
        let exists = check_file(&path)?;
        if !exists {
            let dir = match path.parent() {
                Some(d) if d.as_os_str().is_empty() => Path::new("."),
                Some(d) => d,
                None => Path::new("."),
            };
            if !dir.is_dir() {
                return Err(StoreError::NoDirectory {
                    dir: dir.to_path_buf(),
                    path,
                });
            }
        }
        let lock = lock::WriterLock::acquire(&path)?;
        if exists && std::fs::metadata(&path).is_ok_and(|m| m.len() > 0) {
            // Inspect through a read-only connection first: a foreign, newer or corrupted
            // database is reported without a single byte written to it (switching to WAL
            // alone would rewrite the header).
            let probe = Store::connect_read_only(path.clone(), false).await?;
            let checked = probe.check_schema(SchemaUse::Upgrade).await;
            let checked = match checked {
                Ok(()) => probe.quick_check().await,
                Err(e) => Err(e),
            };
            probe.close().await;
            checked?;
        }
        let options = SqliteConnectOptions::new()
            .filename(&path)
            .create_if_missing(true)
            .page_size(PAGE_SIZE)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .foreign_keys(true)
            .busy_timeout(BUSY_TIMEOUT);
        let pool = connect(&path, options).await?;
        let store = Store {
            pool,
            path: Arc::new(path),
            lock: Some(Arc::new(Mutex::new(Some(lock)))),
            immutable: false,
        };
        MIGRATOR
            .run(&store.pool)
            .await
            .map_err(|e| store.migrate_error(e))?;
        // SQLite silently opens a write-protected file read-only; make one real page write
        // (rolled back) so that shows up here, not at the first robot of a long run.
        let what = "checking that the database is writable";
        let mut tx = store.begin().await?;
        sqlx::query("UPDATE _sqlx_migrations SET description = description")
            .execute(&mut *tx)
            .await
            .map_err(|e| store.err(what, e))?;
        tx.rollback().await.map_err(|e| store.err(what, e))?;
        Ok(store)
    }

    /// Opens an existing database for reading only (status, lineage, export, report). A
    /// missing path is an error and creates nothing. The schema must be this build's (no
    /// unknown or modified migrations), or an older one that reads the same
    /// ([`READS_AS_IS_FROM`]). No integrity scan is made here (it reads
    /// the whole file); SQLite still reports corruption it meets as [`StoreError::Corrupt`],
    /// and [`Store::quick_check`] runs the scan on demand.
    pub async fn open_read_only(path: impl AsRef<Path>) -> Result<Store, StoreError> {
        let path = path.as_ref().to_path_buf();
        if !check_file(&path)? {
            return Err(StoreError::Missing { path });
        }
        let store = Store::connect_read_only(path.clone(), false).await?;
        match store.check_schema(SchemaUse::ReadAsIs).await {
            Ok(()) => Ok(store),
            // A WAL database in a directory this process cannot write (a read-only mount, an
            // archive): SQLite cannot create the `-shm` file every WAL reader needs. With no
            // `-wal` content the main file holds every committed row, and no writer can be
            // running (it would need to create the `-wal` here), so reading it as immutable
            // is exact. With `-wal` content it would not be: the original error stands.
            Err(StoreError::ReadOnly { .. }) if !has_wal_content(&path) => {
                store.pool.close().await;
                let store = Store::connect_read_only(path, true).await?;
                store.check_schema(SchemaUse::ReadAsIs).await?;
                Ok(store)
            }
            Err(e) => Err(e),
        }
    }

    async fn connect_read_only(path: PathBuf, immutable: bool) -> Result<Store, StoreError> {
        let pool = connect(&path, read_only_options(&path, immutable)).await?;
        Ok(Store {
            pool,
            path: Arc::new(path),
            lock: None,
            immutable,
        })
    }

    /// Another pool of at most `connections` connections to this read-only store's file,
    /// opened as the store was (read-only; immutable when [`Store::open_read_only`] fell back
    /// to it) but without a statement cache, each new connection handed to `setup` first: for
    /// SQL that lamarck did not write, which `serve`'s SQL page runs on connections its
    /// `setup` locks down (an authorizer and size limits). A store opened for writing offers
    /// none: foreign SQL never gets a connection that could write.
    pub async fn side_pool<F>(&self, connections: u32, setup: F) -> Result<SqlitePool, StoreError>
    where
        F: for<'c> Fn(
                &'c mut sqlx::SqliteConnection,
                sqlx::pool::PoolConnectionMetadata,
            ) -> futures_util::future::BoxFuture<'c, Result<(), sqlx::Error>>
            + Send
            + Sync
            + 'static,
    {
        if self.lock.is_some() {
            return Err(
                self.bad("a side pool for foreign SQL is offered only on a read-only store".into())
            );
        }
        SqlitePoolOptions::new()
            .max_connections(connections.max(1))
            .min_connections(0)
            .after_connect(setup)
            .connect_with(read_only_options(&self.path, self.immutable).statement_cache_capacity(0))
            .await
            .map_err(|e| self.err("opening a read-only connection", e))
    }

    /// The database path (for messages).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Runs `PRAGMA quick_check` (a full scan of the file, without the slower index
    /// cross-checks of `integrity_check`).
    pub async fn quick_check(&self) -> Result<(), StoreError> {
        let rows = sqlx::query("PRAGMA quick_check")
            .fetch_all(&self.pool)
            .await
            .map_err(|e| self.err("running PRAGMA quick_check", e))?;
        let lines: Vec<String> = rows
            .iter()
            .filter_map(|r| r.try_get::<String, _>(0).ok())
            .collect();
        if lines.len() == 1 && lines[0] == "ok" {
            return Ok(());
        }
        let mut detail: Vec<&str> = lines.iter().take(3).map(String::as_str).collect();
        if lines.len() > 3 {
            detail.push("...");
        }
        Err(StoreError::Corrupt {
            path: self.path.to_path_buf(),
            detail: format!("PRAGMA quick_check: {}", detail.join("; ")),
        })
    }

    /// Closes every connection (checkpointing the WAL into the main file). Clones of this
    /// store, the writer task's included, cannot be used afterwards. A writer's store is left
    /// as one file (no `-wal`, no `-shm`) unless another process still has it open: see
    /// [`fold_wal`].
    pub async fn close(&self) {
        self.pool.close().await;
        if let Some(lock) = &self.lock {
            let held = lock.lock().unwrap_or_else(|p| p.into_inner()).take();
            if held.is_some() {
                fold_wal(&self.path).await;
            }
            // After the fold: the next writer must not start before the WAL is folded in.
            drop(held);
        }
    }

    /// Wraps an sqlx error with this store's path and what was being done.
    fn err(&self, what: impl Into<String>, e: sqlx::Error) -> StoreError {
        classify(&self.path, what, e)
    }

    /// Compares the applied migrations with this build's, without writing anything. A
    /// database with tables but no migrations table belongs to another program (adding
    /// lamarck tables would modify someone else's file); one without any table is a new,
    /// empty database, fine to migrate but not to read.
    async fn check_schema(&self, usage: SchemaUse) -> Result<(), StoreError> {
        let row = sqlx::query(
            "SELECT count(*), coalesce(sum(name = '_sqlx_migrations'), 0) \
             FROM sqlite_master WHERE type = 'table'",
        )
        .fetch_one(&self.pool)
        .await
        .map_err(|e| self.err("reading the schema", e))?;
        let tables: i64 = row.get(0);
        let has_migrations: i64 = row.get(1);
        if has_migrations == 0 {
            return match (tables, usage) {
                (0, SchemaUse::Upgrade) => Ok(()),
                (0, _) => Err(StoreError::NotYetCreated {
                    path: self.path.to_path_buf(),
                }),
                _ => Err(StoreError::NotLamarck {
                    path: self.path.to_path_buf(),
                }),
            };
        }
        let applied =
            sqlx::query("SELECT version, checksum FROM _sqlx_migrations ORDER BY version")
                .fetch_all(&self.pool)
                .await
                .map_err(|e| self.err("reading _sqlx_migrations", e))?;
        let known = latest_known();
        for row in &applied {
            let version: i64 = row.get(0);
            let checksum: Vec<u8> = row.get(1);
            match MIGRATOR.iter().find(|m| m.version == version) {
                None => {
                    return Err(StoreError::NewerSchema {
                        path: self.path.to_path_buf(),
                        version,
                        known,
                    });
                }
                Some(m) if *m.checksum != *checksum => {
                    return Err(StoreError::ModifiedSchema {
                        path: self.path.to_path_buf(),
                        version,
                    });
                }
                Some(_) => {}
            }
        }
        if usage == SchemaUse::ReadAsIs && applied.is_empty() {
            return Err(StoreError::NotYetCreated {
                path: self.path.to_path_buf(),
            });
        }
        if usage == SchemaUse::ReadAsIs
            && let Some(m) = MIGRATOR.iter().find(|m| {
                m.version <= READS_AS_IS_FROM
                    && !applied.iter().any(|r| r.get::<i64, _>(0) == m.version)
            })
        {
            return Err(StoreError::OlderSchema {
                path: self.path.to_path_buf(),
                version: m.version,
            });
        }
        Ok(())
    }

    fn migrate_error(&self, e: MigrateError) -> StoreError {
        let path = self.path.to_path_buf();
        match e {
            MigrateError::VersionMissing(version) => StoreError::NewerSchema {
                path,
                version,
                known: latest_known(),
            },
            MigrateError::VersionMismatch(version) => StoreError::ModifiedSchema { path, version },
            MigrateError::Execute(e) => classify(&path, "applying schema migrations", e),
            MigrateError::ExecuteMigration(e, v) => {
                classify(&path, format!("applying schema migration {v}"), e)
            }
            other => StoreError::Migrate {
                path,
                source: other,
            },
        }
    }
}

/// What an opened database's schema is checked for.
#[derive(Clone, Copy, PartialEq, Eq)]
enum SchemaUse {
    /// About to be migrated: older is fine, an empty database too.
    Upgrade,
    /// Read as it is: it must be this build's schema, or an older one readers still read
    /// ([`READS_AS_IS_FROM`]).
    ReadAsIs,
}

/// The newest migration version of this build.
fn latest_known() -> i64 {
    MIGRATOR.iter().map(|m| m.version).max().unwrap_or(0)
}

/// Whether `path` exists; if it does, that it is a file whose first bytes are the SQLite
/// header (or that it is empty, which SQLite treats as a new database). Reads only.
fn check_file(path: &Path) -> Result<bool, StoreError> {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
        Err(source) => {
            return Err(StoreError::Io {
                path: path.to_path_buf(),
                source,
            });
        }
    };
    if meta.is_dir() {
        return Err(StoreError::IsDirectory {
            path: path.to_path_buf(),
        });
    }
    if meta.len() == 0 {
        return Ok(true);
    }
    let has_header = has_sqlite_header(path).map_err(|source| StoreError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if !has_header {
        return Err(StoreError::NotSqlite {
            path: path.to_path_buf(),
        });
    }
    Ok(true)
}

/// Whether the file at `path` starts with the SQLite header. Reads 16 bytes.
fn has_sqlite_header(path: &Path) -> std::io::Result<bool> {
    let mut head = Vec::with_capacity(16);
    std::fs::File::open(path)?.take(16).read_to_end(&mut head)?;
    Ok(head.as_slice() == SQLITE_HEADER)
}

/// Whether two paths name the same existing file (`./a.db`, `a.db` and a symlink to it are
/// one); a path that does not exist names no file yet, so it is no other path's. Commands that
/// take several databases refuse one given twice with it: its runs would count twice.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The files SQLite and lamarck keep beside a database, by the suffix appended to its path.
pub(crate) const SIDE_FILES: [&str; 4] = ["-wal", "-shm", "-journal", ".lock"];

/// Whether writing a file at `path` would destroy a database: it is an SQLite database file,
/// or one of the [`SIDE_FILES`] beside one. Why: `export --out`, `compare --runs` and
/// `calibrate --out` take any path, and a researcher's slip (`--out run.db`) must not replace
/// the run it meant to read. Reads only, and only regular files: opening a pipe, a FIFO or a
/// terminal (`--out /dev/stdout`) to read would block. A missing or unreadable file is no
/// database.
pub fn is_database_file(path: &Path) -> bool {
    let database = |p: &Path| {
        std::fs::metadata(p).is_ok_and(|m| m.is_file()) && has_sqlite_header(p).unwrap_or(false)
    };
    if database(path) {
        return true;
    }
    // A side file's name is its database's name and a suffix ([`beside`]). A name that is
    // not UTF-8 cannot be cut by suffix here; lamarck's own databases have UTF-8 names.
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    SIDE_FILES.iter().any(|suffix| {
        name.strip_suffix(suffix)
            .is_some_and(|db| !db.is_empty() && database(&path.with_file_name(db)))
    })
}

/// Folds the WAL into the main file over one lone connection and closes it, which removes
/// `-wal` and `-shm`. Why, after the pool has closed: SQLite removes them only when the
/// connection closing last checkpoints and holds the shared memory alone, and how many
/// connections the pool opened and the order they closed in are the pool's business (a CI
/// run once found `-shm` or `-wal` beside a database its writer had closed). A finished
/// database that is one file is what copying it or reading it from a read-only directory
/// ([`Store::open_read_only`]) needs. Best effort: if it fails, the WAL stays, and the next
/// open reads or folds it in as usual. PASSIVE and no busy wait: a reader in another process
/// (`serve`, `status`) must not hold up the end of a run; with one there, SQLite keeps the
/// files anyway.
async fn fold_wal(path: &Path) {
    use sqlx::Connection;
    // Already one file (the usual case): a connection would only make both files again.
    if !beside(path, "-wal").exists() && !beside(path, "-shm").exists() {
        return;
    }
    let options = SqliteConnectOptions::new()
        .filename(path)
        .create_if_missing(false)
        .busy_timeout(Duration::ZERO);
    if let Ok(mut conn) = sqlx::SqliteConnection::connect_with(&options).await {
        let _ = sqlx::query("PRAGMA wal_checkpoint(PASSIVE)")
            .execute(&mut conn)
            .await;
        let _ = conn.close().await;
    }
}

/// The file SQLite or lamarck keeps beside a database: its path with `suffix` appended
/// (`-wal`, `-shm`, `.lock`).
fn beside(db: &Path, suffix: &str) -> PathBuf {
    let mut p = db.as_os_str().to_owned();
    p.push(suffix);
    PathBuf::from(p)
}

/// Whether `DB-wal` beside the database holds anything (committed rows not yet checkpointed
/// into the main file). An unreadable one counts as holding something.
fn has_wal_content(path: &Path) -> bool {
    match std::fs::metadata(beside(path, "-wal")) {
        Ok(m) => m.len() > 0,
        Err(e) => e.kind() != std::io::ErrorKind::NotFound,
    }
}

/// The connect options of every read-only open: SQLite's read-only flag (never a write, never
/// the writer's lock), never creating the file, and `immutable` when there is no `-shm` to
/// be had (see [`Store::open_read_only`]).
fn read_only_options(path: &Path, immutable: bool) -> SqliteConnectOptions {
    SqliteConnectOptions::new()
        .filename(path)
        .read_only(true)
        .immutable(immutable)
        .create_if_missing(false)
        .busy_timeout(BUSY_TIMEOUT)
}

/// Opens the pool; its first connection runs the pragmas, so open-time failures surface here.
async fn connect(path: &Path, options: SqliteConnectOptions) -> Result<SqlitePool, StoreError> {
    SqlitePoolOptions::new()
        .max_connections(MAX_CONNECTIONS)
        .min_connections(0)
        .connect_with(options)
        .await
        .map_err(|e| classify(path, "opening the database", e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_database_and_its_side_files_count_as_databases_and_nothing_else_does() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let db = d.join("a.db");
        let mut bytes = SQLITE_HEADER.to_vec();
        bytes.resize(4096, 0);
        std::fs::write(&db, bytes).unwrap();
        assert!(is_database_file(&db));
        // A side file is named by its database's path, whether it exists now or not.
        for suffix in SIDE_FILES {
            assert!(is_database_file(&beside(&db, suffix)), "{suffix}");
        }
        let notes = d.join("notes.txt");
        std::fs::write(&notes, "SQLite format 2, a text about databases").unwrap();
        for p in [
            notes.clone(),
            beside(&notes, "-wal"),
            beside(&notes, ".lock"),
            d.join("missing.db"),
            d.join("-wal"),
            d.to_path_buf(),
        ] {
            assert!(!is_database_file(&p), "{}", p.display());
        }
        // A FIFO is not read (opening it to read would wait for a writer that never comes).
        let fifo = d.join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let (tx, rx) = std::sync::mpsc::channel();
            let f = fifo.clone();
            std::thread::spawn(move || tx.send(is_database_file(&f)));
            let answer = rx.recv_timeout(Duration::from_secs(10));
            assert_eq!(answer, Ok(false), "is_database_file blocked on a FIFO");
        }
    }
}
