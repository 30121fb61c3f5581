//! The locks on the `/sql` page's connections ([`super::sql`] has the whole list): the
//! authorizer that lets a statement only read, the limits on what one statement may make, the
//! process's SQLite heap cap, and how many queries run at once. The server's state opens its
//! side pools with [`lock_down`], so they live apart from the page.

use libsqlite3_sys as ffi;
use sqlx::sqlite::SqliteConnection;
use std::ffi::{CStr, c_char, c_int, c_void};

/// The longest string or BLOB a query may make, bytes (`SQLITE_LIMIT_LENGTH`): far above
/// any stored value (a genome is 2 568 bytes, a scenario a few kB), far below what would
/// strain the machine.
pub const VALUE_LIMIT: usize = 4 << 20;

/// All of SQLite's heap in the server process at most, bytes (`sqlite3_hard_heap_limit64`):
/// one statement can hold many values of [`VALUE_LIMIT`] bytes at once (one per constant
/// expression), and this is what bounds their sum. The page queries need a few MB.
pub const HEAP_LIMIT: i64 = 160 << 20;

/// Queries run at once at most, across all databases.
pub const AT_ONCE: usize = 2;

/// Longest statement accepted, bytes.
pub const MAX_SQL: usize = 20_000;

/// The longest LIKE or GLOB pattern, bytes (`SQLITE_LIMIT_LIKE_PATTERN_LENGTH`; SQLite's
/// default is 50 000). One match runs inside one step of SQLite's machine, where the 3 s
/// progress handler cannot stop it, and costs about string × pattern: a 20 000-byte pattern
/// over a 1 MB string held a query slot for 23 s. Patterns over stored text are short.
const MAX_PATTERN: c_int = 200;

/// Columns a result may have at most (`SQLITE_LIMIT_COLUMN`; the widest table has 11).
const MAX_COLUMNS: c_int = 100;

pub(super) const SQLITE_OK: c_int = 0;
const SQLITE_DENY: c_int = 1;
/// Authorizer action codes SQLite documents as those a read needs (sqlite3.h).
const SQLITE_FUNCTION: c_int = 31;
const SQLITE_READ: c_int = 20;
const SQLITE_SELECT: c_int = 21;
const SQLITE_RECURSIVE: c_int = 33;

/// The authorizer: reads, selects, recursive CTEs and functions other than
/// `load_extension`; everything else (ATTACH, PRAGMA, writes, transactions, schema changes)
/// is denied when the statement is prepared.
unsafe extern "C" fn authorize(
    _user: *mut c_void,
    action: c_int,
    arg1: *const c_char,
    arg2: *const c_char,
    _db: *const c_char,
    _trigger: *const c_char,
) -> c_int {
    match action {
        SQLITE_READ | SQLITE_SELECT | SQLITE_RECURSIVE => SQLITE_OK,
        SQLITE_FUNCTION => {
            // For SQLITE_FUNCTION the function's name is the second argument (arg2).
            let name = if arg2.is_null() { arg1 } else { arg2 };
            if name.is_null() {
                return SQLITE_DENY;
            }
            // SAFETY: SQLite passes a NUL-terminated string valid for this call.
            let name = unsafe { CStr::from_ptr(name) }.to_bytes();
            if name.eq_ignore_ascii_case(b"load_extension") {
                SQLITE_DENY
            } else {
                SQLITE_OK
            }
        }
        _ => SQLITE_DENY,
    }
}

/// Locks down a new connection of the SQL page's pool: the authorizer, and the limits on
/// the length of a value, of the statement and on the columns of a result.
pub async fn lock_down(conn: &mut SqliteConnection) -> Result<(), sqlx::Error> {
    let mut handle = conn.lock_handle().await?;
    let db = handle.as_raw_handle().as_ptr();
    // SAFETY: `db` is this connection's open handle, held locked for the calls; the
    // callback is a plain function without user data, valid for the program's life.
    let rc = unsafe {
        ffi::sqlite3_limit(db, ffi::SQLITE_LIMIT_LENGTH, VALUE_LIMIT as c_int);
        ffi::sqlite3_limit(db, ffi::SQLITE_LIMIT_SQL_LENGTH, MAX_SQL as c_int);
        ffi::sqlite3_limit(db, ffi::SQLITE_LIMIT_COLUMN, MAX_COLUMNS);
        ffi::sqlite3_limit(db, ffi::SQLITE_LIMIT_LIKE_PATTERN_LENGTH, MAX_PATTERN);
        ffi::sqlite3_set_authorizer(db, Some(authorize), std::ptr::null_mut())
    };
    if rc != SQLITE_OK {
        return Err(sqlx::Error::Protocol(format!(
            "sqlite3_set_authorizer failed with code {rc}"
        )));
    }
    Ok(())
}

/// Caps SQLite's heap in this process at [`HEAP_LIMIT`] (with a soft limit at half of it,
/// where SQLite starts recycling cached pages). Process-wide, so `lamarck serve` sets it for
/// its own process; an allocation beyond it fails the statement that asked ("out of
/// memory"), which then frees what it held.
pub fn limit_sqlite_heap() {
    // SAFETY: plain setters of SQLite's global memory limits, callable at any time.
    unsafe {
        ffi::sqlite3_soft_heap_limit64(HEAP_LIMIT / 2);
        ffi::sqlite3_hard_heap_limit64(HEAP_LIMIT);
    }
}
