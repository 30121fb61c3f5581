//! The text tables of `status`, `lineage` and `export`, and of the summary after a run: the
//! presentation of the store's read model, kept beside the commands that print it.

use lamarck::store::{Store, StoreError};

/// One line per run: condition, repetition, status, generations, best fitness, and for a
/// run in progress its pace (wall time per generation over its last timed generations) and
/// the time it has left at that pace. The status is the run's [`Activity`]: `running` only
/// while a process holds the database's writer lock, `stopped` for a run whose writer is gone
/// without finishing it.
pub async fn status_lines(store: &Store) -> Result<Vec<String>, StoreError> {
    Ok(status_table(store).await?.0)
}

/// [`status_lines`], and a line of advice for each run that is stopped or interrupted (for
/// standard error: the table stays one header and one line per run for scripts).
pub async fn status_table(store: &Store) -> Result<(Vec<String>, Vec<String>), StoreError> {
    let rows = store.status().await?;
    let paces = store.run_paces().await?;
    // The world version is per file (store::model); a column rather than a line of its own, so
    // that the table stays one header and one line per run for scripts that read it.
    let world = store.world_version().await?;
    let mut out = vec![format!(
        "{:>4}  {:<34} {:>4}  {:<11} {:>11}  {:>8}  {:>10}  {:>8}  {:>8}  {:>5}",
        "run",
        "condition",
        "rep",
        "status",
        "generations",
        "robots",
        "best",
        "pace/gen",
        "left",
        "world"
    )];
    let mut advice = Vec::new();
    for r in rows {
        let pace = paces.get(&r.run_id).filter(|_| r.activity.is_running());
        if let Some(a) = r.activity.advice(store.path()) {
            advice.push(format!(
                "run {} ({} repetition {}) is {}: {a}",
                r.run_id,
                r.condition,
                r.repetition,
                r.activity.as_str()
            ));
        }
        out.push(format!(
            "{:>4}  {:<34} {:>4}  {:<11} {:>5}/{:<5}  {:>8}  {:>10}  {:>8}  {:>8}  {:>5}",
            r.run_id,
            r.condition,
            r.repetition,
            r.activity.as_str(),
            r.generations_done,
            r.generations_planned,
            r.robots,
            r.best_fitness
                .map(|f| format!("{f:.3}"))
                .unwrap_or_else(|| "-".into()),
            pace.map(|p| compact_duration(p.seconds_per_generation))
                .unwrap_or_else(|| "-".into()),
            pace.map(|p| compact_duration(p.seconds_left(
                r.generations_done,
                r.generations_planned,
                r.robots
            )))
            .unwrap_or_else(|| "-".into()),
            world
        ));
    }
    Ok((out, advice))
}

/// `status --json`: one object per run with what the table shows, at full precision, and the
/// advice for a stopped run.
pub async fn status_json(store: &Store) -> Result<serde_json::Value, StoreError> {
    let rows = store.status().await?;
    let paces = store.run_paces().await?;
    let world = store.world_version().await?;
    let runs: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            let pace = paces.get(&r.run_id).filter(|_| r.activity.is_running());
            serde_json::json!({
                "run_id": r.run_id,
                "condition": r.condition,
                "repetition": r.repetition,
                "status": r.activity,
                "stored_status": r.status,
                "generations_done": r.generations_done,
                "generations_planned": r.generations_planned,
                "robots": r.robots,
                "best_fitness": r.best_fitness,
                "best_robot": r.best_robot,
                "seconds_per_generation": pace.map(|p| p.seconds_per_generation),
                "seconds_left": pace.map(|p| p.seconds_left(
                    r.generations_done,
                    r.generations_planned,
                    r.robots
                )),
                "advice": r.activity.advice(store.path()),
            })
        })
        .collect();
    Ok(serde_json::json!({
        "database": store.path(),
        "world_version": world,
        "writer_present": store.writer_present(),
        "runs": runs,
    }))
}

/// Seconds as one word ("3d04h", "2h05m", "4m10s", "12s"), so that the status table
/// stays split by whitespace.
fn compact_duration(secs: f64) -> String {
    let Some((d, h, m, sec)) = super::common::duration_parts(secs) else {
        return "?".into();
    };
    if d > 0 {
        format!("{d}d{h:02}h")
    } else if h > 0 {
        format!("{h}h{m:02}m")
    } else if m > 0 {
        format!("{m}m{sec:02}s")
    } else {
        format!("{sec}s")
    }
}

/// A robot's ancestry, the robot first; empty when there is no such robot.
pub async fn lineage_lines(store: &Store, robot: i64) -> Result<Vec<String>, StoreError> {
    let steps = store.lineage(robot).await?;
    let mut out = Vec::new();
    if !steps.is_empty() {
        out.push(format!(
            "{:>16}  {:>4} {:>5} {:>5}  {:<29} {:>9} {:>9}  inherited (improved)",
            "robot", "run", "gen", "slot", "body", "fitness", "before"
        ));
    }
    for s in steps {
        out.push(format!(
            "{:>16}  {:>4} {:>5} {:>5}  {:<29} {:>9.3} {:>9}  {} ({})",
            s.robot_id,
            s.run_id,
            s.generation,
            s.slot,
            s.body,
            s.fitness,
            s.before_fitness
                .map(|f| format!("{f:.3}"))
                .unwrap_or_else(|| "-".into()),
            s.inherited_trials,
            s.inherited_improved
        ));
    }
    Ok(out)
}

/// Per-generation statistics as CSV.
pub async fn export_csv(store: &Store) -> Result<String, StoreError> {
    let stats = store.generation_stats(None).await?;
    let mut out = Vec::new();
    lamarck::store::write_generation_stats_csv(&mut out, &stats)
        .expect("writing to memory cannot fail");
    Ok(String::from_utf8(out).expect("the CSV is UTF-8"))
}

#[cfg(test)]
mod tests {
    use super::compact_duration;

    #[test]
    fn durations_in_the_status_table_are_one_word() {
        assert_eq!(compact_duration(12.4), "12s");
        assert_eq!(compact_duration(250.0), "4m10s");
        assert_eq!(compact_duration(7500.0), "2h05m");
        assert_eq!(
            compact_duration(3.0 * 86_400.0 + 4.0 * 3600.0 + 59.0),
            "3d04h"
        );
        assert_eq!(compact_duration(f64::NAN), "?");
    }
}
