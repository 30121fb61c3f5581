//! Writes. Each public method is one transaction, so a reader (or a resumed run) never sees
//! half a robot or half a batch.

use super::genome;
use super::rows::{
    GenerationRow, GenerationStats, GenerationTiming, NewRobot, NewRun, NewTrial, RunState,
};
use super::{Store, StoreError};
use crate::ids::{robot_id, trial_id};
use sqlx::sqlite::Sqlite;
use sqlx::{Row, Transaction};

/// Stores one trial (binds: id, robot id, index, kind, source trial id, genome, fitness). An
/// inherited trial whose genome is bit for bit its source's (always, as the engine writes
/// them) stores NULL and names the trial holding those bytes in `genome_of`: the source, or
/// the source's own holder when the source is itself a shared copy, so the `trials` view
/// resolves every genome with one lookup (migrations/0002_inherited_genomes.sql). Comparing
/// the bytes here, not trusting the kind, keeps every stored value exact whatever is passed.
pub(super) const INSERT_TRIAL: &str = "INSERT INTO trial_rows \
    (id, robot_id, idx, kind, source_trial_id, genome, genome_of, fitness) \
    SELECT ?1, ?2, ?3, ?4, ?5, CASE WHEN h.id IS NULL THEN ?6 END, h.id, ?7 \
    FROM (SELECT 1) LEFT JOIN (\
        SELECT g.id FROM trial_rows s JOIN trial_rows g ON g.id = coalesce(s.genome_of, s.id) \
        WHERE ?4 = 'inherited' AND s.id = ?5 AND g.genome = ?6) h ON 1 \
    RETURNING id";

/// The ids given to a stored robot and its trials (in the order the trials were passed).
pub type RobotIds = (i64, Vec<i64>);

impl Store {
    /// Creates a run in state `running`; returns its id (chosen by SQLite).
    pub async fn create_run(&self, run: &NewRun) -> Result<i64, StoreError> {
        self.create_run_with_id(None, run).await
    }

    /// Creates a run with the given id (`None`: SQLite chooses). The engine passes task
    /// index + 1, so run ids, and the robot and trial ids derived from them, are the same in
    /// every database of the scenario and databases of different tasks merge without clashes.
    pub async fn create_run_with_id(
        &self,
        id: Option<i64>,
        run: &NewRun,
    ) -> Result<i64, StoreError> {
        let what = || {
            format!(
                "creating run {} repetition {}",
                run.condition, run.repetition
            )
        };
        let row = sqlx::query(
            "INSERT INTO runs (id, scenario_name, scenario_hash, scenario_text, condition, \
             condition_json, repetition, seed, status, generations) \
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, 'running', ?) RETURNING id",
        )
        .bind(id)
        .bind(&run.scenario_name)
        .bind(&run.scenario_hash)
        .bind(&run.scenario_text)
        .bind(&run.condition)
        .bind(&run.condition_json)
        .bind(i64::from(run.repetition))
        .bind(run.seed as i64)
        .bind(i64::from(run.generations))
        .fetch_one(&self.pool)
        .await
        .map_err(|e| self.err(what(), e))?;
        Ok(row.get(0))
    }

    /// Sets a run's state.
    pub async fn set_run_status(&self, run_id: i64, status: RunState) -> Result<(), StoreError> {
        let done = sqlx::query("UPDATE runs SET status = ? WHERE id = ?")
            .bind(status.as_str())
            .bind(run_id)
            .execute(&self.pool)
            .await
            .map_err(|e| self.err(format!("setting run {run_id} to {}", status.as_str()), e))?;
        if done.rows_affected() == 0 {
            return Err(self.not_found(format!("run {run_id}")));
        }
        Ok(())
    }

