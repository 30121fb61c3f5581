//! `/sql?db=D&q=SELECT…`: one read-only SELECT against one database, shown as a table (and
//! downloadable as CSV or JSON: `&format=csv`).
//!
//! Each lock is enough for what it guards:
//! - the connection is opened with SQLite's read-only flag, so nothing can be written;
//! - [`single_select`] accepts exactly one statement that starts with `SELECT` or `WITH`
//!   (a second statement after a `;` is refused, so nothing rides along);
//! - an authorizer ([`super::lockdown::lock_down`], `sqlite3_set_authorizer`) lets the statement read tables
//!   and call functions, and denies everything else SQLite would do for it: `ATTACH`,
//!   `PRAGMA`, writes, transactions, and the `load_extension` function;
//! - what one query can make is capped: no value longer than [`VALUE_LIMIT`] bytes (SQLite's
//!   length limit, so `zeroblob(1000000000)` fails at once instead of allocating a
//!   gigabyte), all of SQLite's memory in the server under [`HEAP_LIMIT`] (what many capped
//!   values in one statement could otherwise add up to), at most [`ROW_LIMIT`] rows read, a
//!   BLOB shown as its size without its bytes being copied out, and a progress handler
//!   stopping the query after [`TIME_LIMIT`] (every expression now ends quickly, so the
//!   handler gets its turn);
//! - at most [`AT_ONCE`] queries run at a time, across all databases; another waits up to
//!   [`QUEUE_WAIT`] and then gets a 503, so a burst of requests cannot stack up queries.
//!
//! The query runs on the blocking thread pool through SQLite's C API on a connection of the
//! store's locked-down side pool ([`crate::store::Store::side_pool`]): a cell is read as
//! what it is (a BLOB by `sqlite3_column_bytes` alone), where sqlx would copy every value.

use super::error::PageError;
use super::layout;
use super::lockdown::{AT_ONCE, HEAP_LIMIT, MAX_SQL, SQLITE_OK, VALUE_LIMIT};
use super::request::Params;
use super::state::{AppState, Db};
use super::table::{self, Ask, DataTable, Value, blob_text};
use crate::ids::{FIRST_ROBOT, FIRST_TRIAL, split_robot_id, trial_index, trial_robot};
use axum::extract::State;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use libsqlite3_sys as ffi;
use maud::{Markup, html};

use std::ffi::{CStr, c_char, c_int};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Rows shown on the page at most.
pub const ROW_LIMIT: usize = 1000;

/// Rows a CSV or JSON download holds at most.
pub const DOWNLOAD_ROW_LIMIT: usize = 100_000;

/// Bytes of cell text a download holds at most (then it ends, marked truncated).
pub const DOWNLOAD_BYTES: usize = 32 << 20;

/// A query running longer is interrupted.
pub const TIME_LIMIT: Duration = Duration::from_secs(3);

/// How long a query waits for its turn before it is refused with a 503.
pub const QUEUE_WAIT: Duration = Duration::from_secs(2);

/// Characters of a text cell shown on the page.
const MAX_CELL: usize = 300;

/// What one cell counts against a result's byte limit besides its text: about the memory of
/// its value in the table (32 bytes) rounded up. Why: a download of 100 000 rows of 100
/// integer columns counted only text and NULL cells, and its JSON took 2.8 GB.
const CELL_COST: usize = 40;

/// The README's example queries (docs/schema.md has more), one click away.
pub const EXAMPLES: &[(&str, &str)] = &[
    (
        "Mean fitness per generation of run 1",
        "SELECT generation, mean_fitness FROM generations WHERE run_id = 1",
    ),
    (
        "Ancestry of the best robot of run 1's last generation",
        "WITH RECURSIVE ancestry(id, depth) AS (
    SELECT id, 0 FROM (SELECT id FROM robots WHERE run_id = 1
                       ORDER BY generation DESC, fitness DESC LIMIT 1)
    UNION ALL
    SELECT r.parent_id, a.depth + 1 FROM ancestry a JOIN robots r ON r.id = a.id
    WHERE r.parent_id IS NOT NULL
)
SELECT a.depth, r.id, r.generation, r.slot, r.body, r.fitness, r.before_fitness
FROM ancestry a JOIN robots r ON r.id = a.id ORDER BY a.depth;",
    ),
    (
        "Inherited trials that improved an offspring",
        "SELECT c.id AS robot, c.generation, t.idx AS trial, s.fitness AS on_parent,
       t.fitness AS on_offspring, t.fitness - s.fitness AS gain
FROM trials t
JOIN trials s ON s.id = t.source_trial_id
JOIN robots c ON c.id = t.robot_id
WHERE t.fitness > s.fitness
ORDER BY gain DESC LIMIT 20;",
    ),
    (
        "Mean fitness per generation and condition",
        "SELECT ru.condition, r.generation, count(DISTINCT r.run_id) AS runs,
       avg(r.fitness) AS mean_fitness, avg(r.before_fitness) AS mean_before
FROM robots r JOIN runs ru ON ru.id = r.run_id
GROUP BY ru.condition, r.generation ORDER BY ru.condition, r.generation;",
    ),
];

