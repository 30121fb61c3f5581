//! Merging run databases: the tasks of a job array each write their own file (one run each,
//! on node-local disk); `lamarck merge OUT IN...` combines them into one database for
//! `status`, `export`, `report` and SQL.
//!
//! Why this is a plain copy: row ids are derived from natural keys ([`super::ids`]: run id =
//! task index + 1, robot and trial ids pack run, generation, slot and index), so runs of one
//! scenario never clash and are copied with their ids, parents and inherited-trial links
//! unchanged, by `ATTACH DATABASE` + `INSERT ... SELECT` inside SQLite.
//!
//! Rules:
//! - Every run of OUT and of the inputs must belong to one scenario (`runs.scenario_hash`).
//! - A run id held by two files (two inputs, or OUT and an input) is refused, unless the two
//!   hold it identically row for row (every column of the run, its generations, robots and
//!   trials, except `runs.created_at`, the only value two identical runs differ in): then it
//!   is copied once, and merging the same files again is a no-op that does not touch OUT.
//! - Nothing is written anywhere until every check has passed; inputs are only ever opened
//!   read-only (`mode=ro`, which still reads a `-wal` file left by a killed task).
//! - OUT is never left half-merged: an existing OUT gets every new run in one transaction; a
//!   new OUT is built under a temporary name beside it and renamed into place at the end. At
//!   most [`CHUNK`] inputs can be attached at once (SQLite's limit is 10), so with more inputs
//!   and an existing OUT they are first combined into a temporary staging file beside OUT
//!   (which needs free space for the new runs twice, briefly).
//! - Unfinished runs (a task that was killed or pre-empted) are merged as they are and
//!   reported as unfinished.

use super::error::classify;
use super::read::{
    GENERATION_COLUMNS, ROBOT_COLUMNS, RUN_COLUMNS, TRIAL_COLUMNS, TRIAL_COLUMNS_AS_ROWS,
    TRIAL_ROW_COLUMNS,
};
use super::rows::{RunRow, RunState, RunStatus};
use super::{Store, StoreError, same_file};
use crate::exit::{Exit, ExitClass};
use crate::ids::{run_robots, trial_id};
use sqlx::sqlite::SqliteConnection;
use sqlx::{Connection, Row};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Most source databases attached to one connection at a time (SQLite allows 10).
pub const CHUNK: usize = 8;

/// The run columns that make a run's identity when comparing two copies (not `created_at`).
const RUN_COMPARED: &str = "id, scenario_name, scenario_hash, scenario_text, condition, \
    condition_json, repetition, seed, status, generations";

/// Why a merge did not happen. Its exit class tells the user's input (exit code 2: a refusal,
/// an unusable input, OUT held by a writer or in a read-only folder) from failures while
/// writing (exit code 1).
#[derive(Debug, Error)]
pub enum MergeError {
    /// The inputs cannot be merged as given (mismatched scenarios, conflicting runs, OUT
    /// among the inputs); nothing was written.
    #[error("{0}")]
    Refused(String),
    /// An input (or the existing OUT) cannot be read as a lamarck database: missing,
    /// foreign, corrupted, another schema. Nothing was written.
    #[error("{0}")]
    Input(StoreError),
    /// Writing OUT failed (disk full, I/O, a writer holding it, a read-only folder); OUT is as
    /// it was before the merge, or still absent.
    #[error(
        "merging into {out} failed: {}; {}",
        write_cause(.cause),
        if *.existed { format!("{} was left as it was before the merge", out.display()) }
        else { format!("{} was not created", out.display()) }
    )]
    Write {
        /// The output database.
        out: PathBuf,
        /// Whether OUT existed before the merge.
        existed: bool,
        /// What failed (possibly in a temporary file beside OUT).
        cause: StoreError,
    },
}

/// A write failure in merge terms: a full disk is about OUT's filesystem, not about the
/// temporary file the store error names, and the remedy is to merge again, not to resume.
fn write_cause(e: &StoreError) -> String {
    match e {
        StoreError::DiskFull { what, .. } => format!(
            "{what}: the disk is full (the filesystem holding OUT needs room for the new runs, \
             twice when more than {CHUNK} inputs are added to an existing OUT); free space and \
             merge again"
        ),
        other => other.to_string(),
    }
}