    /// Stores a generation's environment; call it before storing the generation's robots
    /// (they reference it). Its statistics are usually `None` until [`Store::finish_generation`].
    pub async fn insert_generation(&self, row: &GenerationRow) -> Result<(), StoreError> {
        let what = format!(
            "storing generation {} of run {}",
            row.generation, row.run_id
        );
        let stats = row.stats;
        if let Some(s) = &stats {
            self.check_stats(&what, s)?;
        }
        sqlx::query(
            "INSERT INTO generations (run_id, generation, environment_json, goal, sensor, \
             mean_fitness, best_fitness, mean_before_fitness) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(row.run_id)
        .bind(i64::from(row.generation))
        .bind(&row.environment_json)
        .bind(goal_str(row.goal))
        .bind(row.sensor)
        .bind(stats.map(|s| s.mean))
        .bind(stats.map(|s| s.best))
        .bind(stats.and_then(|s| s.mean_before))
        .execute(&self.pool)
        .await
        .map_err(|e| self.err(what, e))?;
        Ok(())
    }

    /// Stores a generation's statistics, marking it finished.
    pub async fn finish_generation(
        &self,
        run_id: i64,
        generation: u32,
        stats: &GenerationStats,
    ) -> Result<(), StoreError> {
        self.finish_generation_timed(run_id, generation, stats, None)
            .await
    }

    /// [`Store::finish_generation`], also storing how long the generation took
    /// (`generation_timings`, schema 3; for `status`'s pace only, never read back by a run,
    /// so it cannot change a result) in the same transaction: a generation that reads as
    /// finished has its timing too.
    pub async fn finish_generation_timed(
        &self,
        run_id: i64,
        generation: u32,
        stats: &GenerationStats,
        timing: Option<&GenerationTiming>,
    ) -> Result<(), StoreError> {
        let what = format!("finishing generation {generation} of run {run_id}");
        self.check_stats(&what, stats)?;
        if let Some(t) = timing
            && !(t.seconds.is_finite() && t.seconds >= 0.0)
        {
            return Err(StoreError::BadValue {
                path: self.path.to_path_buf(),
                what: format!(
                    "{what}: {} seconds; a finite time >= 0 is required",
                    t.seconds
                ),
            });
        }
        let mut tx = self.begin().await?;
        let done = sqlx::query(
            "UPDATE generations SET mean_fitness = ?, best_fitness = ?, mean_before_fitness = ? \
             WHERE run_id = ? AND generation = ?",
        )
        .bind(stats.mean)
        .bind(stats.best)
        .bind(stats.mean_before)
        .bind(run_id)
        .bind(i64::from(generation))
        .execute(&mut *tx)
        .await
        .map_err(|e| self.err(what.clone(), e))?;
        if done.rows_affected() == 0 {
            return Err(self.not_found(format!("generation {generation} of run {run_id}")));
        }
        if let Some(t) = timing {
            sqlx::query(
                "INSERT OR REPLACE INTO generation_timings (run_id, generation, seconds, robots, \
                 population) VALUES (?, ?, ?, ?, ?)",
            )
            .bind(run_id)
            .bind(i64::from(generation))
            .bind(t.seconds)
            .bind(i64::from(t.robots))
            .bind(i64::from(t.population))
            .execute(&mut *tx)
            .await
            .map_err(|e| self.err(what.clone(), e))?;
        }
        tx.commit().await.map_err(|e| self.err(what, e))?;
        Ok(())
    }

    /// Stores a robot and all its trials in one transaction: either all of it is stored or
    /// none. Returns the robot's id and its trials' ids in the order given.
    pub async fn insert_robot(
        &self,
        robot: &NewRobot,
        trials: &[NewTrial],
    ) -> Result<RobotIds, StoreError> {
        let mut tx = self.begin().await?;
        let ids = self.insert_robot_in(&mut tx, robot, trials).await?;
        tx.commit()
            .await
            .map_err(|e| self.err(robot_what(robot, "committing"), e))?;
        Ok(ids)
    }

    /// Stores several robots (each with its trials) in one transaction: all or none.
    pub async fn insert_robots(
        &self,
        robots: &[(NewRobot, Vec<NewTrial>)],
    ) -> Result<Vec<RobotIds>, StoreError> {
        let mut tx = self.begin().await?;
        let mut out = Vec::with_capacity(robots.len());
        for (robot, trials) in robots {
            out.push(self.insert_robot_in(&mut tx, robot, trials).await?);
        }
        tx.commit()
            .await
            .map_err(|e| self.err(format!("committing a batch of {} robots", robots.len()), e))?;
        Ok(out)
    }

    /// `BEGIN IMMEDIATE`: take the write lock up front, so waiting for another writer goes
    /// through the busy timeout instead of failing at the first write.
    pub(super) async fn begin(&self) -> Result<Transaction<'static, Sqlite>, StoreError> {
        self.pool
            .begin_with("BEGIN IMMEDIATE")
            .await
            .map_err(|e| self.err("starting a write transaction", e))
    }

