//! A canonical text dump of a database's content, for comparing two databases (determinism
//! and resume tests).
//!
//! Rows are keyed by what they mean, not by their row ids: a run by (scenario hash,
//! condition, repetition), a robot by (run, generation, slot), a trial by (robot, index).
//! Row ids depend on the order robots finished and were committed, which varies with thread
//! scheduling and with resuming, while the content must not; so ids are replaced by these
//! keys everywhere (parents and inherited-trial sources included), and `created_at` is left
//! out. Floats are printed exactly (`{:?}` round-trips), genomes as hex of their BLOB.
//! The dump holds the whole database in memory: it is meant for tests and small databases.

use super::Store;
use super::StoreError;
use sqlx::Row;
use std::collections::HashMap;
use std::fmt::Write;

impl Store {
    /// The canonical dump described in the module docs: equal content gives equal text.
    pub async fn dump(&self) -> Result<String, StoreError> {
        let mut tx = self
            .pool
            .begin()
            .await
            .map_err(|e| self.err("dumping", e))?;
        let mut out = String::new();

        let versions = sqlx::query("SELECT version FROM _sqlx_migrations ORDER BY version")
            .fetch_all(&mut *tx)
            .await
            .map_err(|e| self.err("dumping schema versions", e))?;
        let versions: Vec<String> = versions
            .iter()
            .map(|r| r.get::<i64, _>(0).to_string())
            .collect();
        writeln!(out, "schema migrations {}", versions.join(",")).ok();

        let runs = sqlx::query(
            "SELECT id, scenario_name, scenario_hash, scenario_text, condition, condition_json, \
             repetition, seed, status, generations FROM runs \
             ORDER BY scenario_hash, condition, repetition",
        )
        .fetch_all(&mut *tx)
        .await
        .map_err(|e| self.err("dumping runs", e))?;
        let mut run_key: HashMap<i64, usize> = HashMap::new();
        for (k, r) in runs.iter().enumerate() {
            run_key.insert(r.get("id"), k);
            writeln!(
                out,
                "run r{k} scenario_name={:?} scenario_hash={:?} condition={:?} repetition={} \
                 seed={} status={} generations={} condition_json={:?} scenario_text={:?}",
                r.get::<String, _>("scenario_name"),
                r.get::<String, _>("scenario_hash"),
                r.get::<String, _>("condition"),
                r.get::<i64, _>("repetition"),
                r.get::<i64, _>("seed") as u64,
                r.get::<String, _>("status"),
                r.get::<i64, _>("generations"),
                r.get::<String, _>("condition_json"),
                r.get::<String, _>("scenario_text"),
            )
            .ok();
        }
        let run_of = |id: i64| run_key.get(&id).copied().unwrap_or(usize::MAX);

        let gens = sqlx::query(
            "SELECT run_id, generation, environment_json, goal, sensor, mean_fitness, \
             best_fitness, mean_before_fitness FROM generations",
        )
        .fetch_all(&mut *tx)
        .await
        .map_err(|e| self.err("dumping generations", e))?;
        let mut lines: Vec<((usize, i64), String)> = gens
            .iter()
            .map(|r| {
                let key = (run_of(r.get("run_id")), r.get::<i64, _>("generation"));
                let line = format!(
                    "generation r{}/g{} goal={} sensor={} mean={:?} best={:?} mean_before={:?} \
                     environment={:?}",
                    key.0,
                    key.1,
                    r.get::<String, _>("goal"),
                    r.get::<bool, _>("sensor"),
                    r.get::<Option<f64>, _>("mean_fitness"),
                    r.get::<Option<f64>, _>("best_fitness"),
                    r.get::<Option<f64>, _>("mean_before_fitness"),
                    r.get::<String, _>("environment_json"),
                );
                (key, line)
            })
            .collect();
        lines.sort();
        for (_, l) in lines {
            out.push_str(&l);
            out.push('\n');
        }

        let robots = sqlx::query(
            "SELECT id, run_id, generation, slot, parent_id, body, genome, fitness, \
             before_fitness, seed FROM robots",
        )
        .fetch_all(&mut *tx)
        .await
        .map_err(|e| self.err("dumping robots", e))?;
        let robot_key: HashMap<i64, RobotKey> = robots
            .iter()
            .map(|r| {
                (
                    r.get::<i64, _>("id"),
                    (
                        run_of(r.get("run_id")),
                        r.get::<i64, _>("generation"),
                        r.get::<i64, _>("slot"),
                    ),
                )
            })
            .collect();
        let label = |id: i64| match robot_key.get(&id) {
            Some((run, g, s)) => format!("r{run}/g{g}/s{s}"),
            None => format!("<missing robot {id}>"),
        };
        let mut lines: Vec<(RobotKey, String)> = robots
            .iter()
            .map(|r| {
                let id: i64 = r.get("id");
                let line = format!(
                    "robot {} parent={} body={} fitness={:?} before={:?} seed={} genome={}",
                    label(id),
                    r.get::<Option<i64>, _>("parent_id")
                        .map(label)
                        .unwrap_or_else(|| "-".into()),
                    r.get::<String, _>("body"),
                    r.get::<f64, _>("fitness"),
                    r.get::<Option<f64>, _>("before_fitness"),
                    r.get::<i64, _>("seed") as u64,
                    r.get::<Option<Vec<u8>>, _>("genome")
                        .map(|b| hex(&b))
                        .unwrap_or_else(|| "-".into()),
                );
                (robot_key[&id], line)
            })
            .collect();
        lines.sort();
        for (_, l) in lines {
            out.push_str(&l);
            out.push('\n');
        }

        let trials = sqlx::query(
            "SELECT id, robot_id, idx, kind, source_trial_id, genome, fitness FROM trials",
        )
        .fetch_all(&mut *tx)
        .await
        .map_err(|e| self.err("dumping trials", e))?;
        tx.rollback().await.map_err(|e| self.err("dumping", e))?;
        let trial_key: HashMap<i64, (RobotKey, i64)> = trials
            .iter()
            .map(|r| {
                let robot = robot_key
                    .get(&r.get::<i64, _>("robot_id"))
                    .copied()
                    .unwrap_or((usize::MAX, -1, -1));
                (r.get::<i64, _>("id"), (robot, r.get::<i64, _>("idx")))
            })
            .collect();
        let trial_label = |id: i64| match trial_key.get(&id) {
            Some(((run, g, s), i)) => format!("r{run}/g{g}/s{s}#{i}"),
            None => format!("<missing trial {id}>"),
        };
        let mut lines: Vec<((RobotKey, i64), String)> = trials
            .iter()
            .map(|r| {
                let id: i64 = r.get("id");
                let line = format!(
                    "trial {} kind={} source={} fitness={:?} genome={}",
                    trial_label(id),
                    r.get::<String, _>("kind"),
                    r.get::<Option<i64>, _>("source_trial_id")
                        .map(trial_label)
                        .unwrap_or_else(|| "-".into()),
                    r.get::<f64, _>("fitness"),
                    hex(&r.get::<Vec<u8>, _>("genome")),
                );
                (trial_key[&id], line)
            })
            .collect();
        lines.sort();
        for (_, l) in lines {
            out.push_str(&l);
            out.push('\n');
        }
        Ok(out)
    }
}

/// A robot by meaning: (run's place in the dump, generation, slot).
type RobotKey = (usize, i64, i64);

fn hex(bytes: &[u8]) -> String {
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        write!(s, "{b:02x}").ok();
    }
    s
}

#[cfg(test)]
mod tests {
    #[test]
    fn hex_is_lowercase_and_two_digits_per_byte() {
        assert_eq!(super::hex(&[0x00, 0x0f, 0xab]), "000fab");
        assert_eq!(
            super::hex(&crate::store::genome::encode(&[1.0])),
            "000000000000f03f"
        );
    }
}