/// A refusal of the request is the user's input (exit code 2). A failed write is a runtime
/// failure (1: a full disk, an I/O error, counts that differ after copying), except where
/// `run` would refuse OUT for the same cause (2): another writer holds it, or it or its folder
/// cannot be written.
impl ExitClass for MergeError {
    fn exit_class(&self) -> Exit {
        match self {
            MergeError::Write {
                cause:
                    cause @ (StoreError::Locked { .. }
                    | StoreError::ReadOnly { .. }
                    | StoreError::NoDirectory { .. }
                    | StoreError::IsDirectory { .. }),
                ..
            } => cause.exit_class(),
            MergeError::Write { .. } => Exit::Runtime,
            _ => Exit::Usage,
        }
    }
}

/// A run copied into OUT.
#[derive(Clone, Debug, PartialEq)]
pub struct MergedRun {
    /// Its status, condition, repetition, generations and robots, as in `lamarck status`.
    pub status: RunStatus,
    /// Trials copied.
    pub trials: u64,
    /// The input it came from.
    pub from: PathBuf,
}

/// A run held identically by OUT or an earlier input, so not copied again.
#[derive(Clone, Debug, PartialEq)]
pub struct SkippedRun {
    /// Run id.
    pub run_id: i64,
    /// The input that also holds it.
    pub from: PathBuf,
    /// Where it already is: OUT or an earlier input.
    pub already_in: PathBuf,
}

/// What a merge did.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeReport {
    /// The output database.
    pub out: PathBuf,
    /// Whether OUT was created by this merge.
    pub created: bool,
    /// Runs copied, by id.
    pub merged: Vec<MergedRun>,
    /// Identical duplicates, not copied again.
    pub skipped: Vec<SkippedRun>,
    /// Inputs that hold no run at all.
    pub empty_inputs: Vec<PathBuf>,
}

impl MergeReport {
    /// The copied runs that have not finished (killed or pre-empted tasks).
    pub fn unfinished(&self) -> impl Iterator<Item = &MergedRun> {
        self.merged
            .iter()
            .filter(|r| r.status.status != RunState::Finished)
    }
}

impl fmt::Display for MergeReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for r in &self.merged {
            let s = &r.status;
            writeln!(
                f,
                "run {:>4}  {:<34} rep {:>3}  {:<11} {:>5} generations {:>8} robots {:>10} trials  from {}{}",
                s.run_id,
                s.condition,
                s.repetition,
                s.status.as_str(),
                format!("{}/{}", s.generations_done, s.generations_planned),
                s.robots,
                r.trials,
                r.from.display(),
                if s.status == RunState::Finished {
                    ""
                } else {
                    "  (UNFINISHED)"
                }
            )?;
        }
        for s in &self.skipped {
            writeln!(
                f,
                "run {:>4}  skipped: {} holds it identically to {}",
                s.run_id,
                s.from.display(),
                s.already_in.display()
            )?;
        }
        for p in &self.empty_inputs {
            writeln!(f, "note: {} holds no runs", p.display())?;
        }
        let robots: u64 = self.merged.iter().map(|r| r.status.robots).sum();
        let trials: u64 = self.merged.iter().map(|r| r.trials).sum();
        if self.merged.is_empty() {
            writeln!(
                f,
                "nothing to merge: {} already holds every run of the inputs; it was not changed",
                self.out.display()
            )?;
        } else {
            writeln!(
                f,
                "merged {} run(s), {robots} robots, {trials} trials into {}{}",
                self.merged.len(),
                self.out.display(),
                if self.created { " (new file)" } else { "" }
            )?;
        }
        let unfinished: Vec<String> = self
            .unfinished()
            .map(|r| r.status.run_id.to_string())
            .collect();
        if !unfinished.is_empty() {
            writeln!(
                f,
                "warning: {} merged run(s) are unfinished (run {}): finish their tasks \
                 (run id = task index + 1) with `lamarck run SCENARIO --task-index I --db ...` \
                 and merge the finished databases into a new file",
                unfinished.len(),
                unfinished.join(", ")
            )?;
        }
        Ok(())
    }
}

/// One database taking part in a merge, as read in the planning phase.
struct Source {
    path: PathBuf,
    /// The world version its runs were simulated in.
    world: u32,
    runs: Vec<RunRow>,
    status: Vec<RunStatus>,
}

