//! The server's own reads, all in one place so they can later join the store's read model.
//! None reads a genome (the BLOBs are most of a database's bytes), and each is answered from
//! an index of the 0001 schema: `generations`' primary key, `robots (run_id, generation, slot)`,
//! `robots_by_parent`, `trials (robot_id, idx)` and the trial primary key.

use super::error::PageError;
use crate::learn::TrialKind;
use sqlx::Row;
use sqlx::sqlite::{SqlitePool, SqliteRow};

/// A generation's stored means, for the study's curves.
#[derive(Clone, Debug, PartialEq)]
pub struct FinishedMeans {
    /// The run.
    pub run_id: i64,
    /// The generation.
    pub generation: u32,
    /// Mean fitness.
    pub mean: f64,
    /// Mean before-learning fitness.
    pub before: Option<f64>,
}

/// Every finished generation's means, by run and generation.
pub async fn finished_means(pool: &SqlitePool) -> Result<Vec<FinishedMeans>, PageError> {
    let rows = sqlx::query(
        "SELECT run_id, generation, mean_fitness, mean_before_fitness FROM generations \
         WHERE mean_fitness IS NOT NULL ORDER BY run_id, generation",
    )
    .fetch_all(pool)
    .await?;
    rows.iter()
        .map(|r| {
            Ok(FinishedMeans {
                run_id: r.get(0),
                generation: u32_of(r, 1)?,
                mean: r.get(2),
                before: r.get(3),
            })
        })
        .collect()
}

/// One generation of a run with its statistics and how many robots are stored.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerationLine {
    /// The generation.
    pub generation: u32,
    /// Terrain JSON.
    pub environment_json: String,
    /// `right` or `left`.
    pub goal: String,
    /// Direction sensor on.
    pub sensor: bool,
    /// Mean fitness (finished generations).
    pub mean: Option<f64>,
    /// Best fitness (finished generations).
    pub best: Option<f64>,
    /// Mean before-learning fitness.
    pub before: Option<f64>,
    /// Robots stored so far.
    pub robots: u32,
}

/// Every generation of a run.
pub async fn run_generations(
    pool: &SqlitePool,
    run_id: i64,
) -> Result<Vec<GenerationLine>, PageError> {
    let rows = sqlx::query(
        "SELECT g.generation, g.environment_json, g.goal, g.sensor, g.mean_fitness, \
         g.best_fitness, g.mean_before_fitness, \
         (SELECT count(*) FROM robots r WHERE r.run_id = g.run_id AND r.generation = g.generation) \
         FROM generations g WHERE g.run_id = ? ORDER BY g.generation",
    )
    .bind(run_id)
    .fetch_all(pool)
    .await?;
    rows.iter()
        .map(|r| {
            Ok(GenerationLine {
                generation: u32_of(r, 0)?,
                environment_json: r.get(1),
                goal: r.get(2),
                sensor: r.get(3),
                mean: r.get(4),
                best: r.get(5),
                before: r.get(6),
                robots: u32_of(r, 7)?,
            })
        })
        .collect()
}

/// A robot without its genome, with how many children it has.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotLine {
    /// Row id.
    pub id: i64,
    /// Run.
    pub run_id: i64,
    /// Generation.
    pub generation: u32,
    /// Slot.
    pub slot: u32,
    /// Parent's id.
    pub parent_id: Option<i64>,
    /// Body text form.
    pub body: String,
    /// Fitness.
    pub fitness: f64,
    /// Before-learning fitness.
    pub before: Option<f64>,
    /// The robot's seed (u64 bits).
    pub seed: u64,
    /// Robots of the next generation whose parent it is.
    pub children: u32,
}

const ROBOT_LINE: &str = "SELECT r.id, r.run_id, r.generation, r.slot, r.parent_id, r.body, \
    r.fitness, r.before_fitness, r.seed, \
    (SELECT count(*) FROM robots c WHERE c.parent_id = r.id) FROM robots r";

fn robot_line(r: &SqliteRow) -> Result<RobotLine, PageError> {
    Ok(RobotLine {
        id: r.get(0),
        run_id: r.get(1),
        generation: u32_of(r, 2)?,
        slot: u32_of(r, 3)?,
        parent_id: r.get(4),
        body: r.get(5),
        fitness: r.get(6),
        before: r.get(7),
        seed: r.get::<i64, _>(8) as u64,
        children: u32_of(r, 9)?,
    })
}

