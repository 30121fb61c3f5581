//! Reads for analysis clients that want whole tables at once (the Python package's
//! `lamarck.open`, whose tables become pandas DataFrames): every generation, robot and trial
//! as columns, without genome BLOBs (a paper-scale study has millions of trials, 2.6 KB of
//! genome each), one robot or trial with its genomes, and any read-only SELECT as columns.
//!
//! Rows are decoded by the same functions resume's reads use (`read.rs`), so a stored value
//! that cannot be read is reported the same way whichever reader meets it.

use super::rows::{GenerationRow, StoredRobot};
use super::{Store, StoreError};
use crate::learn::TrialKind;
use sqlx::sqlite::SqliteRow;
use sqlx::{AssertSqlSafe, Column as _, Row, TypeInfo, ValueRef};

/// Every robot of a selection, column by column, in id order (run, generation, slot). The
/// genome is left out: [`Store::stored_robot`] reads one robot's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotColumns {
    /// `robots.id`.
    pub id: Vec<i64>,
    /// `robots.run_id`.
    pub run_id: Vec<i64>,
    /// `robots.generation`.
    pub generation: Vec<u32>,
    /// `robots.slot`.
    pub slot: Vec<u32>,
    /// `robots.parent_id` (none in generation 0).
    pub parent_id: Vec<Option<i64>>,
    /// `robots.body` in text form.
    pub body: Vec<String>,
    /// `robots.fitness`.
    pub fitness: Vec<f64>,
    /// `robots.before_fitness`.
    pub before_fitness: Vec<Option<f64>>,
    /// `robots.seed`.
    pub seed: Vec<u64>,
    /// Whether the robot has a genome of its own (`robots.genome IS NOT NULL`; Lamarckian
    /// offspring have none).
    pub own_genome: Vec<bool>,
}

/// Every trial of a selection, column by column, in id order (robot, index), without genomes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrialColumns {
    /// `trials.id`.
    pub id: Vec<i64>,
    /// `trials.robot_id`.
    pub robot_id: Vec<i64>,
    /// `trials.idx`.
    pub idx: Vec<u32>,
    /// `trials.kind`.
    pub kind: Vec<TrialKind>,
    /// `trials.source_trial_id` (inherited trials only).
    pub source_trial_id: Vec<Option<i64>>,
    /// `trials.fitness`.
    pub fitness: Vec<f64>,
}

/// The values of one column of a [`Table`], typed by what SQLite returned: a column whose
/// non-NULL values are all integers is [`Values::Int`], integers and reals
/// [`Values::Real`], only blobs [`Values::Blob`], anything else [`Values::Text`] (numbers
/// and blobs in a mixed column written as text, blobs in hex). A column of NULLs only is
/// [`Values::Real`] (all `None`).
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// 64-bit integers.
    Int(Vec<Option<i64>>),
    /// Doubles.
    Real(Vec<Option<f64>>),
    /// Text.
    Text(Vec<Option<String>>),
    /// Bytes.
    Blob(Vec<Option<Vec<u8>>>),
}

/// The result of [`Store::select`]: named columns of equal length.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names and values, in the SELECT's order.
    pub columns: Vec<(String, Values)>,
    /// Rows.
    pub rows: usize,
}

/// One SQLite value, before its column's type is known.
enum Cell {
    Null,
    Int(i64),
    Real(f64),
    Text(String),
    Blob(Vec<u8>),
}