impl Source {
    /// Opens a database read-only and reads what planning needs: runs and their status.
    /// Inputs also get `PRAGMA quick_check` (a damaged input must not be copied) and a check
    /// that its robot ids are the derived ones (the copy selects runs by id range).
    async fn read(path: &Path, scan: bool) -> Result<Source, MergeError> {
        let store = Store::open_read_only(path)
            .await
            .map_err(MergeError::Input)?;
        let result = async {
            if scan {
                store.quick_check().await?;
            }
            let bad: i64 = sqlx::query(sqlx::AssertSqlSafe(format!(
                "SELECT count(*) FROM robots WHERE id <> {}",
                crate::ids::robot_id_sql("run_id", "generation", "slot")
            )))
            .fetch_one(&store.pool)
            .await
            .map_err(|e| store.err("checking robot ids", e))?
            .get(0);
            if bad > 0 {
                return Err(StoreError::BadValue {
                    path: path.to_path_buf(),
                    what: format!(
                        "{bad} robot ids are not derived from (run, generation, slot); \
                         only databases written by this lamarck can be merged"
                    ),
                });
            }
            Ok(Source {
                path: path.to_path_buf(),
                world: store.world_version().await?,
                runs: store.runs().await?,
                status: store.status().await?,
            })
        }
        .await;
        store.close().await;
        result.map_err(MergeError::Input)
    }

    fn run(&self, id: i64) -> &RunRow {
        self.runs.iter().find(|r| r.id == id).expect("a listed run")
    }

    fn status(&self, id: i64) -> &RunStatus {
        self.status
            .iter()
            .find(|r| r.run_id == id)
            .expect("a listed run")
    }
}

