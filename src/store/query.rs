//! The CLI's questions: run status, a robot's ancestry, per-generation statistics.

use super::rows::{
    Activity, GenStats, GenerationTiming, LineageStep, RunPace, RunState, RunStatus,
};
use super::{Store, StoreError};
use sqlx::Row;
use std::collections::BTreeMap;
use std::io::Write;

impl Store {
    /// What to say of a robot id with no row. When its run's generation has finished (its
    /// statistics are stored) and its slot is within the population, the robot was written, so a missing row is damage SQLite
    /// did not notice on this read, not a wrong id; the message says how to scan for it.
    async fn missing_robot(&self, robot_id: i64) -> String {
        let what = format!("robot {robot_id}");
        let Some((run, generation, slot)) = crate::ids::split_robot_id(robot_id) else {
            return what;
        };
        let population = match self.decoded_run(run).await {
            Ok(Some(r)) => r.scenario.evolution.population,
            _ => return what,
        };
        if slot as usize >= population {
            return what;
        }
        let finished: Option<i64> = sqlx::query_scalar(
            "SELECT 1 FROM generations WHERE run_id = ? AND generation = ? \
             AND mean_fitness IS NOT NULL",
        )
        .bind(run)
        .bind(generation as i64)
        .fetch_optional(&self.pool)
        .await
        .ok()
        .flatten();
        match finished {
            Some(_) => format!(
                "{what} (run {run}, generation {generation}, which has finished, so its robots \
                 were stored: `lamarck status --db {} --check` scans the file for damage)",
                self.path.display()
            ),
            None => what,
        }
    }

    /// One line per run, ordered by condition, repetition and id, with what each is doing
    /// now ([`Activity`]: the writer lock is probed once for the whole file).
    pub async fn status(&self) -> Result<Vec<RunStatus>, StoreError> {
        let rows = sqlx::query(
            "SELECT ru.id, ru.condition, ru.repetition, ru.status, ru.generations, \
             (SELECT count(*) FROM generations g \
              WHERE g.run_id = ru.id AND g.mean_fitness IS NOT NULL) AS done, \
             (SELECT count(*) FROM robots r WHERE r.run_id = ru.id) AS robots, \
             ru.best, \
             (SELECT min(r.id) FROM robots r WHERE r.run_id = ru.id AND r.fitness = ru.best) \
               AS best_robot \
             FROM (SELECT runs.*, \
                   (SELECT max(r.fitness) FROM robots r WHERE r.run_id = runs.id) AS best \
                   FROM runs) ru \
             ORDER BY ru.condition, ru.repetition, ru.id",
        )
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err("reading run status", e))?;
        let writer = super::writer_present(&self.path);
        rows.iter()
            .map(|r| {
                let id: i64 = r.get("id");
                let label = || format!("run {id}");
                let status: String = r.get("status");
                let status = RunState::parse(&status)
                    .ok_or_else(|| self.bad(format!("run {id} has status {status:?}")))?;
                Ok(RunStatus {
                    run_id: id,
                    condition: r.get("condition"),
                    repetition: self.u32_col(r, "repetition", label)?,
                    status,
                    activity: Activity::of(status, writer),
                    generations_done: self.u32_col(r, "done", label)?,
                    generations_planned: self.u32_col(r, "generations", label)?,
                    robots: r.get::<i64, _>("robots") as u64,
                    best_fitness: r.get("best"),
                    best_robot: r.get("best_robot"),
                })
            })
            .collect()
    }

    /// Each run's recent pace ([`RunPace`]) from its stored generation timings; runs without
    /// one are absent, and so is every run of a database older than schema 3 (which has no
    /// timings table: it is read as it is, not upgraded).
    pub async fn run_paces(&self) -> Result<BTreeMap<i64, RunPace>, StoreError> {
        let what = "reading generation timings";
        let has_table: i64 = sqlx::query_scalar(
            "SELECT count(*) FROM sqlite_master \
             WHERE type = 'table' AND name = 'generation_timings'",
        )
        .fetch_one(&self.pool)
        .await
        .map_err(|e| self.err(what, e))?;
        if has_table == 0 {
            return Ok(BTreeMap::new());
        }
        let rows = sqlx::query(
            "SELECT run_id, seconds, robots, population FROM generation_timings \
             ORDER BY run_id, generation",
        )
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err(what, e))?;
        let mut timings: BTreeMap<i64, Vec<GenerationTiming>> = BTreeMap::new();
        for r in &rows {
            let count = |col: &str| u32::try_from(r.get::<i64, _>(col)).unwrap_or(0);
            timings
                .entry(r.get("run_id"))
                .or_default()
                .push(GenerationTiming {
                    seconds: r.get("seconds"),
                    robots: count("robots"),
                    population: count("population"),
                });
        }
        Ok(timings
            .into_iter()
            .filter_map(|(run, t)| RunPace::from_timings(&t).map(|p| (run, p)))
            .collect())
    }

    /// The ancestry of a robot: the robot first, then its parent, back to generation 0.
    pub async fn lineage(&self, robot_id: i64) -> Result<Vec<LineageStep>, StoreError> {
        let rows = sqlx::query(
            "WITH RECURSIVE chain(id, depth) AS ( \
               SELECT id, 0 FROM robots WHERE id = ? \
               UNION ALL \
               SELECT r.parent_id, c.depth + 1 FROM chain c JOIN robots r ON r.id = c.id \
               WHERE r.parent_id IS NOT NULL) \
             SELECT r.id, r.run_id, r.generation, r.slot, r.body, r.fitness, r.before_fitness, \
               (SELECT count(*) FROM trials t \
                WHERE t.robot_id = r.id AND t.source_trial_id IS NOT NULL) AS inherited, \
               (SELECT count(*) FROM trials t JOIN trials s ON s.id = t.source_trial_id \
                WHERE t.robot_id = r.id AND t.fitness > s.fitness) AS improved \
             FROM chain c JOIN robots r ON r.id = c.id ORDER BY c.depth",
        )
        .bind(robot_id)
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err(format!("reading the lineage of robot {robot_id}"), e))?;
        if rows.is_empty() {
            return Err(self.not_found(self.missing_robot(robot_id).await));
        }
        rows.iter()
            .map(|r| {
                let id: i64 = r.get("id");
                let label = || format!("robot {id}");
                Ok(LineageStep {
                    robot_id: id,
                    run_id: r.get("run_id"),
                    generation: self.u32_col(r, "generation", label)?,
                    slot: self.u32_col(r, "slot", label)?,
                    body: r.get("body"),
                    fitness: r.get("fitness"),
                    before_fitness: r.get("before_fitness"),
                    inherited_trials: self.u32_col(r, "inherited", label)?,
                    inherited_improved: self.u32_col(r, "improved", label)?,
                })
            })
            .collect()
    }

    /// Population statistics per generation, computed from the stored robots (so they also
    /// cover a generation that is still running), for one run or all, ordered by run id and
    /// generation. The mean sums in slot order; the median of an even count is the mean of
    /// the two middle values; the before-learning mean skips robots without one.
    pub async fn generation_stats(&self, run_id: Option<i64>) -> Result<Vec<GenStats>, StoreError> {
        let rows = sqlx::query(
            "SELECT r.run_id, ru.condition, ru.repetition, r.generation, r.fitness, \
             r.before_fitness FROM robots r JOIN runs ru ON ru.id = r.run_id \
             WHERE ?1 IS NULL OR r.run_id = ?1 ORDER BY r.run_id, r.generation, r.slot",
        )
        .bind(run_id)
        .fetch_all(&self.pool)
        .await
        .map_err(|e| self.err("reading generation statistics", e))?;
        let mut out = Vec::new();
        let mut group: Vec<(f64, Option<f64>)> = Vec::new();
        let mut key: Option<(i64, String, u32, u32)> = None;
        for r in &rows {
            let run: i64 = r.get("run_id");
            let label = || format!("a robot of run {run}");
            let this = (
                run,
                r.get::<String, _>("condition"),
                self.u32_col(r, "repetition", label)?,
                self.u32_col(r, "generation", label)?,
            );
            if key.as_ref().is_some_and(|k| (k.0, k.3) != (this.0, this.3)) {
                out.push(summarise(key.take().expect("checked"), &group));
                group.clear();
            }
            key.get_or_insert(this);
            group.push((r.get("fitness"), r.get("before_fitness")));
        }
        if let Some(k) = key {
            out.push(summarise(k, &group));
        }
        Ok(out)
    }
}

