//! The store's typed read model: the stored text of a run (its scenario and condition), of a
//! generation (its terrain) and of a robot (its body) decoded into the library's types here,
//! once, so that resume, the reports, the replays and the web view never parse stored rows
//! themselves and all say the same thing about a row that cannot be read.

use super::{Activity, GenerationRow, RobotRow, RunRow, Store, StoreError};
use crate::body::Body;
use crate::scenario::{Condition, Scenario};
use crate::terrain::Terrain;
use sqlx::{AssertSqlSafe, Row};

/// A stored run with its scenario and condition decoded.
#[derive(Clone, Debug)]
pub struct Run {
    /// The row as stored.
    pub row: RunRow,
    /// Its scenario, parsed from `runs.scenario_text`.
    pub scenario: Scenario,
    /// Its condition, from `runs.condition_json`.
    pub condition: Condition,
}

impl Run {
    /// The row id.
    pub fn id(&self) -> i64 {
        self.row.id
    }
}

impl Store {
    /// Decodes a run row's scenario and condition.
    pub fn decode_run(&self, row: RunRow) -> Result<Run, StoreError> {
        // The store's error names the database; the scenario's names the run and line.
        let origin = format!("run {} (stored scenario)", row.id);
        let scenario = Scenario::parse(&row.run.scenario_text, &origin)
            .map_err(|e| self.bad(e.to_string()))?;
        let condition = self.condition(&row)?;
        Ok(Run {
            row,
            scenario,
            condition,
        })
    }

    /// A run row's condition alone, for readers that need nothing else of its scenario.
    pub fn condition(&self, row: &RunRow) -> Result<Condition, StoreError> {
        serde_json::from_str(&row.run.condition_json).map_err(|e| {
            self.bad(format!(
                "run {} has an unreadable condition_json ({e}): {}",
                row.id, row.run.condition_json
            ))
        })
    }

    /// Every run, decoded, by id.
    pub async fn decoded_runs(&self) -> Result<Vec<Run>, StoreError> {
        self.runs()
            .await?
            .into_iter()
            .map(|r| self.decode_run(r))
            .collect()
    }

    /// One run, decoded.
    pub async fn decoded_run(&self, run_id: i64) -> Result<Option<Run>, StoreError> {
        self.run(run_id)
            .await?
            .map(|r| self.decode_run(r))
            .transpose()
    }

    /// Whether a process holds this database's writer lock now ([`super::writer_present`]).
    pub fn writer_present(&self) -> bool {
        super::writer_present(&self.path)
    }

    /// What a run stored as `status` is doing now ([`Activity`]).
    pub fn activity(&self, status: super::RunState) -> Activity {
        Activity::of(status, self.writer_present())
    }

    /// A generation's terrain, from `generations.environment_json`.
    pub fn terrain(&self, g: &GenerationRow) -> Result<Terrain, StoreError> {
        serde_json::from_str(&g.environment_json).map_err(|e| {
            self.bad(format!(
                "generation {} of run {} has an unreadable environment_json ({e})",
                g.generation, g.run_id
            ))
        })
    }

    /// A robot's body, from `robots.body`.
    pub fn body(&self, r: &RobotRow) -> Result<Body, StoreError> {
        self.decode_body(r.id, &r.robot.body)
    }

    /// The body of robot `id` from its stored text form (`robots.body`, as a
    /// [`super::LineageStep`] carries it).
    pub fn decode_body(&self, id: i64, text: &str) -> Result<Body, StoreError> {
        Body::parse(text).map_err(|e| self.bad(format!("robot {id} has a bad body: {e}")))
    }

    /// The run's finished generations (statistics stored), from generation 0, in order: one
    /// query, where walking them one by one would be one per generation.
    pub async fn finished_generations(
        &self,
        run_id: i64,
    ) -> Result<Vec<GenerationRow>, StoreError> {
        let rows = sqlx::query(AssertSqlSafe(format!(
            "SELECT {} FROM generations WHERE run_id = ? AND mean_fitness IS NOT NULL \
             AND best_fitness IS NOT NULL ORDER BY generation",
            super::read::GENERATION_COLUMNS
        )))
        .bind(run_id)
        .fetch_all(&self.pool)
        .await
        .map_err(|e| {
            self.err(
                format!("reading the finished generations of run {run_id}"),
                e,
            )
        })?;
        let mut out = Vec::with_capacity(rows.len());
        for r in &rows {
            let g = self.generation_row(r)?;
            // Generations finish in order; a gap would be a damaged file, and what follows
            // it is not a continuation of the run's curve.
            if g.generation as usize != out.len() {
                break;
            }
            out.push(g);
        }
        Ok(out)
    }

    /// The run's last finished generation (its statistics stored), `None` before generation
    /// 0 finishes; `generation + 1` generations are complete.
    pub async fn last_finished_generation(
        &self,
        run_id: i64,
    ) -> Result<Option<GenerationRow>, StoreError> {
        Ok(self.finished_generations(run_id).await?.pop())
    }
}

/// The world version a database's runs were simulated in, kept in SQLite's header
/// (`PRAGMA user_version`) rather than in a column, so that adding it needed no migration and
/// databases written before it still open read-only. It is per file, which is per run by
/// construction: `run`/`resume` refuse to continue a file of another world version and `merge`
/// refuses to mix versions. A file that never had it set (0) was written by world version 1,
/// the world before versions were stored.
impl Store {
    /// The database's world version (see above).
    pub async fn world_version(&self) -> Result<u32, StoreError> {
        let v: i64 = sqlx::query("PRAGMA user_version")
            .fetch_one(&self.pool)
            .await
            .map_err(|e| self.err("reading the world version (PRAGMA user_version)", e))?
            .get(0);
        Ok(if v <= 0 { 1 } else { v as u32 })
    }

    /// Records the world version of a database (a new one, or one being merged into).
    pub async fn set_world_version(&self, version: u32) -> Result<(), StoreError> {
        sqlx::query(AssertSqlSafe(format!("PRAGMA user_version = {version}")))
            .execute(&self.pool)
            .await
            .map_err(|e| self.err("recording the world version (PRAGMA user_version)", e))?;
        Ok(())
    }
}
