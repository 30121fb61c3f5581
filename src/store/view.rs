//! The read model's genome-free views: what a browser shows of generations, robots and trials
//! (`lamarck serve`, and any reader that lists a study without re-simulating it), decoded
//! here beside [`super::model`] so that no reader parses a stored row itself.
//!
//! None of these reads a genome (the BLOBs are most of a database's bytes) except
//! [`Store::trial_genome`], which reads one. Each is answered from an index of the 0001
//! schema: `generations`' primary key, `robots (run_id, generation, slot)`,
//! `robots (run_id, fitness)`, `robots_by_parent`, `trials (robot_id, idx)` and the trial
//! primary key.

use super::read::GENERATION_COLUMNS;
use super::rows::GenerationRow;
use super::{Store, StoreError};
use crate::body::Body;
use crate::learn::TrialKind;
use crate::terrain::Terrain;
use sqlx::Row;
use sqlx::sqlite::SqliteRow;

/// A finished generation's stored means, for the study's curves.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerationMeans {
    /// The run.
    pub run_id: i64,
    /// The generation.
    pub generation: u32,
    /// Mean fitness of the population.
    pub mean: f64,
    /// Mean before-learning fitness (`None` when no robot has one).
    pub before: Option<f64>,
}

/// One generation of a run as a browser lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerationView {
    /// The row (goal, sensor, statistics once finished).
    pub row: GenerationRow,
    /// Its terrain, decoded from `environment_json`.
    pub terrain: Terrain,
    /// Robots stored so far.
    pub robots: u32,
    /// Its fittest stored robot (the lowest slot among equals).
    pub best_robot: Option<i64>,
}

/// A robot without its genome, with how many children it has.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotView {
    /// Row id.
    pub id: i64,
    /// Run.
    pub run_id: i64,
    /// Generation.
    pub generation: u32,
    /// Slot.
    pub slot: u32,
    /// Parent's id (`None` in generation 0).
    pub parent_id: Option<i64>,
    /// The body as stored (text form).
    pub body_text: String,
    /// The body, decoded.
    pub body: Body,
    /// Fitness.
    pub fitness: f64,
    /// Before-learning fitness.
    pub before: Option<f64>,
    /// The robot's seed.
    pub seed: u64,
    /// Robots of the next generation whose parent it is.
    pub children: u32,
}

/// A trial without its genome, with the fitness of the parent's trial it copies.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialView {
    /// Row id.
    pub id: i64,
    /// Index in the lifetime.
    pub idx: u32,
    /// Where its genome came from.
    pub kind: TrialKind,
    /// The parent's trial it copies.
    pub source_trial_id: Option<i64>,
    /// Fitness.
    pub fitness: f64,
    /// The copied trial's fitness (on the parent).
    pub source_fitness: Option<f64>,
}

const ROBOT_VIEW: &str = "SELECT r.id, r.run_id, r.generation, r.slot, r.parent_id, r.body, \
    r.fitness, r.before_fitness, r.seed, \
    (SELECT count(*) FROM robots c WHERE c.parent_id = r.id) AS children FROM robots r";

