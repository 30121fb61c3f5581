//! Reads for resume: runs, generations and robots with their trials, exactly as stored.

use super::genome;
use super::rows::{
    GenerationRow, GenerationStats, NewRobot, NewRun, NewTrial, RobotRow, RunRow, RunState,
    StoredRobot, TrialRow,
};
use super::{Store, StoreError};
use crate::episode::Goal;
use crate::learn::TrialKind;
use sqlx::Row;
use sqlx::sqlite::SqliteRow;

/// Every column of each table, in schema order: what the readers select and what `merge`
/// copies (it checks both schemas are this build's, so both sides have exactly these).
pub(super) const RUN_COLUMNS: &str = "id, scenario_name, scenario_hash, scenario_text, \
    condition, condition_json, repetition, seed, status, generations, created_at";
pub(super) const GENERATION_COLUMNS: &str = "run_id, generation, environment_json, goal, \
    sensor, mean_fitness, best_fitness, mean_before_fitness";
pub(super) const ROBOT_COLUMNS: &str =
    "id, run_id, generation, slot, parent_id, body, genome, fitness, before_fitness, seed";
pub(super) const TRIAL_COLUMNS: &str = "id, robot_id, idx, kind, source_trial_id, genome, fitness";
/// The stored columns of `trial_rows` (schema 2), where `trials` is a view resolving
/// `genome_of`; and the same columns selected from a schema-1 `trials` table.
pub(super) const TRIAL_ROW_COLUMNS: &str =
    "id, robot_id, idx, kind, source_trial_id, genome, genome_of, fitness";
pub(super) const TRIAL_COLUMNS_AS_ROWS: &str =
    "id, robot_id, idx, kind, source_trial_id, genome, NULL AS genome_of, fitness";

