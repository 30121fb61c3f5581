//! The text tables of `status`, `lineage` and `export`, and of the summary after a run: the
//! presentation of the store's read model, kept beside the commands that print it.

use lamarck::store::{RunState, Store, StoreError};

/// One line per run: condition, repetition, status, generations, best fitness, and for a
/// run in progress its pace (wall time per generation over its last timed generations) and
/// the time it has left at that pace.
pub async fn status_lines(store: &Store) -> Result<Vec<String>, StoreError> {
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
    for r in rows {
        let pace = paces
            .get(&r.run_id)
            .filter(|_| r.status == RunState::Running);
        out.push(format!(
            "{:>4}  {:<34} {:>4}  {:<11} {:>5}/{:<5}  {:>8}  {:>10}  {:>8}  {:>8}  {:>5}",
            r.run_id,
            r.condition,
            r.repetition,
            r.status.as_str(),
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
    Ok(out)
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
