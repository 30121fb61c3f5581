//! `/sql?db=D&q=SELECT…`: one read-only SELECT against one database, shown as a table.
//!
//! Four locks, each enough for what it guards:
//! - the connection is opened with SQLite's read-only flag, so nothing can be written;
//! - [`single_select`] accepts exactly one statement that starts with `SELECT` or `WITH`
//!   (a second statement after a `;` is refused, so nothing rides along);
//! - an authorizer ([`lock_down`], `sqlite3_set_authorizer`) lets the statement read tables
//!   and call functions, and denies everything else SQLite would do for it: `ATTACH`,
//!   `PRAGMA`, writes, transactions, and the `load_extension` function;
//! - a progress handler stops a query after [`TIME_LIMIT`], and at most [`ROW_LIMIT`] rows
//!   are read.

use super::error::{PageError, Params};
use super::layout;
use super::state::AppState;
use axum::extract::State;
use axum::response::{IntoResponse, Response};
use futures_util::TryStreamExt;
use maud::{Markup, html};
use sqlx::sqlite::{SqliteConnection, SqliteRow, SqliteValueRef};
use sqlx::{Column, Executor, Row, TypeInfo, Value, ValueRef};
use std::ffi::{CStr, c_char, c_int, c_void};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Rows shown at most.
pub const ROW_LIMIT: usize = 1000;

/// A query running longer is interrupted.
pub const TIME_LIMIT: Duration = Duration::from_secs(3);

/// Longest statement accepted, bytes.
const MAX_SQL: usize = 20_000;

/// Characters of a text cell shown.
const MAX_CELL: usize = 300;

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

const SQLITE_OK: c_int = 0;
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

/// Installs the authorizer on a new connection of the SQL page's pool.
pub async fn lock_down(conn: &mut SqliteConnection) -> Result<(), sqlx::Error> {
    let mut handle = conn.lock_handle().await?;
    let db = handle.as_raw_handle().as_ptr();
    // SAFETY: `db` is this connection's open handle, held locked for the call; the
    // callback is a plain function without user data, valid for the program's life.
    let rc = unsafe {
        libsqlite3_sys::sqlite3_set_authorizer(db, Some(authorize), std::ptr::null_mut())
    };
    if rc != SQLITE_OK {
        return Err(sqlx::Error::Protocol(format!(
            "sqlite3_set_authorizer failed with code {rc}"
        )));
    }
    Ok(())
}

/// A query's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Column names.
    pub columns: Vec<String>,
    /// Cells as display text.
    pub rows: Vec<Vec<String>>,
    /// More rows existed than [`ROW_LIMIT`].
    pub truncated: bool,
    /// Wall time of the query.
    pub elapsed: Duration,
}

/// Runs one checked SELECT on the locked pool of database `db` with the row and time limits.
pub async fn run_select(state: &AppState, db: usize, sql: &str) -> Result<Table, PageError> {
    let sql = single_select(sql).map_err(PageError::bad_request)?;
    let db = state
        .dbs
        .get(db)
        .ok_or_else(|| PageError::not_found(format!("there is no database {db}")))?;
    let mut conn = db.sql.acquire().await?;
    let start = Instant::now();
    let deadline = start + TIME_LIMIT;
    conn.lock_handle()
        .await?
        .set_progress_handler(1000, move || Instant::now() < deadline);
    let result = collect(&mut conn, sql).await;
    conn.lock_handle().await?.remove_progress_handler();
    let elapsed = start.elapsed();
    let (columns, rows, truncated) = result.map_err(|e| {
        let msg = e.to_string();
        if msg.contains("interrupted") {
            PageError::bad_request(format!(
                "the query ran longer than {} s and was stopped; add a LIMIT or a WHERE that \
                 uses an index (docs/schema.md lists them)",
                TIME_LIMIT.as_secs()
            ))
        } else if msg.contains("not authorized") || msg.contains("prohibited") {
            PageError::bad_request(format!(
                "not allowed here: {msg}; the SQL page reads only (no ATTACH, PRAGMA, \
                 load_extension or writes)"
            ))
        } else {
            PageError::bad_request(format!("SQLite: {msg}"))
        }
    })?;
    Ok(Table {
        columns,
        rows,
        truncated,
        elapsed,
    })
}