fn summarise(key: (i64, String, u32, u32), group: &[(f64, Option<f64>)]) -> GenStats {
    let n = group.len();
    let mean = group.iter().map(|g| g.0).sum::<f64>() / n as f64;
    let mut sorted: Vec<f64> = group.iter().map(|g| g.0).collect();
    sorted.sort_by(f64::total_cmp);
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    };
    let before: Vec<f64> = group.iter().filter_map(|g| g.1).collect();
    let mean_before =
        (!before.is_empty()).then(|| before.iter().sum::<f64>() / before.len() as f64);
    GenStats {
        run_id: key.0,
        condition: key.1,
        repetition: key.2,
        generation: key.3,
        robots: n as u32,
        mean,
        median,
        best: sorted[n - 1],
        mean_before,
    }
}

/// Writes generation statistics as CSV (RFC 4180: a header line, fields quoted when they
/// contain a comma, quote or newline; an absent before-learning mean is an empty field).
/// Floats are written in Rust's shortest round-trip form, so the CSV loses nothing.
pub fn write_generation_stats_csv<W: Write>(mut w: W, stats: &[GenStats]) -> std::io::Result<()> {
    writeln!(
        w,
        "run_id,condition,repetition,generation,robots,mean_fitness,median_fitness,best_fitness,mean_before_fitness"
    )?;
    for s in stats {
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{}",
            s.run_id,
            csv_field(&s.condition),
            s.repetition,
            s.generation,
            s.robots,
            s.mean,
            s.median,
            s.best,
            s.mean_before.map(|m| m.to_string()).unwrap_or_default()
        )?;
    }
    w.flush()
}

/// One CSV field (RFC 4180): quoted when it holds a comma, quote or line break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_even_count_is_the_mean_of_the_middle_two() {
        let s = summarise(
            (1, "c".into(), 0, 0),
            &[(4.0, None), (1.0, Some(2.0)), (3.0, None), (2.0, Some(4.0))],
        );
        assert_eq!(s.median, 2.5);
        assert_eq!(s.mean, 2.5);
        assert_eq!(s.best, 4.0);
        assert_eq!(s.mean_before, Some(3.0));
        assert_eq!(s.robots, 4);
    }

    #[test]
    fn csv_quotes_fields_with_commas_and_quotes() {
        assert_eq!(csv_field("plain"), "plain");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
    }
}