impl Store {
    /// Every generation row, finished or not, ordered by run and generation; one run's if
    /// `run_id` is given.
    pub async fn generations(&self, run_id: Option<i64>) -> Result<Vec<GenerationRow>, StoreError> {
        let rows = sqlx::query(AssertSqlSafe(format!(
            "SELECT {} FROM generations WHERE ?1 IS NULL OR run_id = ?1 \
             ORDER BY run_id, generation",
            super::read::GENERATION_COLUMNS
        )))
        .bind(run_id)
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err("reading generations", e))?;
        rows.iter().map(|r| self.generation_row(r)).collect()
    }

    /// The stored robots as columns, without genomes: all of them, or one run's.
    pub async fn robot_columns(&self, run_id: Option<i64>) -> Result<RobotColumns, StoreError> {
        // `NULL AS genome` lets `robot_row` decode the rest as resume reads it.
        let rows = sqlx::query(
            "SELECT id, run_id, generation, slot, parent_id, body, NULL AS genome, fitness, \
             before_fitness, seed, genome IS NOT NULL AS own_genome FROM robots \
             WHERE ?1 IS NULL OR run_id = ?1 ORDER BY id",
        )
        .bind(run_id)
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err("reading robots", e))?;
        let mut c = RobotColumns::default();
        for r in &rows {
            let row = self.robot_row(r)?;
            c.id.push(row.id);
            c.run_id.push(row.robot.run_id);
            c.generation.push(row.robot.generation);
            c.slot.push(row.robot.slot);
            c.parent_id.push(row.robot.parent_id);
            c.body.push(row.robot.body);
            c.fitness.push(row.robot.fitness);
            c.before_fitness.push(row.robot.before_fitness);
            c.seed.push(row.robot.seed);
            c.own_genome.push(r.get("own_genome"));
        }
        Ok(c)
    }

    /// The stored trials as columns, without genomes: all of them, one run's, or one
    /// robot's (`robot_id` wins over `run_id`).
    pub async fn trial_columns(
        &self,
        run_id: Option<i64>,
        robot_id: Option<i64>,
    ) -> Result<TrialColumns, StoreError> {
        // An empty blob as `genome` lets `trial_row` decode the rest as resume reads it;
        // SQLite does not compute the view's genome lookup for a column that is not selected.
        // One statement per filter, so each uses its index (trials by robot, robots by run).
        let (filter, key) = match (robot_id, run_id) {
            (Some(r), _) => ("WHERE robot_id = ?", Some(r)),
            (None, Some(run)) => (
                "WHERE robot_id IN (SELECT id FROM robots WHERE run_id = ?)",
                Some(run),
            ),
            (None, None) => ("", None),
        };
        let rows = sqlx::query(AssertSqlSafe(format!(
            "SELECT id, robot_id, idx, kind, source_trial_id, x'' AS genome, fitness \
             FROM trials {filter} ORDER BY id"
        )))
        .bind(key)
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err("reading trials", e))?;
        let mut c = TrialColumns::default();
        for r in &rows {
            let t = self.trial_row(r)?;
            c.id.push(t.id);
            c.robot_id.push(t.robot_id);
            c.idx.push(t.trial.idx);
            c.kind.push(t.trial.kind);
            c.source_trial_id.push(t.trial.source_trial_id);
            c.fitness.push(t.trial.fitness);
        }
        Ok(c)
    }

    /// One robot with all its trials (genomes included), `None` if it is not stored.
    pub async fn stored_robot(&self, robot_id: i64) -> Result<Option<StoredRobot>, StoreError> {
        let what = || format!("reading robot {robot_id}");
        let mut tx = self.pool.begin().await.map_err(|e| self.err(what(), e))?;
        let robot = sqlx::query(AssertSqlSafe(format!(
            "SELECT {} FROM robots WHERE id = ?",
            super::read::ROBOT_COLUMNS
        )))
        .bind(robot_id)
        .fetch_optional(&mut *tx)
        .await
        .map_err(|e| self.err(what(), e))?;
        let Some(robot) = robot else {
            return Ok(None);
        };
        let trials = sqlx::query(AssertSqlSafe(format!(
            "SELECT {} FROM trials WHERE robot_id = ? ORDER BY idx",
            super::read::TRIAL_COLUMNS
        )))
        .bind(robot_id)
        .fetch_all(&mut *tx)
        .await
        .map_err(|e| self.err(what(), e))?;
        tx.rollback().await.map_err(|e| self.err(what(), e))?;
        Ok(Some(StoredRobot {
            robot: self.robot_row(&robot)?,
            trials: trials
                .iter()
                .map(|r| self.trial_row(r))
                .collect::<Result<_, _>>()?,
        }))
    }

    /// Runs one SQL query over the store's read-only connections and returns its result as
    /// columns (see [`Values`] for their types). A store opened with
    /// [`Store::open_read_only`] cannot be written through it: SQLite refuses any write.
    pub async fn select(&self, sql: &str) -> Result<Table, StoreError> {
        let rows = sqlx::query(AssertSqlSafe(sql.to_string()))
            .fetch_all(&self.pool)
            .await
            .map_err(|e| self.err(format!("running the query {sql:?}"), e))?;
        let names: Vec<String> = match rows.first() {
            Some(r) => r.columns().iter().map(|c| c.name().to_string()).collect(),
            None => {
                // No row, so no value to type a column by: ask SQLite for the names alone.
                let described = sqlx::Executor::describe(
                    &self.pool,
                    sqlx::SqlSafeStr::into_sql_str(AssertSqlSafe(sql.to_string())),
                )
                .await
                .map_err(|e| self.err(format!("running the query {sql:?}"), e))?;
                described
                    .columns()
                    .iter()
                    .map(|c| c.name().to_string())
                    .collect()
            }
        };
        let mut cells: Vec<Vec<Cell>> = names
            .iter()
            .map(|_| Vec::with_capacity(rows.len()))
            .collect();
        for r in &rows {
            for (i, col) in cells.iter_mut().enumerate() {
                col.push(cell(r, i));
            }
        }
        Ok(Table {
            columns: names
                .into_iter()
                .zip(cells.into_iter().map(typed))
                .collect(),
            rows: rows.len(),
        })
    }
}