/// Merges the runs of `inputs` into `out` (created if missing). See the module docs for the
/// rules; nothing is written unless every check passes, and OUT is never half-merged.
pub async fn merge(out: &Path, inputs: &[PathBuf]) -> Result<MergeReport, MergeError> {
    if inputs.is_empty() {
        return Err(MergeError::Refused(
            "give at least one input database: lamarck merge OUT.db IN.db...".into(),
        ));
    }
    let out_exists = std::fs::metadata(out).is_ok_and(|m| m.len() > 0);
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(MergeError::Refused(format!(
            "{}: cannot create the merged database: directory {} does not exist",
            out.display(),
            dir.display()
        )));
    }
    for input in inputs {
        if same_file(out, input) {
            return Err(MergeError::Refused(format!(
                "{} is both the output and an input; give a new or another output file",
                input.display()
            )));
        }
    }

    // Planning: read everything, write nothing.
    let existing = if out_exists {
        Some(Source::read(out, false).await?)
    } else {
        None
    };
    let mut sources = Vec::with_capacity(inputs.len());
    for input in inputs {
        sources.push(Source::read(input, true).await?);
    }
    check_scenarios(existing.as_ref(), &sources)?;

    // Who holds each run id: OUT first (usize::MAX), then inputs in the order given.
    let mut holders: BTreeMap<i64, Vec<usize>> = BTreeMap::new();
    const OUT: usize = usize::MAX;
    if let Some(e) = &existing {
        for r in &e.runs {
            holders.entry(r.id).or_default().push(OUT);
        }
    }
    for (k, s) in sources.iter().enumerate() {
        for r in &s.runs {
            holders.entry(r.id).or_default().push(k);
        }
    }
    let source_of = |k: usize| -> &Source {
        if k == OUT {
            existing.as_ref().expect("OUT holds runs")
        } else {
            &sources[k]
        }
    };
    let mut conflicts = Vec::new();
    let mut skipped = Vec::new();
    let mut copy: BTreeMap<usize, Vec<i64>> = BTreeMap::new();
    let mut compare = Compare::new().await?;
    for (&id, who) in &holders {
        let first = who[0];
        for &other in &who[1..] {
            let (a, b) = (source_of(first), source_of(other));
            match compare.run(a, b, id).await? {
                None => skipped.push(SkippedRun {
                    run_id: id,
                    from: b.path.clone(),
                    already_in: a.path.clone(),
                }),
                Some(diff) => conflicts.push(format!(
                    "run {id} ({} repetition {}) is in both {} ({}) and {} ({}), and they differ: {diff}",
                    a.run(id).run.condition,
                    a.run(id).run.repetition,
                    a.path.display(),
                    describe(a.status(id)),
                    b.path.display(),
                    describe(b.status(id)),
                )),
            }
        }
        if first != OUT {
            copy.entry(first).or_default().push(id);
        }
    }
    compare.close().await;
    if !conflicts.is_empty() {
        let n = conflicts.len();
        let mut msg = format!(
            "refusing to merge: {n} run(s) are held differently by two files (each run must \
             come from one task's database; keep the finished copy and leave the other out, or \
             merge into a new file):"
        );
        for c in conflicts.iter().take(10) {
            msg.push_str("\n  ");
            msg.push_str(c);
        }
        if n > 10 {
            msg.push_str(&format!("\n  ... and {} more", n - 10));
        }
        return Err(MergeError::Refused(msg));
    }

    let plan: Vec<(PathBuf, Vec<i64>)> = copy
        .iter()
        .map(|(&k, ids)| (sources[k].path.clone(), ids.clone()))
        .collect();
    let mut merged = Vec::new();
    for (&k, ids) in &copy {
        for &id in ids {
            merged.push(MergedRun {
                status: sources[k].status(id).clone(),
                trials: 0,
                from: sources[k].path.clone(),
            });
        }
    }
    merged.sort_by_key(|m| m.status.run_id);
    let empty_inputs = sources
        .iter()
        .filter(|s| s.runs.is_empty())
        .map(|s| s.path.clone())
        .collect();
    let mut report = MergeReport {
        out: out.to_path_buf(),
        created: !out_exists,
        merged,
        skipped,
        empty_inputs,
    };
    if plan.is_empty() && out_exists {
        return Ok(report); // idempotent: OUT is not even opened for writing
    }

    // Writing.
    let write = |cause| MergeError::Write {
        out: out.to_path_buf(),
        existed: out.exists(),
        cause,
    };
    let trials = if out_exists {
        if plan.len() <= CHUNK {
            let store = Store::open(out).await.map_err(write)?;
            let r = copy_sources(&store, &plan).await;
            store.close().await;
            r.map_err(write)?
        } else {
            let staging = TempDb::beside(out, "staging");
            let all_ids: Vec<i64> = plan.iter().flat_map(|(_, ids)| ids.clone()).collect();
            let counts = build(&staging.path, &plan).await.map_err(write)?;
            let store = Store::open(out).await.map_err(write)?;
            let r = copy_sources(&store, &[(staging.path.clone(), all_ids)]).await;
            store.close().await;
            let copied = r.map_err(write)?;
            check_counts(out, &counts, &copied).map_err(write)?;
            copied
        }
    } else {
        let temp = TempDb::beside(out, "new");
        let counts = build(&temp.path, &plan).await.map_err(write)?;
        if let Some(world) = sources.iter().find(|s| !s.runs.is_empty()).map(|s| s.world) {
            let store = Store::open(&temp.path).await.map_err(write)?;
            let r = store.set_world_version(world).await;
            store.close().await;
            r.map_err(write)?;
        }
        temp.rename_to(out).map_err(write)?;
        counts
    };
    for m in &mut report.merged {
        m.trials = trials.get(&m.status.run_id).copied().unwrap_or(0);
    }
    Ok(report)
}

/// Every run across OUT and the inputs must be of one scenario.
fn check_scenarios(existing: Option<&Source>, sources: &[Source]) -> Result<(), MergeError> {
    let mut first: Option<(&Source, &RunRow)> = None;
    for s in existing.into_iter().chain(sources) {
        for r in &s.runs {
            match first {
                None => first = Some((s, r)),
                Some((fs, fr)) if fr.run.scenario_hash != r.run.scenario_hash => {
                    return Err(MergeError::Refused(format!(
                        "refusing to merge runs of different scenarios: {} holds run {} of \
                         scenario '{}' (hash {}), but {} holds run {} of scenario '{}' (hash {}); \
                         merge each scenario's databases into its own file",
                        fs.path.display(),
                        fr.id,
                        fr.run.scenario_name,
                        fr.run.scenario_hash,
                        s.path.display(),
                        r.id,
                        r.run.scenario_name,
                        r.run.scenario_hash
                    )));
                }
                Some((fs, _)) if fs.world != s.world => {
                    return Err(MergeError::Refused(format!(
                        "refusing to merge runs of different world versions: {} was simulated \
                         by world version {}, {} by world version {}",
                        fs.path.display(),
                        fs.world,
                        s.path.display(),
                        s.world
                    )));
                }
                Some(_) => {}
            }
        }
    }
    Ok(())
}