    async fn insert_robot_in(
        &self,
        tx: &mut Transaction<'static, Sqlite>,
        robot: &NewRobot,
        trials: &[NewTrial],
    ) -> Result<RobotIds, StoreError> {
        self.check_robot(robot, trials)?;
        let row = sqlx::query(
            "INSERT INTO robots (id, run_id, generation, slot, parent_id, body, genome, fitness, \
             before_fitness, seed) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING id",
        )
        .bind(robot_id(robot.run_id, robot.generation, robot.slot))
        .bind(robot.run_id)
        .bind(i64::from(robot.generation))
        .bind(i64::from(robot.slot))
        .bind(robot.parent_id)
        .bind(&robot.body)
        .bind(robot.genome.as_deref().map(genome::encode))
        .bind(robot.fitness)
        .bind(robot.before_fitness)
        .bind(robot.seed as i64)
        .fetch_one(&mut **tx)
        .await
        .map_err(|e| self.err(robot_what(robot, "storing"), e))?;
        let robot_id: i64 = row.get(0);
        let mut trial_ids = Vec::with_capacity(trials.len());
        for t in trials {
            let row = sqlx::query(INSERT_TRIAL)
                .bind(trial_id(robot_id, t.idx))
                .bind(robot_id)
                .bind(i64::from(t.idx))
                .bind(t.kind.as_str())
                .bind(t.source_trial_id)
                .bind(genome::encode(&t.genome))
                .bind(t.fitness)
                .fetch_one(&mut **tx)
                .await
                .map_err(|e| {
                    self.err(
                        format!("{}: trial {}", robot_what(robot, "storing"), t.idx),
                        e,
                    )
                })?;
            trial_ids.push(row.get(0));
        }
        Ok((robot_id, trial_ids))
    }

    /// Rejects what SQLite would silently store differently: NaN becomes NULL in SQLite.
    fn check_robot(&self, robot: &NewRobot, trials: &[NewTrial]) -> Result<(), StoreError> {
        let bad = |what: String| StoreError::BadValue {
            path: self.path.to_path_buf(),
            what: format!("{}: {what}", robot_what(robot, "storing")),
        };
        if robot.fitness.is_nan() {
            return Err(bad("fitness is NaN; a finite fitness is required".into()));
        }
        if robot.before_fitness.is_some_and(f64::is_nan) {
            return Err(bad("before_fitness is NaN; give a number or None".into()));
        }
        if robot.genome.as_ref().is_some_and(Vec::is_empty) {
            return Err(bad("genome is empty; give the genes or None".into()));
        }
        for t in trials {
            if t.fitness.is_nan() {
                return Err(bad(format!(
                    "trial {} fitness is NaN; a finite fitness is required",
                    t.idx
                )));
            }
            if t.genome.is_empty() {
                return Err(bad(format!("trial {} genome is empty", t.idx)));
            }
        }
        Ok(())
    }

    fn check_stats(&self, what: &str, s: &GenerationStats) -> Result<(), StoreError> {
        if s.mean.is_nan() || s.best.is_nan() || s.mean_before.is_some_and(f64::is_nan) {
            return Err(StoreError::BadValue {
                path: self.path.to_path_buf(),
                what: format!("{what}: statistics contain NaN ({s:?}); numbers are required"),
            });
        }
        Ok(())
    }

    pub(super) fn not_found(&self, what: String) -> StoreError {
        StoreError::NotFound {
            path: self.path.to_path_buf(),
            what,
        }
    }
}

fn robot_what(r: &NewRobot, verb: &str) -> String {
    format!(
        "{verb} robot (run {}, generation {}, slot {})",
        r.run_id, r.generation, r.slot
    )
}

/// The stored name of a goal.
pub(super) fn goal_str(goal: crate::episode::Goal) -> &'static str {
    match goal {
        crate::episode::Goal::Right => "right",
        crate::episode::Goal::Left => "left",
    }
}