/// Checks that `sql` is one statement starting with `SELECT` or `WITH`; returns it without
/// its trailing `;`. String literals, quoted names and comments are skipped when looking for
/// a `;`, so one inside them is fine.
pub fn single_select(sql: &str) -> Result<&str, String> {
    if sql.len() > MAX_SQL {
        return Err(format!(
            "the statement is {} bytes; at most {MAX_SQL} are accepted",
            sql.len()
        ));
    }
    let b = sql.as_bytes();
    let mut i = 0;
    let mut end: Option<usize> = None; // position of the first `;` outside quotes/comments
    let mut first_word: Option<(usize, usize)> = None;
    while i < b.len() {
        let c = b[i];
        match c {
            b'\'' | b'"' | b'`' | b'[' => {
                let close = if c == b'[' { b']' } else { c };
                i += 1;
                loop {
                    match b.get(i) {
                        None => return Err("a quoted string or name is not closed".into()),
                        Some(&x) if x == close => {
                            // A doubled quote is an escaped quote (not for [...]).
                            if close != b']' && b.get(i + 1) == Some(&close) {
                                i += 2;
                                continue;
                            }
                            i += 1;
                            break;
                        }
                        Some(_) => i += 1,
                    }
                }
                if end.is_some() {
                    return Err(multiple());
                }
                first_word.get_or_insert((0, 0));
                continue;
            }
            b'-' if b.get(i + 1) == Some(&b'-') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i < b.len() && !(b[i] == b'*' && b.get(i + 1) == Some(&b'/')) {
                    i += 1;
                }
                i += 2;
                continue;
            }
            b';' => {
                end.get_or_insert(i);
            }
            _ if c.is_ascii_whitespace() => {}
            _ => {
                if end.is_some() {
                    return Err(multiple());
                }
                if first_word.is_none() {
                    let start = i;
                    while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                        i += 1;
                    }
                    let e = i.max(start + 1);
                    first_word = Some((start, e));
                    i = e;
                    continue;
                }
            }
        }
        i += 1;
    }
    let Some((s, e)) = first_word else {
        return Err("the statement is empty; write one SELECT".into());
    };
    let word = sql.get(s..e).unwrap_or_default().to_ascii_uppercase();
    if word != "SELECT" && word != "WITH" {
        return Err(format!(
            "only one SELECT statement is run here (it may start with WITH); this one starts \
             with {:?}",
            sql.get(s..e).unwrap_or_default()
        ));
    }
    Ok(&sql[..end.unwrap_or(sql.len())])
}

fn multiple() -> String {
    "only one statement is run here; remove everything after the first ';'".into()
}

/// What a query may return: rows, characters per text cell, bytes of text in all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Rows at most.
    pub rows: usize,
    /// Characters of a text cell kept (the rest is summarised).
    pub chars: usize,
    /// Bytes of text in all (then the result ends, marked truncated).
    pub bytes: usize,
}

impl Limits {
    /// The page's: [`ROW_LIMIT`] rows of cells cut to [`MAX_CELL`] characters.
    pub const PAGE: Limits = Limits {
        rows: ROW_LIMIT,
        chars: MAX_CELL,
        bytes: ROW_LIMIT * 100 * (MAX_CELL + CELL_COST),
    };
    /// A download's: [`DOWNLOAD_ROW_LIMIT`] rows of whole cells, [`DOWNLOAD_BYTES`] in all.
    pub const DOWNLOAD: Limits = Limits {
        rows: DOWNLOAD_ROW_LIMIT,
        chars: usize::MAX,
        bytes: DOWNLOAD_BYTES,
    };
}