/// One page of a generation's robots, best first (slot breaks ties), and how many it has.
pub async fn generation_robots(
    pool: &SqlitePool,
    run_id: i64,
    generation: u32,
    limit: usize,
    offset: usize,
) -> Result<(Vec<RobotLine>, usize), PageError> {
    // One read transaction, so the page and the count come from the same snapshot.
    let mut tx = pool.begin().await?;
    let rows = sqlx::query(sqlx::AssertSqlSafe(format!(
        "{ROBOT_LINE} WHERE r.run_id = ? AND r.generation = ? \
         ORDER BY r.fitness DESC, r.slot LIMIT ? OFFSET ?"
    )))
    .bind(run_id)
    .bind(i64::from(generation))
    .bind(limit as i64)
    .bind(offset as i64)
    .fetch_all(&mut *tx)
    .await?;
    let total: i64 =
        sqlx::query_scalar("SELECT count(*) FROM robots WHERE run_id = ? AND generation = ?")
            .bind(run_id)
            .bind(i64::from(generation))
            .fetch_one(&mut *tx)
            .await?;
    tx.rollback().await?;
    let robots = rows.iter().map(robot_line).collect::<Result<_, _>>()?;
    Ok((robots, total as usize))
}

/// How many robots of a generation are stored.
pub async fn robot_count(
    pool: &SqlitePool,
    run_id: i64,
    generation: u32,
) -> Result<usize, PageError> {
    let n: i64 =
        sqlx::query_scalar("SELECT count(*) FROM robots WHERE run_id = ? AND generation = ?")
            .bind(run_id)
            .bind(i64::from(generation))
            .fetch_one(pool)
            .await?;
    Ok(n as usize)
}

/// Selection's outcome for a generation: how many of its robots became parents of the next
/// one, and how many children the next generation has stored.
pub async fn selection(
    pool: &SqlitePool,
    run_id: i64,
    generation: u32,
) -> Result<(u32, u32), PageError> {
    let r = sqlx::query(
        "SELECT count(DISTINCT parent_id), count(*) FROM robots \
         WHERE run_id = ? AND generation = ?",
    )
    .bind(run_id)
    .bind(i64::from(generation) + 1)
    .fetch_one(pool)
    .await?;
    Ok((u32_of(&r, 0)?, u32_of(&r, 1)?))
}

/// One robot, if stored.
pub async fn robot(pool: &SqlitePool, id: i64) -> Result<Option<RobotLine>, PageError> {
    let row = sqlx::query(sqlx::AssertSqlSafe(format!("{ROBOT_LINE} WHERE r.id = ?")))
        .bind(id)
        .fetch_optional(pool)
        .await?;
    row.as_ref().map(robot_line).transpose()
}

/// A robot's children, best first.
pub async fn children(pool: &SqlitePool, id: i64) -> Result<Vec<RobotLine>, PageError> {
    let rows = sqlx::query(sqlx::AssertSqlSafe(format!(
        "{ROBOT_LINE} WHERE r.parent_id = ? ORDER BY r.fitness DESC, r.slot"
    )))
    .bind(id)
    .fetch_all(pool)
    .await?;
    rows.iter().map(robot_line).collect()
}

/// A trial without its genome, with the fitness of the parent's trial it copies.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialLine {
    /// Row id.
    pub id: i64,
    /// Index in the lifetime.
    pub idx: u32,
    /// Kind.
    pub kind: TrialKind,
    /// The parent's trial it copies.
    pub source_trial_id: Option<i64>,
    /// Fitness.
    pub fitness: f64,
    /// The copied trial's fitness (on the parent).
    pub source_fitness: Option<f64>,
}

/// A robot's trials by index.
pub async fn trials(pool: &SqlitePool, robot_id: i64) -> Result<Vec<TrialLine>, PageError> {
    let rows = sqlx::query(
        "SELECT t.id, t.idx, t.kind, t.source_trial_id, t.fitness, s.fitness \
         FROM trials t LEFT JOIN trials s ON s.id = t.source_trial_id \
         WHERE t.robot_id = ? ORDER BY t.idx",
    )
    .bind(robot_id)
    .fetch_all(pool)
    .await?;
    rows.iter()
        .map(|r| {
            let kind: String = r.get(2);
            Ok(TrialLine {
                id: r.get(0),
                idx: u32_of(r, 1)?,
                kind: TrialKind::parse(&kind).ok_or_else(|| {
                    PageError::internal(format!(
                        "trial {} has kind {kind:?}; valid: initial, inherited, suggested, episode",
                        r.get::<i64, _>(0)
                    ))
                })?,
                source_trial_id: r.get(3),
                fitness: r.get(4),
                source_fitness: r.get(5),
            })
        })
        .collect()
}

fn u32_of(r: &SqliteRow, i: usize) -> Result<u32, PageError> {
    let v: i64 = r.get(i);
    u32::try_from(v).map_err(|_| PageError::internal(format!("column {i} holds {v}, not a u32")))
}