fn describe(s: &RunStatus) -> String {
    format!(
        "{}, {}/{} generations, {} robots",
        s.status.as_str(),
        s.generations_done,
        s.generations_planned,
        s.robots
    )
}

/// The id range of a run's robots, and of its trials.
fn ranges(run: i64) -> ((i64, i64), (i64, i64)) {
    let robots = run_robots(run);
    let trials = |r: i64| trial_id(r, 0);
    (
        (robots.start, robots.end),
        (trials(robots.start), trials(robots.end)),
    )
}

/// A `file:` URI opening `path` read-only: inputs are never written, not even by a WAL
/// checkpoint, yet their `-wal` (committed robots of a killed task) is read.
fn read_only_uri(path: &Path) -> String {
    use std::os::unix::ffi::OsStrExt;
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut s = String::from("file:");
    for &b in abs.as_os_str().as_bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' => {
                s.push(b as char)
            }
            _ => s.push_str(&format!("%{b:02X}")),
        }
    }
    s.push_str("?mode=ro");
    s
}

async fn attach(conn: &mut SqliteConnection, path: &Path, alias: &str) -> Result<(), StoreError> {
    sqlx::query(sqlx::AssertSqlSafe(format!("ATTACH DATABASE ? AS {alias}")))
        .bind(read_only_uri(path))
        .execute(&mut *conn)
        .await
        .map_err(|e| classify(path, "attaching it for the merge", e))?;
    Ok(())
}

async fn detach(conn: &mut SqliteConnection, alias: &str) {
    let _ = sqlx::query(sqlx::AssertSqlSafe(format!("DETACH DATABASE {alias}")))
        .execute(&mut *conn)
        .await;
}

/// Compares runs held by two databases, on an in-memory connection that attaches both
/// read-only.
struct Compare {
    conn: SqliteConnection,
}

impl Compare {
    async fn new() -> Result<Compare, MergeError> {
        let conn = SqliteConnection::connect("sqlite::memory:")
            .await
            .map_err(|e| MergeError::Input(classify(Path::new(":memory:"), "comparing", e)))?;
        Ok(Compare { conn })
    }

    /// `None` when run `id` is identical in both, else what differs first.
    async fn run(&mut self, a: &Source, b: &Source, id: i64) -> Result<Option<String>, MergeError> {
        if same_file(&a.path, &b.path) {
            return Ok(None); // one file named twice (SQLite cannot attach it twice)
        }
        attach(&mut self.conn, &a.path, "a")
            .await
            .map_err(MergeError::Input)?;
        let r = match attach(&mut self.conn, &b.path, "b").await {
            Ok(()) => {
                let r = self.compare(id).await;
                detach(&mut self.conn, "b").await;
                r.map_err(|e| MergeError::Input(classify(&b.path, "comparing runs", e)))
            }
            Err(e) => Err(MergeError::Input(e)),
        };
        detach(&mut self.conn, "a").await;
        r
    }

    async fn compare(&mut self, id: i64) -> Result<Option<String>, sqlx::Error> {
        let ((rlo, rhi), (tlo, thi)) = ranges(id);
        let tables = [
            ("the run row", "runs", RUN_COMPARED, format!("id = {id}")),
            (
                "generations",
                "generations",
                GENERATION_COLUMNS,
                format!("run_id = {id}"),
            ),
            (
                "robots",
                "robots",
                ROBOT_COLUMNS,
                format!("id >= {rlo} AND id < {rhi}"),
            ),
            (
                "trials",
                "trials",
                TRIAL_COLUMNS,
                format!("id >= {tlo} AND id < {thi}"),
            ),
        ];
        for (what, table, cols, filter) in tables {
            let q = format!(
                "SELECT (SELECT count(*) FROM a.{table} WHERE {filter}), \
                        (SELECT count(*) FROM b.{table} WHERE {filter}), \
                        (SELECT count(*) FROM (SELECT {cols} FROM a.{table} WHERE {filter} \
                         EXCEPT SELECT {cols} FROM b.{table} WHERE {filter}))"
            );
            let row = sqlx::query(sqlx::AssertSqlSafe(q))
                .fetch_one(&mut self.conn)
                .await?;
            let (na, nb, differ): (i64, i64, i64) = (row.get(0), row.get(1), row.get(2));
            if na != nb {
                return Ok(Some(format!("{what}: {na} rows vs {nb}")));
            }
            if differ > 0 {
                return Ok(Some(format!("{what}: {differ} of {na} rows differ")));
            }
        }
        Ok(None)
    }

