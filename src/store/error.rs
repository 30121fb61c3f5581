//! What can go wrong with a lineage database, each variant naming the file and the problem.

use crate::exit::{Exit, ExitClass};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// An error of the lineage store. Every message starts with the database path, so a user
/// running many runs (one file each) knows which file is at fault.
#[derive(Debug, Error)]
pub enum StoreError {
    /// The file exists but does not start with the SQLite header: it was left untouched.
    #[error(
        "{path}: not an SQLite database (its first bytes are not the SQLite header); \
         the file was left untouched: give the path of a lamarck database or of a new file"
    )]
    NotSqlite {
        /// The database path.
        path: PathBuf,
    },
    /// An SQLite database of some other program (tables, but no migrations table).
    #[error(
        "{path}: an SQLite database, but not a lamarck lineage store (it has tables and no \
         _sqlx_migrations table); refusing to add lamarck tables to it"
    )]
    NotLamarck {
        /// The database path.
        path: PathBuf,
    },
    /// Opened read-only, a database with no lamarck tables yet: an empty file, or one a run
    /// is creating this very moment (its migrations table is there, no migration recorded
    /// yet). Said apart from [`StoreError::OlderSchema`], whose advice (open it for writing to
    /// upgrade) would be wrong here, and from [`StoreError::NotLamarck`], which is someone
    /// else's file: a reader polling a run that is starting should simply try again.
    #[error(
        "{path}: no lamarck tables yet (an empty database, or one a run is creating this \
         moment; try again shortly)"
    )]
    NotYetCreated {
        /// The database path.
        path: PathBuf,
    },
    /// The path names a directory.
    #[error("{path}: is a directory; give the path of a database file")]
    IsDirectory {
        /// The database path.
        path: PathBuf,
    },
    /// `open_read_only` was given a path that does not exist.
    #[error("{path}: no such database file (reading never creates one)")]
    Missing {
        /// The database path.
        path: PathBuf,
    },
    /// The directory that should hold a new database does not exist.
    #[error("{path}: cannot create the database: directory {dir} does not exist")]
    NoDirectory {
        /// The database path.
        path: PathBuf,
        /// Its parent directory.
        dir: PathBuf,
    },
    /// The file or its directory cannot be created or written.
    #[error(
        "{path}: cannot create or write the database ({detail}); check that the file and \
         its directory are writable (SQLite also writes {path}-wal and {path}-shm beside it)"
    )]
    ReadOnly {
        /// The database path.
        path: PathBuf,
        /// What SQLite or the OS said.
        detail: String,
    },
    /// The filesystem holding the database has no space left (SQLite's `SQLITE_FULL`). The
    /// failed transaction was rolled back; everything committed before it is intact.
    #[error(
        "{path}: {what}: the disk is full (no space left on the filesystem holding the \
         database); what was stored before is intact: free space, or move {path} (with its \
         -wal file) to a bigger disk, and resume"
    )]
    DiskFull {
        /// The database path.
        path: PathBuf,
        /// What was being done.
        what: String,
    },
    /// SQLite's integrity check failed, or SQLite reported corruption.
    #[error("{path}: the database is corrupted: {detail}")]
    Corrupt {
        /// The database path.
        path: PathBuf,
        /// The first problems `PRAGMA quick_check` (or SQLite) reported.
        detail: String,
    },
    /// The database has a migration this build does not know: a newer lamarck wrote it.
    #[error(
        "{path}: written by a newer lamarck (schema migration {version} is unknown to this \
         build, which knows migrations up to {known}); use the lamarck version that created it"
    )]
    NewerSchema {
        /// The database path.
        path: PathBuf,
        /// The unknown migration version.
        version: i64,
        /// The newest migration this build knows.
        known: i64,
    },
    /// An applied migration differs from this build's migration of the same version.
    #[error(
        "{path}: schema migration {version} in the database differs from this build's \
         migration {version}; the database was made by an incompatible lamarck build"
    )]
    ModifiedSchema {
        /// The database path.
        path: PathBuf,
        /// The migration version whose checksum differs.
        version: i64,
    },
    /// Opened read-only, the database lacks migrations this build needs.
    #[error(
        "{path}: schema is older than this build (migration {version} not applied); open it \
         for writing once (e.g. `lamarck resume`) to upgrade it"
    )]
    OlderSchema {
        /// The database path.
        path: PathBuf,
        /// The first missing migration.
        version: i64,
    },
    /// A row violates the schema's rules (unique slot, parent link, value range, ...).
    #[error("{path}: {what}: rejected by the schema: {detail}")]
    Constraint {
        /// The database path.
        path: PathBuf,
        /// What was being done.
        what: String,
        /// SQLite's message (names the constraint).
        detail: String,
    },
    /// A value that cannot be stored or read back faithfully.
    #[error("{path}: {what}")]
    BadValue {
        /// The database path.
        path: PathBuf,
        /// The value and what is valid.
        what: String,
    },
    /// A row that was asked for does not exist.
    #[error("{path}: {what} does not exist")]
    NotFound {
        /// The database path.
        path: PathBuf,
        /// The missing row, e.g. "robot 17".
        what: String,
    },
    /// The writer task has stopped (after `shutdown`, or it panicked).
    #[error("{path}: the lineage writer has stopped; nothing more can be written")]
    WriterStopped {
        /// The database path.
        path: PathBuf,
    },
    /// Another process holds the writer lock: a second `run` or `resume` of the same file.
    /// Refused before anything is written, so the first writer is not disturbed.
    #[error(
        "{path}: another lamarck process ({holder}) is writing this database (it holds the \
         lock on {lock}); only one `run` or `resume` may write a database at a time: wait for \
         it to finish, or stop it (Ctrl-C or SIGTERM; it stores every finished robot) and then \
         `lamarck resume --db {path}`. Reading it meanwhile (status, lineage, export, report, \
         serve) is fine"
    )]
    Locked {
        /// The database path.
        path: PathBuf,
        /// The lock file.
        lock: PathBuf,
        /// Who holds it, as its lock file says ("pid 123 on host node7").
        holder: String,
    },
    /// The writer lock could not be taken for a reason other than another holder (a
    /// filesystem without `flock` support, for one).
    #[error(
        "{path}: cannot take the writer lock on {lock}: {cause}; put the database on a \
         filesystem that supports file locks (node-local disk does; see docs/cluster.md)"
    )]
    LockFailed {
        /// The database path.
        path: PathBuf,
        /// The lock file.
        lock: PathBuf,
        /// The OS error: in the message's middle, so not also a `source()` that the CLI
        /// would print a second time after it.
        cause: std::io::Error,
    },
    /// Reading the file header failed.
    #[error("{path}: {source}")]
    Io {
        /// The database path.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Any other SQLite or sqlx failure.
    #[error("{path}: {what}: {source}")]
    Sqlite {
        /// The database path.
        path: PathBuf,
        /// What was being done.
        what: String,
        /// The underlying error.
        #[source]
        source: sqlx::Error,
    },
    /// A migration failed for a reason other than the schema checks above.
    #[error("{path}: applying schema migrations: {source}")]
    Migrate {
        /// The database path.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: sqlx::migrate::MigrateError,
    },
}