type Collected = (Vec<String>, Vec<Vec<String>>, bool);

async fn collect(conn: &mut SqliteConnection, sql: &str) -> Result<Collected, sqlx::Error> {
    let mut columns: Vec<String> = Vec::new();
    let mut rows = Vec::new();
    let mut truncated = false;
    {
        let mut stream = conn.fetch(sqlx::raw_sql(sqlx::AssertSqlSafe(sql.to_string())));
        while let Some(row) = stream.try_next().await? {
            if columns.is_empty() {
                columns = row.columns().iter().map(|c| c.name().to_string()).collect();
            }
            if rows.len() == ROW_LIMIT {
                truncated = true;
                break;
            }
            rows.push(cells(&row));
        }
    }
    if columns.is_empty() {
        // No row: the statement still names its columns.
        let described = conn
            .describe(sqlx::SqlSafeStr::into_sql_str(sqlx::AssertSqlSafe(
                sql.to_string(),
            )))
            .await;
        if let Ok(d) = described {
            columns = d.columns().iter().map(|c| c.name().to_string()).collect();
        }
    }
    Ok((columns, rows, truncated))
}

fn cells(row: &SqliteRow) -> Vec<String> {
    (0..row.len())
        .map(|i| match row.try_get_raw(i) {
            Ok(v) => cell(v),
            Err(e) => format!("({e})"),
        })
        .collect()
}

fn cell(v: SqliteValueRef<'_>) -> String {
    if v.is_null() {
        return "NULL".into();
    }
    let owned = ValueRef::to_owned(&v);
    match owned.type_info().name() {
        "INTEGER" => owned
            .try_decode::<i64>()
            .map_or_else(|e| e.to_string(), |x| x.to_string()),
        "REAL" => owned
            .try_decode::<f64>()
            .map_or_else(|e| e.to_string(), |x| format!("{x}")),
        "BLOB" => owned
            .try_decode::<Vec<u8>>()
            .map_or_else(|e| e.to_string(), |b| format!("BLOB, {} bytes", b.len())),
        _ => {
            let s = owned
                .try_decode::<String>()
                .unwrap_or_else(|e| e.to_string());
            if s.chars().count() > MAX_CELL {
                let cut: String = s.chars().take(MAX_CELL).collect();
                format!("{cut}… ({} characters)", s.chars().count())
            } else {
                s
            }
        }
    }
}

/// `GET /sql?db=D&q=…`: the form, the examples, and the result (or a 400 that says why not).
pub async fn page(State(state): State<Arc<AppState>>, Params(q): Params) -> Response {
    let db: usize = match q.get("db").map(|raw| {
        super::error::parse::<usize>(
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
    let sql = q.get("q").map(String::as_str).unwrap_or("").to_string();
    if sql.trim().is_empty() {
        return form(&state, db, "", None).into_response();
    }
    match run_select(&state, db, &sql).await {
        Ok(t) => form(&state, db, &sql, Some(Ok(t))).into_response(),
        Err(e) => (e.status, form(&state, db, &sql, Some(Err(e.message)))).into_response(),
    }
}

fn form(state: &AppState, db: usize, sql: &str, result: Option<Result<Table, String>>) -> Markup {
    let body = html! {
        h1 { "SQL" }
        p.muted {
            "One SELECT against one database, read-only, at most " (ROW_LIMIT) " rows and "
            (TIME_LIMIT.as_secs()) " s. Schema and more queries: docs/schema.md."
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
            Some(Ok(t)) => {
                h2 { "Result" }
                p.muted {
                    (t.rows.len()) " row(s)"
                    @if t.truncated { " (the first " (ROW_LIMIT) "; more exist)" }
                    " in " (format!("{:.1}", t.elapsed.as_secs_f64() * 1000.0)) " ms"
                }
                table {
                    tr { @for c in &t.columns { th.l { (c) } } }
                    @for r in &t.rows { tr { @for c in r { td.l { (c) } } } }
                }
            }
            Some(Err(m)) => p.error { (m) },
            None => {}
        }
    };
    layout::page("SQL", body, false)
}

/// Percent-encodes a query value.
fn encode(s: &str) -> String {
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
}