    async fn close(self) {
        let _ = self.conn.close().await;
    }
}

/// Copies the given runs of each source into `target`, all in one transaction; returns the
/// trials copied per run. At most [`CHUNK`] sources.
async fn copy_sources(
    target: &Store,
    plan: &[(PathBuf, Vec<i64>)],
) -> Result<BTreeMap<i64, u64>, StoreError> {
    assert!(
        plan.len() <= CHUNK,
        "at most {CHUNK} sources per transaction"
    );
    let mut conn = target
        .pool
        .acquire()
        .await
        .map_err(|e| target.err("opening a connection for the merge", e))?;
    let mut attached = 0;
    let mut result = Ok(BTreeMap::new());
    for (k, (path, _)) in plan.iter().enumerate() {
        if let Err(e) = attach(&mut conn, path, &format!("s{k}")).await {
            result = Err(e);
            break;
        }
        attached += 1;
    }
    if result.is_ok() {
        result = copy_in_transaction(target, &mut conn, plan).await;
    }
    for k in 0..attached {
        detach(&mut conn, &format!("s{k}")).await;
    }
    result
}

async fn copy_in_transaction(
    target: &Store,
    conn: &mut SqliteConnection,
    plan: &[(PathBuf, Vec<i64>)],
) -> Result<BTreeMap<i64, u64>, StoreError> {
    let what = "merging";
    let mut tx = conn
        .begin_with("BEGIN IMMEDIATE")
        .await
        .map_err(|e| target.err("starting the merge transaction", e))?;
    let mut trials = BTreeMap::new();
    for (k, (path, ids)) in plan.iter().enumerate() {
        let s = format!("s{k}");
        // A source of schema 2 or later has its trials in `trial_rows` with shared genomes,
        // copied as they are; one of schema 1 has only the table `trials`, whose rows are
        // copied with every genome stored (what that schema held).
        let shares_genomes: i64 = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT count(*) FROM {s}.sqlite_master WHERE type = 'table' AND name = 'trial_rows'"
        )))
        .fetch_one(&mut *tx)
        .await
        .map_err(|e| classify(path, "reading the schema", e))?
        .get(0);
        let trial_source = if shares_genomes > 0 {
            format!("{TRIAL_ROW_COLUMNS} FROM {s}.trial_rows")
        } else {
            format!("{TRIAL_COLUMNS_AS_ROWS} FROM {s}.trials")
        };
        for &id in ids {
            let ((rlo, rhi), (tlo, thi)) = ranges(id);
            let statements = [
                format!(
                    "INSERT INTO main.runs ({RUN_COLUMNS}) SELECT {RUN_COLUMNS} FROM {s}.runs \
                     WHERE id = {id}"
                ),
                format!(
                    "INSERT INTO main.generations ({GENERATION_COLUMNS}) SELECT \
                     {GENERATION_COLUMNS} FROM {s}.generations WHERE run_id = {id} \
                     ORDER BY generation"
                ),
                format!(
                    "INSERT INTO main.robots ({ROBOT_COLUMNS}) SELECT {ROBOT_COLUMNS} FROM \
                     {s}.robots WHERE id >= {rlo} AND id < {rhi} ORDER BY id"
                ),
                format!(
                    "INSERT INTO main.trial_rows ({TRIAL_ROW_COLUMNS}) SELECT {trial_source} \
                     WHERE id >= {tlo} AND id < {thi} ORDER BY id"
                ),
            ];
            let mut copied = 0;
            for q in statements {
                copied = sqlx::query(sqlx::AssertSqlSafe(q))
                    .execute(&mut *tx)
                    .await
                    .map_err(|e| {
                        classify(
                            target.path(),
                            format!("{what} run {id} from {}", path.display()),
                            e,
                        )
                    })?
                    .rows_affected();
            }
            // The trials were selected by id range; their count through the robots (index
            // only) proves none was left out.
            let expected: i64 = sqlx::query(sqlx::AssertSqlSafe(format!(
                "SELECT count(*) FROM {s}.trials WHERE robot_id IN \
                 (SELECT id FROM {s}.robots WHERE run_id = {id})"
            )))
            .fetch_one(&mut *tx)
            .await
            .map_err(|e| classify(path, format!("counting the trials of run {id}"), e))?
            .get(0);
            if expected as u64 != copied {
                return Err(StoreError::BadValue {
                    path: path.clone(),
                    what: format!(
                        "run {id}: {expected} trials, but {copied} have the derived ids the \
                         merge copies by; only databases written by this lamarck can be merged"
                    ),
                });
            }
            trials.insert(id, copied);
        }
    }
    tx.commit()
        .await
        .map_err(|e| target.err("committing the merge", e))?;
    Ok(trials)
}