/// A query's result.
#[derive(Debug, Clone, PartialEq)]
pub struct SqlResult {
    /// The rows (as a data table named `result`).
    pub table: DataTable,
    /// Wall time of the query.
    pub elapsed: Duration,
}

/// Why a query failed, as SQLite said it.
#[derive(Debug, Clone, PartialEq)]
enum Failure {
    /// The progress handler stopped it at [`TIME_LIMIT`].
    Interrupted,
    /// A value would have exceeded [`VALUE_LIMIT`].
    TooBig,
    /// SQLite's heap reached [`HEAP_LIMIT`].
    NoMemory,
    /// The authorizer or the read-only check refused it.
    Denied(String),
    /// The file could not be read as a database (SQLite's CORRUPT, NOTADB, IOERR or
    /// CANTOPEN): a fault of the database or the disk, not of the query.
    Damaged(String),
    /// A writer held a lock the read could not wait out (BUSY or LOCKED).
    Busy(String),
    /// Anything else (a syntax error, an unknown column, …).
    Sqlite(String),
}

impl Failure {
    /// The status of the page that says it: the query's fault is a 400; the database's is a
    /// 500 and a lock a 503, since the same query may work on a sound file or a moment later.
    fn status(&self) -> StatusCode {
        match self {
            Failure::Damaged(_) => StatusCode::INTERNAL_SERVER_ERROR,
            Failure::Busy(_) => StatusCode::SERVICE_UNAVAILABLE,
            _ => StatusCode::BAD_REQUEST,
        }
    }

    fn message(&self, db: &Path) -> String {
        match self {
            Failure::Interrupted => format!(
                "the query ran longer than {} s and was stopped; add a LIMIT or a WHERE that \
                 uses an index (docs/schema.md lists them)",
                TIME_LIMIT.as_secs()
            ),
            Failure::TooBig => format!(
                "the query made a string or BLOB longer than {} MB, the most a value may be \
                 here; stored values are far smaller (a genome is 2 568 bytes)",
                VALUE_LIMIT >> 20
            ),
            Failure::NoMemory => format!(
                "the query needed more memory than the SQL page allows ({} MB for all of \
                 SQLite in this server) and was stopped",
                HEAP_LIMIT >> 20
            ),
            Failure::Denied(m) => format!(
                "not allowed here: {m}; the SQL page reads only (no ATTACH, PRAGMA, \
                 load_extension or writes)"
            ),
            Failure::Damaged(m) => format!(
                "{} could not be read: SQLite: {m}; the file may be damaged (`lamarck status \
                 --check {}` scans it), or the disk failed",
                db.display(),
                db.display()
            ),
            Failure::Busy(m) => format!(
                "{} is locked by a writer (SQLite: {m}); try again in a moment",
                db.display()
            ),
            Failure::Sqlite(m) => format!("SQLite: {m}"),
        }
    }
}

/// Runs one checked SELECT on database `db`'s locked-down pool within `limits`, waiting
/// for its turn among the [`AT_ONCE`] queries that may run.
pub async fn run_select(
    state: &AppState,
    db: &Db,
    sql: &str,
    limits: Limits,
) -> Result<SqlResult, PageError> {
    let sql = single_select(sql)
        .map_err(PageError::bad_request)?
        .to_string();
    let permit = tokio::time::timeout(QUEUE_WAIT, state.sql_turns.clone().acquire_owned())
        .await
        .map_err(|_| PageError {
            status: StatusCode::SERVICE_UNAVAILABLE,
            message: format!(
                "{AT_ONCE} SQL queries are running already and none finished within {} s; \
                 try again in a few seconds",
                QUEUE_WAIT.as_secs()
            ),
        })?
        .expect("the semaphore is never closed");
    let mut conn = db.sql.acquire().await.map_err(|e| {
        PageError::internal(format!(
            "{}: opening a read-only connection: {e}",
            db.path.display()
        ))
    })?;
    let rt = tokio::runtime::Handle::current();
    let (outcome, elapsed) = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        let mut handle = rt.block_on(conn.lock_handle())?;
        // Timed from here: waiting for a blocking thread or for the handle on a loaded machine
        // is not the query running long, for the limit or for the time the page shows.
        let started = Instant::now();
        let deadline = started + TIME_LIMIT;
        handle.set_progress_handler(100, move || Instant::now() < deadline);
        let raw = handle.as_raw_handle().as_ptr();
        // SAFETY: the handle is locked for this thread (sqlx's worker makes no call on it
        // meanwhile) and stays open for the call.
        let result = unsafe { execute(raw, &sql, limits) };
        handle.remove_progress_handler();
        let elapsed = started.elapsed();
        drop(handle);
        drop(conn);
        Ok::<_, sqlx::Error>((result, elapsed))
    })
    .await
    .map_err(|e| PageError::internal(format!("the query's task failed: {e}")))?
    .map_err(|e| PageError::internal(format!("reading the database: {e}")))?;
    match outcome {
        Ok(table) => Ok(SqlResult { table, elapsed }),
        Err(f) => Err(PageError {
            status: f.status(),
            message: f.message(&db.path),
        }),
    }
}