/// The user's input when the error is about the file the user named (not a database, a newer
/// schema, read-only, corrupted, a row it asked for that does not exist, ...: exit code 2); a
/// runtime failure while using a good one (a full disk, an I/O error, the writer stopping: exit
/// code 1, and the run resumes).
impl ExitClass for StoreError {
    fn exit_class(&self) -> Exit {
        let usage = matches!(
            self,
            StoreError::NotSqlite { .. }
                | StoreError::NotLamarck { .. }
                | StoreError::NotYetCreated { .. }
                | StoreError::IsDirectory { .. }
                | StoreError::Missing { .. }
                | StoreError::NoDirectory { .. }
                | StoreError::ReadOnly { .. }
                | StoreError::Corrupt { .. }
                | StoreError::NewerSchema { .. }
                | StoreError::ModifiedSchema { .. }
                | StoreError::OlderSchema { .. }
                | StoreError::NotFound { .. }
                | StoreError::BadValue { .. }
                | StoreError::Locked { .. }
        );
        if usage { Exit::Usage } else { Exit::Runtime }
    }
}

/// SQLite primary result codes (the low byte of an extended code) that get their own variant.
const SQLITE_READONLY: i64 = 8;
const SQLITE_CORRUPT: i64 = 11;
const SQLITE_FULL: i64 = 13;
const SQLITE_CANTOPEN: i64 = 14;
const SQLITE_CONSTRAINT: i64 = 19;
const SQLITE_NOTADB: i64 = 26;
/// `SQLITE_IOERR_SHMSIZE`: the `-shm` file could not be enlarged. SQLite documents it as a
/// sign that the volume is out of space, and it is what a full disk gives when a database is
/// first opened in WAL mode (before any page reaches the `-wal` file to fail with `FULL`).
const SQLITE_IOERR_SHMSIZE: i64 = 10 | (19 << 8);

/// Turns an sqlx error into the most specific `StoreError`. `NOTADB` is reported as
/// corruption: callers check the header first, so a file that reaches SQLite starts like
/// an SQLite database and is damaged further in.
pub(crate) fn classify(path: &Path, what: impl Into<String>, err: sqlx::Error) -> StoreError {
    let path = path.to_path_buf();
    let what = what.into();
    if let sqlx::Error::Database(db) = &err {
        let code = db.code().and_then(|c| c.parse::<i64>().ok()).unwrap_or(0);
        let detail = db.message().to_string();
        if code == SQLITE_IOERR_SHMSIZE {
            return StoreError::DiskFull { path, what };
        }
        match code & 0xff {
            SQLITE_READONLY | SQLITE_CANTOPEN => {
                return StoreError::ReadOnly {
                    path,
                    detail: format!("{what}: {detail}"),
                };
            }
            SQLITE_CORRUPT | SQLITE_NOTADB => {
                return StoreError::Corrupt {
                    path,
                    detail: format!("{what}: {detail}"),
                };
            }
            SQLITE_CONSTRAINT => return StoreError::Constraint { path, what, detail },
            SQLITE_FULL => return StoreError::DiskFull { path, what },
            _ => {}
        }
    }
    StoreError::Sqlite {
        path,
        what,
        source: err,
    }
}
