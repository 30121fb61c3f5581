//! The text tables of `status`, `lineage` and `export`, and of the summary after a run: the
//! presentation of the store's read model, kept beside the commands that print it.

use lamarck::store::{Store, StoreError};

/// One line per run: condition, repetition, status, generations, best fitness.
pub async fn status_lines(store: &Store) -> Result<Vec<String>, StoreError> {
    let rows = store.status().await?;
    // The world version is per file (store::model); a column rather than a line of its own, so
    // that the table stays one header and one line per run for scripts that read it.
    let world = store.world_version().await?;
    let mut out = vec![format!(
        "{:>4}  {:<34} {:>4}  {:<11} {:>11}  {:>8}  {:>10}  {:>5}",
        "run", "condition", "rep", "status", "generations", "robots", "best", "world"
    )];
    for r in rows {
        out.push(format!(
            "{:>4}  {:<34} {:>4}  {:<11} {:>5}/{:<5}  {:>8}  {:>10}  {:>5}",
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
            world
        ));
    }
    Ok(out)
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