/// Finalizes a prepared statement when dropped.
struct Statement(*mut ffi::sqlite3_stmt);

impl Drop for Statement {
    fn drop(&mut self) {
        // SAFETY: the statement was prepared on a connection still open, and is finalized once.
        unsafe {
            ffi::sqlite3_finalize(self.0);
        }
    }
}

/// SQLite's message for the connection's last error.
///
/// # Safety
/// `db` must be an open connection handle.
unsafe fn errmsg(db: *mut ffi::sqlite3) -> String {
    // SAFETY: sqlite3_errmsg returns a NUL-terminated string owned by the connection.
    unsafe { CStr::from_ptr(ffi::sqlite3_errmsg(db)) }
        .to_string_lossy()
        .into_owned()
}

/// Classifies a failed prepare or step.
///
/// # Safety
/// `db` must be an open connection handle.
unsafe fn failure(db: *mut ffi::sqlite3, rc: c_int) -> Failure {
    // SAFETY: the caller's.
    let msg = unsafe { errmsg(db) };
    match rc & 0xff {
        ffi::SQLITE_INTERRUPT => Failure::Interrupted,
        ffi::SQLITE_TOOBIG => Failure::TooBig,
        ffi::SQLITE_NOMEM => Failure::NoMemory,
        ffi::SQLITE_AUTH => Failure::Denied(msg),
        ffi::SQLITE_CORRUPT | ffi::SQLITE_NOTADB | ffi::SQLITE_IOERR | ffi::SQLITE_CANTOPEN => {
            Failure::Damaged(msg)
        }
        ffi::SQLITE_BUSY | ffi::SQLITE_LOCKED => Failure::Busy(msg),
        _ if msg.contains("not authorized") || msg.contains("prohibited") => Failure::Denied(msg),
        _ => Failure::Sqlite(msg),
    }
}

/// Prepares `sql` and steps through its rows within `limits`.
///
/// # Safety
/// `db` must be an open connection handle that no other thread uses during the call.
unsafe fn execute(db: *mut ffi::sqlite3, sql: &str, limits: Limits) -> Result<DataTable, Failure> {
    let mut raw: *mut ffi::sqlite3_stmt = std::ptr::null_mut();
    let mut tail: *const c_char = std::ptr::null();
    let len = c_int::try_from(sql.len()).map_err(|_| Failure::TooBig)?;
    // SAFETY: `sql` is valid for `len` bytes; SQLite writes the statement and tail pointers.
    let rc = unsafe { ffi::sqlite3_prepare_v2(db, sql.as_ptr().cast(), len, &mut raw, &mut tail) };
    if rc != SQLITE_OK {
        // SAFETY: the caller's.
        return Err(unsafe { failure(db, rc) });
    }
    if raw.is_null() {
        return Err(Failure::Sqlite("the statement is empty".into()));
    }
    let stmt = Statement(raw);
    // SAFETY: `stmt` is a prepared statement of `db`, alive until `stmt` drops.
    unsafe {
        if ffi::sqlite3_stmt_readonly(stmt.0) == 0 {
            return Err(Failure::Denied("the statement would write".into()));
        }
        let n = ffi::sqlite3_column_count(stmt.0);
        let columns: Vec<String> = (0..n)
            .map(|i| {
                let p = ffi::sqlite3_column_name(stmt.0, i);
                if p.is_null() {
                    format!("column {i}")
                } else {
                    CStr::from_ptr(p).to_string_lossy().into_owned()
                }
            })
            .collect();
        let mut table = DataTable {
            name: "result".into(),
            columns,
            rows: Vec::new(),
            truncated: false,
        };
        let mut bytes = 0usize;
        loop {
            match ffi::sqlite3_step(stmt.0) {
                ffi::SQLITE_ROW => {}
                ffi::SQLITE_DONE => break,
                rc => return Err(failure(db, rc)),
            }
            if table.rows.len() == limits.rows || bytes > limits.bytes {
                table.truncated = true;
                break;
            }
            let row: Vec<Value> = (0..n)
                .map(|i| cell(stmt.0, i, limits.chars, &mut bytes))
                .collect();
            table.rows.push(row);
        }
        Ok(table)
    }
}