impl Store {
    /// Every run, by id.
    pub async fn runs(&self) -> Result<Vec<RunRow>, StoreError> {
        let rows = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {RUN_COLUMNS} FROM runs ORDER BY id"
        )))
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err("reading runs", e))?;
        rows.iter().map(|r| self.run_row(r)).collect()
    }

    /// One run.
    pub async fn run(&self, run_id: i64) -> Result<Option<RunRow>, StoreError> {
        let row = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {RUN_COLUMNS} FROM runs WHERE id = ?"
        )))
        .bind(run_id)
        .fetch_optional(&self.pool)
        .await
        .map_err(|e| self.err(format!("reading run {run_id}"), e))?;
        row.map(|r| self.run_row(&r)).transpose()
    }

    /// One generation of a run.
    pub async fn generation(
        &self,
        run_id: i64,
        generation: u32,
    ) -> Result<Option<GenerationRow>, StoreError> {
        let row = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {GENERATION_COLUMNS} FROM generations WHERE run_id = ? AND generation = ?"
        )))
        .bind(run_id)
        .bind(i64::from(generation))
        .fetch_optional(&self.pool)
        .await
        .map_err(|e| {
            self.err(
                format!("reading generation {generation} of run {run_id}"),
                e,
            )
        })?;
        row.map(|r| self.generation_row(&r)).transpose()
    }

    /// The run's highest stored generation (finished or not), `None` before generation 0.
    pub async fn last_generation(&self, run_id: i64) -> Result<Option<GenerationRow>, StoreError> {
        let row = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {GENERATION_COLUMNS} FROM generations WHERE run_id = ? \
             ORDER BY generation DESC LIMIT 1"
        )))
        .bind(run_id)
        .fetch_optional(&self.pool)
        .await
        .map_err(|e| self.err(format!("reading the last generation of run {run_id}"), e))?;
        row.map(|r| self.generation_row(&r)).transpose()
    }

    /// The stored robots of one generation, by slot, each with its trials by index. Slots
    /// that are absent were not finished (resume re-runs them).
    pub async fn robots(
        &self,
        run_id: i64,
        generation: u32,
    ) -> Result<Vec<StoredRobot>, StoreError> {
        let what = || format!("reading robots of generation {generation} of run {run_id}");
        // One read transaction: both lists come from the same snapshot even while the
        // writer is adding robots.
        let mut tx = self.pool.begin().await.map_err(|e| self.err(what(), e))?;
        let robots = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {ROBOT_COLUMNS} FROM robots WHERE run_id = ? AND generation = ? ORDER BY slot"
        )))
        .bind(run_id)
        .bind(i64::from(generation))
        .fetch_all(&mut *tx)
        .await
        .map_err(|e| self.err(what(), e))?;
        let trials = sqlx::query(
            "SELECT t.id, t.robot_id, t.idx, t.kind, t.source_trial_id, t.genome, t.fitness \
             FROM trials t JOIN robots r ON r.id = t.robot_id \
             WHERE r.run_id = ? AND r.generation = ? ORDER BY r.slot, t.idx",
        )
        .bind(run_id)
        .bind(i64::from(generation))
        .fetch_all(&mut *tx)
        .await
        .map_err(|e| self.err(what(), e))?;
        tx.rollback().await.map_err(|e| self.err(what(), e))?;
        let mut out: Vec<StoredRobot> = robots
            .iter()
            .map(|r| {
                Ok(StoredRobot {
                    robot: self.robot_row(r)?,
                    trials: Vec::new(),
                })
            })
            .collect::<Result<_, StoreError>>()?;
        // Both lists are in slot order, so one merge pass attaches the trials.
        let mut i = 0;
        for r in &trials {
            let t = self.trial_row(r)?;
            while out.get(i).is_some_and(|s| s.robot.id != t.robot_id) {
                i += 1;
            }
            match out.get_mut(i) {
                Some(s) => s.trials.push(t),
                None => return Err(self.bad(format!("{}: trial {} has no robot", what(), t.id))),
            }
        }
        Ok(out)
    }

    fn run_row(&self, r: &SqliteRow) -> Result<RunRow, StoreError> {
        let id: i64 = r.get("id");
        let status: String = r.get("status");
        let status = RunState::parse(&status).ok_or_else(|| {
            self.bad(format!(
                "run {id} has status {status:?}; valid: running, finished, interrupted"
            ))
        })?;
        Ok(RunRow {
            id,
            run: NewRun {
                scenario_name: r.get("scenario_name"),
                scenario_hash: r.get("scenario_hash"),
                scenario_text: r.get("scenario_text"),
                condition: r.get("condition"),
                condition_json: r.get("condition_json"),
                repetition: self.u32_col(r, "repetition", || format!("run {id}"))?,
                seed: r.get::<i64, _>("seed") as u64,
                generations: self.u32_col(r, "generations", || format!("run {id}"))?,
            },
            status,
            created_at: r.get("created_at"),
        })
    }

    pub(super) fn generation_row(&self, r: &SqliteRow) -> Result<GenerationRow, StoreError> {
        let run_id: i64 = r.get("run_id");
        let generation =
            self.u32_col(r, "generation", || format!("a generation of run {run_id}"))?;
        let goal: String = r.get("goal");
        let goal = match goal.as_str() {
            "right" => Goal::Right,
            "left" => Goal::Left,
            other => {
                return Err(self.bad(format!(
                    "generation {generation} of run {run_id} has goal {other:?}; valid: right, left"
                )));
            }
        };
        let mean: Option<f64> = r.get("mean_fitness");
        let best: Option<f64> = r.get("best_fitness");
        let stats = match (mean, best) {
            (Some(mean), Some(best)) => Some(GenerationStats {
                mean,
                best,
                mean_before: r.get("mean_before_fitness"),
            }),
            _ => None,
        };
        Ok(GenerationRow {
            run_id,
            generation,
            environment_json: r.get("environment_json"),
            goal,
            sensor: r.get("sensor"),
            stats,
        })
    }

    pub(super) fn robot_row(&self, r: &SqliteRow) -> Result<RobotRow, StoreError> {
        let id: i64 = r.get("id");
        let label = || format!("robot {id}");
        let genome = r
            .get::<Option<Vec<u8>>, _>("genome")
            .map(|b| self.genes(&b, label))
            .transpose()?;
        Ok(RobotRow {
            id,
            robot: NewRobot {
                run_id: r.get("run_id"),
                generation: self.u32_col(r, "generation", label)?,
                slot: self.u32_col(r, "slot", label)?,
                parent_id: r.get("parent_id"),
                body: r.get("body"),
                genome,
                fitness: r.get("fitness"),
                before_fitness: r.get("before_fitness"),
                seed: r.get::<i64, _>("seed") as u64,
            },
        })
    }

    pub(super) fn trial_row(&self, r: &SqliteRow) -> Result<TrialRow, StoreError> {
        let id: i64 = r.get("id");
        let label = || format!("trial {id}");
        let kind = self.trial_kind(id, &r.get::<String, _>("kind"))?;
        let bytes: Vec<u8> = r.get("genome");
        Ok(TrialRow {
            id,
            robot_id: r.get("robot_id"),
            trial: NewTrial {
                idx: self.u32_col(r, "idx", label)?,
                kind,
                source_trial_id: r.get("source_trial_id"),
                genome: self.genes(&bytes, label)?,
                fitness: r.get("fitness"),
            },
        })
    }

    /// A stored `trials.kind`, or what is wrong with it.
    pub(super) fn trial_kind(&self, id: i64, kind: &str) -> Result<TrialKind, StoreError> {
        TrialKind::parse(kind).ok_or_else(|| {
            self.bad(format!(
                "trial {id} has kind {kind:?}; valid: initial, inherited, suggested, episode"
            ))
        })
    }

    pub(super) fn genes(
        &self,
        bytes: &[u8],
        label: impl Fn() -> String,
    ) -> Result<Vec<f64>, StoreError> {
        genome::decode(bytes).ok_or_else(|| {
            self.bad(format!(
                "{} has a genome of {} bytes; genomes are little-endian f64, a multiple of 8 bytes",
                label(),
                bytes.len()
            ))
        })
    }

    pub(super) fn u32_col(
        &self,
        r: &SqliteRow,
        col: &str,
        label: impl Fn() -> String,
    ) -> Result<u32, StoreError> {
        let v: i64 = r.get(col);
        u32::try_from(v).map_err(|_| {
            self.bad(format!(
                "{} has {col} = {v}; valid: 0..={}",
                label(),
                u32::MAX
            ))
        })
    }

    pub(super) fn bad(&self, what: String) -> StoreError {
        StoreError::BadValue {
            path: self.path.to_path_buf(),
            what,
        }
    }
}