/// Builds a new database at `path` from the plan, [`CHUNK`] sources per transaction, and
/// closes it (folding its WAL in, so it is one self-contained file).
async fn build(
    path: &Path,
    plan: &[(PathBuf, Vec<i64>)],
) -> Result<BTreeMap<i64, u64>, StoreError> {
    let store = Store::open(path).await?;
    let mut all = BTreeMap::new();
    let mut result = Ok(());
    for chunk in plan.chunks(CHUNK) {
        match copy_sources(&store, chunk).await {
            Ok(t) => all.extend(t),
            Err(e) => {
                result = Err(e);
                break;
            }
        }
    }
    if result.is_ok() {
        result = sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)")
            .execute(&store.pool)
            .await
            .map(|_| ())
            .map_err(|e| store.err("checkpointing the merged database", e));
    }
    store.close().await;
    result.map(|()| all)
}

fn check_counts(
    out: &Path,
    expected: &BTreeMap<i64, u64>,
    copied: &BTreeMap<i64, u64>,
) -> Result<(), StoreError> {
    if expected == copied {
        return Ok(());
    }
    Err(StoreError::BadValue {
        path: out.to_path_buf(),
        what: "the staged and the merged trial counts differ".into(),
    })
}

/// A database file under a temporary name beside OUT, removed (with its `-wal` and `-shm`)
/// unless renamed into place.
struct TempDb {
    path: PathBuf,
    keep: bool,
}

impl TempDb {
    fn beside(out: &Path, what: &str) -> TempDb {
        let name = out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "merged.db".into());
        let path = out.with_file_name(format!(".{name}.merge-{what}-{}", std::process::id()));
        let t = TempDb { path, keep: false };
        t.remove();
        t
    }

    fn remove(&self) {
        for suffix in std::iter::once("").chain(super::SIDE_FILES) {
            let _ = std::fs::remove_file(super::beside(&self.path, suffix));
        }
    }

    fn rename_to(mut self, out: &Path) -> Result<(), StoreError> {
        // Renaming drops the temporary name's -wal: rows still in it (a close whose checkpoint
        // failed) would be lost, so such a database is not put in place.
        if super::has_wal_content(&self.path) {
            return Err(StoreError::Io {
                path: out.to_path_buf(),
                source: std::io::Error::other(format!(
                    "the merged database's write-ahead log {}-wal could not be folded into it",
                    self.path.display()
                )),
            });
        }
        std::fs::rename(&self.path, out).map_err(|source| StoreError::Io {
            path: out.to_path_buf(),
            source,
        })?;
        self.keep = true;
        self.remove(); // a leftover -shm of the temporary name
        Ok(())
    }
}

impl Drop for TempDb {
    fn drop(&mut self) {
        if !self.keep {
            self.remove();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ids::robot_id;

    #[test]
    fn read_only_uris_escape_what_uris_reserve() {
        assert_eq!(
            read_only_uri(Path::new("/a b/r?#%.db")),
            "file:/a%20b/r%3F%23%25.db?mode=ro"
        );
    }

    #[test]
    fn run_ranges_are_adjacent_and_hold_their_ids() {
        let ((lo, hi), (tlo, thi)) = ranges(3);
        assert_eq!(hi, ranges(4).0.0);
        assert!(lo <= robot_id(3, 5, 7) && robot_id(3, 5, 7) < hi);
        let t = trial_id(robot_id(3, 16383, 16383), 16383);
        assert!(tlo <= t && t < thi);
    }
}