/// Column `i` of the current row: a BLOB by its size only (its bytes stay in SQLite), text
/// cut to `chars` characters (with the count of the rest said), adding to `bytes` what it
/// keeps. Every cell counts at least [`CELL_COST`]: a result of a million integers holds a
/// million values, and a JSON download a map entry for each, however short each prints.
///
/// # Safety
/// `stmt` must be a statement whose last step returned a row.
unsafe fn cell(stmt: *mut ffi::sqlite3_stmt, i: c_int, chars: usize, bytes: &mut usize) -> Value {
    // SAFETY: the caller's; the text pointer is valid until the next step or conversion.
    unsafe {
        match ffi::sqlite3_column_type(stmt, i) {
            ffi::SQLITE_INTEGER => {
                *bytes += CELL_COST;
                Value::Int(ffi::sqlite3_column_int64(stmt, i))
            }
            ffi::SQLITE_FLOAT => {
                *bytes += CELL_COST;
                Value::Real(ffi::sqlite3_column_double(stmt, i))
            }
            ffi::SQLITE_BLOB => {
                *bytes += CELL_COST;
                Value::Blob(ffi::sqlite3_column_bytes(stmt, i).max(0) as usize)
            }
            ffi::SQLITE_TEXT => {
                let p = ffi::sqlite3_column_text(stmt, i);
                let n = ffi::sqlite3_column_bytes(stmt, i).max(0) as usize;
                if p.is_null() {
                    return Value::Text(String::new());
                }
                let text = std::slice::from_raw_parts(p, n);
                let shown = shorten(text, chars);
                *bytes += shown.len() + CELL_COST;
                Value::Text(shown)
            }
            _ => {
                *bytes += CELL_COST;
                Value::Null
            }
        }
    }
}

/// UTF-8 `text` cut to `chars` characters, saying how many it has when cut.
fn shorten(text: &[u8], chars: usize) -> String {
    let starts = |b: &&u8| (**b & 0xc0) != 0x80;
    let cut = text
        .iter()
        .enumerate()
        .filter(|(_, b)| starts(b))
        .nth(chars)
        .map(|(i, _)| i);
    match cut {
        None => String::from_utf8_lossy(text).into_owned(),
        Some(at) => format!(
            "{}… ({} characters)",
            String::from_utf8_lossy(&text[..at]),
            text.iter().filter(starts).count()
        ),
    }
}

/// Where an integer in a result links to, by its column's name: robots (`robot`,
/// `robot_id`, `parent_id`, …), runs (`run`, `run_id`), trials (`source_trial_id`,
/// `trial_id`), a generation (`generation` when the row also has a run), and `id` by its
/// value (a run below [`FIRST_ROBOT`], a robot below [`FIRST_TRIAL`], else a trial).
fn id_link(d: usize, columns: &[String], row: &[Value], i: usize) -> Option<String> {
    let Value::Int(v) = row[i] else { return None };
    let robot = |id: i64| split_robot_id(id).map(|_| format!("/db/{d}/robot/{id}"));
    let trial = |id: i64| {
        let r = trial_robot(id);
        split_robot_id(r).map(|_| format!("/db/{d}/robot/{r}#trial-{}", trial_index(id)))
    };
    let run = |id: i64| (id > 0).then(|| format!("/db/{d}/run/{id}"));
    match columns[i].to_ascii_lowercase().as_str() {
        "robot" | "robot_id" | "parent" | "parent_id" | "child" | "child_id" | "best_robot" => {
            robot(v)
        }
        "run" | "run_id" => run(v),
        "trial_id" | "source_trial_id" | "genome_of" | "source" => trial(v),
        "generation" | "gen" if v >= 0 => {
            let r = columns.iter().zip(row).find_map(|(c, x)| match x {
                Value::Int(r) if matches!(c.to_ascii_lowercase().as_str(), "run" | "run_id") => {
                    Some(*r)
                }
                _ => None,
            })?;
            (r > 0).then(|| format!("/db/{d}/run/{r}/gen/{v}"))
        }
        "id" if v > 0 && v < FIRST_ROBOT => run(v),
        "id" if v < FIRST_TRIAL => robot(v),
        "id" => trial(v),
        _ => None,
    }
}