impl Store {
    /// Every finished generation's means, by run and generation (one query for the whole
    /// file, where [`Store::finished_generations`] is one per run).
    pub async fn finished_means(&self) -> Result<Vec<GenerationMeans>, StoreError> {
        let rows = sqlx::query(
            "SELECT run_id, generation, mean_fitness, mean_before_fitness FROM generations \
             WHERE mean_fitness IS NOT NULL ORDER BY run_id, generation",
        )
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err("reading the finished generations' means", e))?;
        rows.iter()
            .map(|r| {
                let run_id: i64 = r.get("run_id");
                Ok(GenerationMeans {
                    run_id,
                    generation: self
                        .u32_col(r, "generation", || format!("a generation of run {run_id}"))?,
                    mean: r.get("mean_fitness"),
                    before: r.get("mean_before_fitness"),
                })
            })
            .collect()
    }

    /// Every generation of a run, with its terrain, robots stored and fittest robot.
    pub async fn generation_views(&self, run_id: i64) -> Result<Vec<GenerationView>, StoreError> {
        let rows = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {GENERATION_COLUMNS}, \
             (SELECT count(*) FROM robots r \
              WHERE r.run_id = g.run_id AND r.generation = g.generation) AS robots, \
             (SELECT r.id FROM robots r WHERE r.run_id = g.run_id AND r.generation = g.generation \
              ORDER BY r.fitness DESC, r.slot LIMIT 1) AS best_robot \
             FROM generations g WHERE g.run_id = ? ORDER BY g.generation"
        )))
        .bind(run_id)
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err(format!("reading the generations of run {run_id}"), e))?;
        rows.iter()
            .map(|r| {
                let row = self.generation_row(r)?;
                let label = || format!("generation {} of run {run_id}", row.generation);
                Ok(GenerationView {
                    terrain: self.terrain(&row)?,
                    robots: self.u32_col(r, "robots", label)?,
                    best_robot: r.get("best_robot"),
                    row,
                })
            })
            .collect()
    }

    fn robot_view(&self, r: &SqliteRow) -> Result<RobotView, StoreError> {
        let id: i64 = r.get("id");
        let label = || format!("robot {id}");
        let body_text: String = r.get("body");
        Ok(RobotView {
            id,
            run_id: r.get("run_id"),
            generation: self.u32_col(r, "generation", label)?,
            slot: self.u32_col(r, "slot", label)?,
            parent_id: r.get("parent_id"),
            body: self.decode_body(id, &body_text)?,
            body_text,
            fitness: r.get("fitness"),
            before: r.get("before_fitness"),
            seed: r.get::<i64, _>("seed") as u64,
            children: self.u32_col(r, "children", label)?,
        })
    }

    /// One robot, if stored.
    pub async fn robot(&self, id: i64) -> Result<Option<RobotView>, StoreError> {
        sqlx::query(sqlx::AssertSqlSafe(format!("{ROBOT_VIEW} WHERE r.id = ?")))
            .bind(id)
            .fetch_optional(&self.pool)
            .await
            .map_err(|e| self.err(format!("reading robot {id}"), e))?
            .map(|r| self.robot_view(&r))
            .transpose()
    }

    /// A robot's children, fittest first (slot breaks ties).
    pub async fn children(&self, id: i64) -> Result<Vec<RobotView>, StoreError> {
        let rows = sqlx::query(sqlx::AssertSqlSafe(format!(
            "{ROBOT_VIEW} WHERE r.parent_id = ? ORDER BY r.fitness DESC, r.slot"
        )))
        .bind(id)
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err(format!("reading the children of robot {id}"), e))?;
        rows.iter().map(|r| self.robot_view(r)).collect()
    }

    /// One page of a generation's robots, fittest first (slot breaks ties), and how many it
    /// has stored, from one snapshot.
    pub async fn generation_robots(
        &self,
        run_id: i64,
        generation: u32,
        limit: usize,
        offset: usize,
    ) -> Result<(Vec<RobotView>, usize), StoreError> {
        let what = || format!("reading robots of generation {generation} of run {run_id}");
        // One read transaction, so the page and the count come from the same snapshot.
        let mut tx = self.pool.begin().await.map_err(|e| self.err(what(), e))?;
        let rows = sqlx::query(sqlx::AssertSqlSafe(format!(
            "{ROBOT_VIEW} WHERE r.run_id = ? AND r.generation = ? \
             ORDER BY r.fitness DESC, r.slot LIMIT ? OFFSET ?"
        )))
        .bind(run_id)
        .bind(i64::from(generation))
        .bind(limit as i64)
        .bind(offset as i64)
        .fetch_all(&mut *tx)
        .await
        .map_err(|e| self.err(what(), e))?;
        let total: i64 =
            sqlx::query_scalar("SELECT count(*) FROM robots WHERE run_id = ? AND generation = ?")
                .bind(run_id)
                .bind(i64::from(generation))
                .fetch_one(&mut *tx)
                .await
                .map_err(|e| self.err(what(), e))?;
        tx.rollback().await.map_err(|e| self.err(what(), e))?;
        let robots = rows
            .iter()
            .map(|r| self.robot_view(r))
            .collect::<Result<_, _>>()?;
        Ok((robots, total as usize))
    }

    /// Selection's outcome for a generation: how many of its robots are parents of the next
    /// one's, and how many robots the next generation has stored.
    pub async fn selection(&self, run_id: i64, generation: u32) -> Result<(u32, u32), StoreError> {
        let next = i64::from(generation) + 1;
        let r = sqlx::query(
            "SELECT count(DISTINCT parent_id) AS parents, count(*) AS children FROM robots \
             WHERE run_id = ? AND generation = ?",
        )
        .bind(run_id)
        .bind(next)
        .fetch_one(&self.pool)
        .await
        .map_err(|e| self.err(format!("reading generation {next} of run {run_id}"), e))?;
        let label = || format!("generation {next} of run {run_id}");
        Ok((
            self.u32_col(&r, "parents", label)?,
            self.u32_col(&r, "children", label)?,
        ))
    }

    /// A robot's trials by index, without their genomes.
    pub async fn trial_views(&self, robot_id: i64) -> Result<Vec<TrialView>, StoreError> {
        let rows = sqlx::query(
            // The copied trial's fitness by a correlated subquery, not a LEFT JOIN: SQLite
            // materialises the whole `trials` view (schema 2) as a LEFT JOIN's right side,
            // which read every trial of the file (75 ms a robot on 120 MB; 0.04 ms this way).
            "SELECT t.id, t.idx, t.kind, t.source_trial_id, t.fitness, \
             (SELECT s.fitness FROM trials s WHERE s.id = t.source_trial_id) AS source_fitness \
             FROM trials t WHERE t.robot_id = ? ORDER BY t.idx",
        )
        .bind(robot_id)
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err(format!("reading the trials of robot {robot_id}"), e))?;
        rows.iter()
            .map(|r| {
                let id: i64 = r.get("id");
                Ok(TrialView {
                    id,
                    idx: self.u32_col(r, "idx", || format!("trial {id}"))?,
                    kind: self.trial_kind(id, &r.get::<String, _>("kind"))?,
                    source_trial_id: r.get("source_trial_id"),
                    fitness: r.get("fitness"),
                    source_fitness: r.get("source_fitness"),
                })
            })
            .collect()
    }

    /// The genome a robot's trial evaluated (an inherited trial's is its source's), if the
    /// trial is stored.
    pub async fn trial_genome(
        &self,
        robot_id: i64,
        idx: u32,
    ) -> Result<Option<Vec<f64>>, StoreError> {
        let what = || format!("reading the genome of trial {idx} of robot {robot_id}");
        let bytes: Option<Vec<u8>> =
            sqlx::query_scalar("SELECT genome FROM trials WHERE robot_id = ? AND idx = ?")
                .bind(robot_id)
                .bind(i64::from(idx))
                .fetch_optional(&self.pool)
                .await
                .map_err(|e| self.err(what(), e))?;
        bytes
            .map(|b| self.genes(&b, || format!("trial {idx} of robot {robot_id}")))
            .transpose()
    }
}