/// Reads value `i` of a row by its SQLite storage class.
fn cell(r: &SqliteRow, i: usize) -> Cell {
    let Ok(raw) = r.try_get_raw(i) else {
        return Cell::Null;
    };
    if raw.is_null() {
        return Cell::Null;
    }
    match raw.type_info().name() {
        "INTEGER" => r.try_get(i).map(Cell::Int),
        "REAL" => r.try_get(i).map(Cell::Real),
        "BLOB" => r.try_get(i).map(Cell::Blob),
        _ => r.try_get(i).map(Cell::Text),
    }
    .unwrap_or(Cell::Null)
}

/// One column's type from its values (see [`Values`]).
fn typed(cells: Vec<Cell>) -> Values {
    let (mut ints, mut reals, mut texts, mut blobs) = (0, 0, 0, 0);
    for c in &cells {
        match c {
            Cell::Null => {}
            Cell::Int(_) => ints += 1,
            Cell::Real(_) => reals += 1,
            Cell::Text(_) => texts += 1,
            Cell::Blob(_) => blobs += 1,
        }
    }
    let non_null = ints + reals + texts + blobs;
    if non_null > 0 && ints == non_null {
        return Values::Int(
            cells
                .into_iter()
                .map(|c| match c {
                    Cell::Int(v) => Some(v),
                    _ => None,
                })
                .collect(),
        );
    }
    if ints + reals == non_null {
        return Values::Real(
            cells
                .into_iter()
                .map(|c| match c {
                    Cell::Int(v) => Some(v as f64),
                    Cell::Real(v) => Some(v),
                    _ => None,
                })
                .collect(),
        );
    }
    if blobs == non_null {
        return Values::Blob(
            cells
                .into_iter()
                .map(|c| match c {
                    Cell::Blob(v) => Some(v),
                    _ => None,
                })
                .collect(),
        );
    }
    Values::Text(
        cells
            .into_iter()
            .map(|c| match c {
                Cell::Null => None,
                Cell::Int(v) => Some(v.to_string()),
                Cell::Real(v) => Some(v.to_string()),
                Cell::Text(v) => Some(v),
                Cell::Blob(v) => Some(v.iter().map(|b| format!("{b:02x}")).collect()),
            })
            .collect(),
    )
}