/// A result cell as the page shows it.
fn shown(v: &Value) -> String {
    match v {
        Value::Null => "NULL".into(),
        Value::Int(i) => i.to_string(),
        Value::Real(x) => format!("{x}"),
        Value::Text(s) => s.clone(),
        Value::Blob(n) => blob_text(*n),
    }
}

/// `GET /sql?db=D&q=…`: the form, the examples, and the result (or a 4xx/503 that says why
/// not); `&format=csv|json` downloads the result.
pub async fn page(State(state): State<Arc<AppState>>, q: Params) -> Response {
    let db_index: usize = match q.get("db").map(|raw| {
        super::request::parse::<usize>(
            "db",
            raw,
            &format!("a database index from 0 to {}", state.dbs.len() - 1),
        )
    }) {
        None => 0,
        Some(Ok(i)) if i < state.dbs.len() => i,
        Some(Ok(i)) => {
            let e = PageError::not_found(format!(
                "there is no database {i}; this server has databases 0 to {}",
                state.dbs.len() - 1
            ));
            return (e.status, form(&state, 0, "", Some(Err(e.message)))).into_response();
        }
        Some(Err(e)) => {
            return (e.status, form(&state, 0, "", Some(Err(e.message)))).into_response();
        }
    };
    let db = &state.dbs[db_index];
    let sql = q.get("q").unwrap_or("").to_string();
    let ask = match Ask::of(&q) {
        Ok(a) => a,
        Err(e) => {
            return (e.status, form(&state, db_index, &sql, Some(Err(e.message)))).into_response();
        }
    };
    if sql.trim().is_empty() {
        if matches!(ask, Ask::Page) {
            return form(&state, db_index, "", None).into_response();
        }
        let e = PageError::bad_request("give the SELECT to download: q=SELECT…");
        return (e.status, form(&state, db_index, "", Some(Err(e.message)))).into_response();
    }
    match ask {
        Ask::Table(format, _) => match run_select(&state, db, &sql, Limits::DOWNLOAD).await {
            Ok(r) => table::download(&[r.table], format, None, &format!("sql-db{db_index}"))
                .unwrap_or_else(IntoResponse::into_response),
            Err(e) => {
                (e.status, form(&state, db_index, &sql, Some(Err(e.message)))).into_response()
            }
        },
        Ask::Figure(name) => {
            let e = PageError::not_found(format!("the SQL page has no figure {name:?}"));
            (e.status, form(&state, db_index, &sql, Some(Err(e.message)))).into_response()
        }
        Ask::Page => match run_select(&state, db, &sql, Limits::PAGE).await {
            Ok(t) => form(&state, db_index, &sql, Some(Ok(t))).into_response(),
            Err(e) => {
                (e.status, form(&state, db_index, &sql, Some(Err(e.message)))).into_response()
            }
        },
    }
}

fn form(
    state: &AppState,
    db: usize,
    sql: &str,
    result: Option<Result<SqlResult, String>>,
) -> Markup {
    let here = format!("/sql?db={db}&q={}", encode(sql));
    let body = html! {
        h1 { "SQL" }
        p.muted {
            "One SELECT against one database, read-only: at most " (ROW_LIMIT) " rows shown ("
            (DOWNLOAD_ROW_LIMIT) " in a download), " (TIME_LIMIT.as_secs()) " s, values up to "
            (VALUE_LIMIT >> 20) " MB (a BLOB is shown by its size), " (AT_ONCE)
            " queries at a time. Schema and more queries: docs/schema.md. Robot, run, trial and generation ids link to their pages."
        }
        form method="get" action="/sql" {
            label { "Database "
                select name="db" {
                    @for d in &state.dbs {
                        option value=(d.index) selected[d.index == db] { (d.index) " = " (d.path.display()) }
                    }
                }
            }
            br;
            textarea name="q" rows="8" { (sql) }
            br;
            button type="submit" { "Run" }
        }
        h3 { "Examples" }
        ul {
            @for (label, example) in EXAMPLES {
                li { a href=(format!("/sql?db={db}&q={}", encode(example))) { (label) } }
            }
        }
        @match &result {
            Some(Ok(r)) => {
                h2 { "Result" }
                p.muted {
                    (layout::count(r.table.rows.len(), "row", "rows"))
                    @if r.table.truncated { " (the first " (ROW_LIMIT) "; more exist)" }
                    " in " (format!("{:.1}", r.elapsed.as_secs_f64() * 1000.0)) " ms · "
                    (table::links(&here, "result"))
                }
                table {
                    tr { @for c in &r.table.columns { th.l { (c) } } }
                    @for row in &r.table.rows {
                        tr {
                            @for (i, v) in row.iter().enumerate() {
                                td.l {
                                    @match id_link(db, &r.table.columns, row, i) {
                                        Some(href) => a href=(href) { (shown(v)) },
                                        None => (shown(v)),
                                    }
                                }
                            }
                        }
                    }
                }
            }
            Some(Err(m)) => p.error { (m) },
            None => {}
        }
    };
    layout::page("SQL", body, false)
}

/// Percent-encodes a query value.
pub fn encode(s: &str) -> String {
    let mut out = String::with_capacity(s.len() * 3);
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_select_passes_and_others_are_refused() {
        assert_eq!(single_select("SELECT 1;  ").unwrap(), "SELECT 1");
        assert_eq!(
            single_select("-- c\n with x AS (SELECT 1) SELECT * FROM x").unwrap(),
            "-- c\n with x AS (SELECT 1) SELECT * FROM x"
        );
        assert!(single_select("SELECT ';' AS a, \"x;y\" FROM t").is_ok());
        assert!(single_select("select 'it''s'; ").is_ok());
        for bad in [
            "DELETE FROM robots",
            "PRAGMA journal_mode = DELETE",
            "ATTACH '/etc/passwd' AS p",
            "SELECT 1; DELETE FROM robots",
            "SELECT 1; SELECT 2",
            "",
            "  -- only a comment",
            "SELECT 'open",
        ] {
            assert!(single_select(bad).is_err(), "{bad:?} was accepted");
        }
        let e = single_select("UPDATE runs SET status = 'x'").unwrap_err();
        assert!(e.contains("UPDATE"), "{e}");
    }

    #[test]
    fn long_text_is_cut_at_a_character_and_says_how_long_it_was() {
        assert_eq!(shorten(b"short", 300), "short");
        assert_eq!(shorten("aébc".as_bytes(), 2), "aé… (4 characters)");
        assert_eq!(shorten(b"", 0), "");
    }

    #[test]
    fn ids_link_by_column_name_and_value() {
        let cols: Vec<String> = [
            "id",
            "run_id",
            "generation",
            "robot",
            "source_trial_id",
            "x",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let robot = crate::ids::robot_id(2, 3, 4);
        let trial = crate::ids::trial_id(robot, 5);
        let row = vec![
            Value::Int(robot),
            Value::Int(2),
            Value::Int(3),
            Value::Int(robot),
            Value::Int(trial),
            Value::Int(robot),
        ];
        let link = |i| id_link(0, &cols, &row, i);
        assert_eq!(link(0).unwrap(), format!("/db/0/robot/{robot}"));
        assert_eq!(link(1).unwrap(), "/db/0/run/2");
        assert_eq!(link(2).unwrap(), "/db/0/run/2/gen/3");
        assert_eq!(link(3).unwrap(), format!("/db/0/robot/{robot}"));
        assert_eq!(link(4).unwrap(), format!("/db/0/robot/{robot}#trial-5"));
        assert_eq!(link(5), None, "an unknown column is not a link");
        let runs = vec![Value::Int(7)];
        assert_eq!(id_link(1, &cols[..1], &runs, 0).unwrap(), "/db/1/run/7");
        let trial_id = vec![Value::Int(trial)];
        assert_eq!(
            id_link(0, &cols[..1], &trial_id, 0).unwrap(),
            format!("/db/0/robot/{robot}#trial-5")
        );
    }
}
