//! The evolution engine's view of the lineage store: it turns robots, trials and environments
//! into store rows and back, and decides what a database may continue.
//!
//! Run ids are task index + 1, and the store derives robot and trial ids from them
//! ([`crate::ids`]). The same scenario and seed therefore give the same database, row for
//! row, whatever the thread count, the interleaving of concurrent runs or the number of
//! interruptions; and databases of different tasks merge without clashes.

use super::environment::Environment;
use super::error::EvolveError;
use super::inheritance::Heritage;
use super::member::Member;
use super::robot::{RobotOrder, RobotReport};

use crate::ids::{robot_id, trial_id};
use crate::scenario::{Scenario, Task, stable_hash};
use crate::store::{
    GenerationRow, GenerationStats, GenerationTiming, NewRobot, NewRun, NewTrial, Run, RunState,
    Store, StoreHandle, StoredRobot, TrialRow,
};
use std::path::Path;

/// The canonical text of a scenario (what is stored and hashed): the parsed scenario written
/// back as TOML, so comments and layout do not change a scenario's identity but every value,
/// including defaults, does.
pub fn canonical_text(s: &Scenario) -> String {
    toml::to_string(s).expect("a scenario always serialises")
}

/// The identity of a scenario.
pub fn scenario_hash(s: &Scenario) -> String {
    format!("{:016x}", stable_hash(&canonical_text(s)))
}

/// Whether a stored run is of scenario `s`: the same hash, or the same scenario once both are
/// brought to this version's canonical form, so a database written before a new field (with
/// its default) was added still matches the same scenario file.
fn same_scenario(stored: &Run, s: &Scenario) -> bool {
    stored.row.run.scenario_hash == scenario_hash(s)
        || canonical_text(&stored.scenario) == canonical_text(s)
}

/// Reading and writing the lineage of runs.
#[derive(Clone)]
pub struct Lineage {
    store: Store,
    writer: Option<StoreHandle>,
}

impl Lineage {
    /// Opens (creating if missing) a database for running: a new one is marked with this
    /// build's world version, an existing one must have it.
    pub async fn open(path: &Path) -> Result<Lineage, EvolveError> {
        let store = Store::open(path).await?;
        let current = crate::world::WORLD_VERSION;
        if store.runs().await?.is_empty() {
            store.set_world_version(current).await?;
        } else {
            let stored = store.world_version().await?;
            if stored != current {
                store.close().await;
                return Err(EvolveError::OtherWorld {
                    path: path.to_path_buf(),
                    stored,
                    current,
                });
            }
        }
        let writer = Some(crate::store::LineageStore::spawn(store.clone()));
        Ok(Lineage { store, writer })
    }

    /// Opens an existing database for queries; never creates or writes it.
    pub async fn open_read_only(path: &Path) -> Result<Lineage, EvolveError> {
        Ok(Lineage {
            store: Store::open_read_only(path).await?,
            writer: None,
        })
    }

    fn writer(&self) -> &StoreHandle {
        self.writer
            .as_ref()
            .expect("a read-only lineage never writes")
    }

    /// The store underneath, for queries.
    pub fn store(&self) -> &Store {
        &self.store
    }

    /// Refuses a database that holds runs of another scenario.
    pub async fn check_scenario(&self, s: &Scenario) -> Result<(), EvolveError> {
        let hash = scenario_hash(s);
        if let Some(other) = self
            .store
            .decoded_runs()
            .await?
            .into_iter()
            .find(|r| !same_scenario(r, s))
        {
            return Err(EvolveError::Mismatch(format!(
                "database {} holds runs of another scenario ('{}', hash {}; this one is '{}', hash {hash}); \
                 use another --db, or `lamarck resume --db {}` to continue what it holds",
                self.store.path().display(),
                other.row.run.scenario_name,
                other.row.run.scenario_hash,
                s.name,
                self.store.path().display(),
            )));
        }
        Ok(())
    }

    /// The run row of a task: created if missing; `None` when it is finished already.
    pub async fn open_run(&self, s: &Scenario, task: &Task) -> Result<Option<i64>, EvolveError> {
        let id = task.index as i64 + 1;
        if let Some(stored) = self.store.decoded_run(id).await? {
            let row = &stored.row;
            if !same_scenario(&stored, s)
                || row.run.condition != task.condition.name()
                || row.run.repetition as usize != task.repetition
            {
                return Err(EvolveError::Mismatch(format!(
                    "database {}: run {id} is {} repetition {} of another scenario, not {task}",
                    self.store.path().display(),
                    row.run.condition,
                    row.run.repetition
                )));
            }
            if row.status == RunState::Finished {
                return Ok(None);
            }
            self.writer().set_run_status(id, RunState::Running).await?;
            return Ok(Some(id));
        }
        let run = NewRun {
            scenario_name: s.name.clone(),
            scenario_hash: scenario_hash(s),
            scenario_text: canonical_text(s),
            condition: task.condition.name(),
            condition_json: serde_json::to_string(&task.condition).expect("serialisable"),
            repetition: task.repetition as u32,
            seed: task.seed,
            generations: s.evolution.generations as u32,
        };
        self.writer().create_run_with_id(id, run).await?;
        Ok(Some(id))
    }

    /// The scenario of a database and its unfinished tasks, for `lamarck resume`.
    pub async fn unfinished(&self) -> Result<(Scenario, Vec<Task>), EvolveError> {
        let runs = self.store.runs().await?;
        let path = self.store.path().display().to_string();
        let Some(first) = runs.first() else {
            return Err(EvolveError::Mismatch(format!(
                "database {path} holds no runs; start one with `lamarck run SCENARIO --db {path}`"
            )));
        };
        let scenario = self.store.decode_run(first.clone())?.scenario;
        let tasks = scenario.tasks();
        let mut out = Vec::new();
        for r in &runs {
            if r.run.scenario_hash != first.run.scenario_hash {
                return Err(EvolveError::Mismatch(format!(
                    "database {path} mixes scenarios; resume each task's own database instead"
                )));
            }
            if r.status == RunState::Finished {
                continue;
            }
            let task = tasks
                .get((r.id - 1) as usize)
                .filter(|t| t.condition.name() == r.run.condition)
                .ok_or_else(|| {
                    EvolveError::Mismatch(format!(
                        "database {path}: run {} does not match its stored scenario",
                        r.id
                    ))
                })?;
            out.push(task.clone());
        }
        if out.is_empty() {
            return Err(EvolveError::Mismatch(format!(
                "every run in {path} is finished; nothing to resume (see `lamarck status --db {path}`)"
            )));
        }
        Ok((scenario, out))
    }

    /// How many generations of a run are complete, counted from generation 0.
    pub async fn completed_generations(&self, run_id: i64) -> Result<usize, EvolveError> {
        let last = self.store.last_finished_generation(run_id).await?;
        Ok(last.map_or(0, |g| g.generation as usize + 1))
    }

    /// The stored robots of a generation, in slot order.
    pub async fn members(
        &self,
        run_id: i64,
        generation: usize,
        heritage: Heritage,
    ) -> Result<Vec<Member>, EvolveError> {
        let rows = self.store.robots(run_id, generation as u32).await?;
        rows.into_iter()
            .map(|r| self.member_of(r, heritage))
            .collect()
    }

    /// Stores a generation's environment, or checks it against the stored one.
    pub async fn begin_generation(
        &self,
        run_id: i64,
        generation: usize,
        env: &Environment,
        sensor: bool,
    ) -> Result<(), EvolveError> {
        let environment_json = serde_json::to_string(&env.terrain).expect("serialisable");
        if let Some(row) = self.store.generation(run_id, generation as u32).await? {
            if row.environment_json != environment_json || row.goal != env.goal {
                return Err(EvolveError::Mismatch(format!(
                    "database {}: the stored environment of run {run_id} generation {generation} \
                     differs from the one this scenario derives; the database was altered or \
                     written by another version",
                    self.store.path().display()
                )));
            }
            return Ok(());
        }
        self.writer()
            .insert_generation(GenerationRow {
                run_id,
                generation: generation as u32,
                environment_json,
                goal: env.goal,
                sensor,
                stats: None,
            })
            .await?;
        Ok(())
    }

    /// Stores a finished robot with all its trials (one transaction) and returns it as a
    /// member, keeping of its trials only what `heritage` says offspring can inherit.
    pub async fn store_robot(
        &self,
        run_id: i64,
        order: &RobotOrder,
        report: RobotReport,
        parent: Option<&Member>,
        heritage: Heritage,
    ) -> Result<Member, EvolveError> {
        let id = robot_id(run_id, order.generation as u32, order.slot as u32);
        let robot = NewRobot {
            run_id,
            generation: order.generation as u32,
            slot: order.slot as u32,
            parent_id: parent.map(|p| p.id),
            body: order.body.to_string(),
            genome: order.genome.clone(),
            fitness: report.fitness,
            before_fitness: Some(report.before_fitness),
            seed: order.seed,
        };
        let heritable = heritage.keep(&report.trials);
        let trials: Vec<NewTrial> = report
            .trials
            .into_iter()
            .map(|t| NewTrial {
                idx: t.index as u32,
                kind: t.kind,
                source_trial_id: match (t.source, parent) {
                    (Some(s), Some(p)) => Some(trial_id(p.id, s as u32)),
                    _ => None,
                },
                genome: t.genome,
                fitness: t.fitness.unwrap_or(f64::NEG_INFINITY),
            })
            .collect();
        let (stored, _) = self.writer().insert_robot(robot, trials).await?;
        debug_assert_eq!(stored, id);
        Ok(Member {
            id,
            slot: order.slot,
            body: order.body,
            genome: order.genome.clone(),
            fitness: report.fitness,
            before_fitness: report.before_fitness,
            heritable,
        })
    }

    /// Stores a finished generation's statistics, its completion mark, with how long it took
    /// on the wall clock (`elapsed` for `computed` of its robots; `None` when none was
    /// computed here), which no result depends on.
    pub async fn finish_generation(
        &self,
        run_id: i64,
        generation: usize,
        members: &[Member],
        timing: Option<(std::time::Duration, usize)>,
    ) -> Result<(), EvolveError> {
        let n = members.len() as f64;
        let stats = GenerationStats {
            mean: members.iter().map(|m| m.fitness).sum::<f64>() / n,
            best: members
                .iter()
                .map(|m| m.fitness)
                .fold(f64::NEG_INFINITY, f64::max),
            mean_before: Some(members.iter().map(|m| m.before_fitness).sum::<f64>() / n),
        };
        let timing = timing.map(|(elapsed, computed)| GenerationTiming {
            seconds: elapsed.as_secs_f64(),
            robots: computed as u32,
            population: members.len() as u32,
        });
        self.writer()
            .finish_generation(run_id, generation as u32, stats, timing)
            .await?;
        Ok(())
    }

    /// Sets a run's status.
    pub async fn set_status(&self, run_id: i64, status: RunState) -> Result<(), EvolveError> {
        self.writer().set_run_status(run_id, status).await?;
        Ok(())
    }

    /// Returns once everything sent to the writer is committed.
    pub async fn flush(&self) -> Result<(), EvolveError> {
        if let Some(w) = &self.writer {
            w.flush().await?;
        }
        Ok(())
    }

    /// Commits everything queued, stops the writer and closes the database, folding the
    /// write-ahead log into the main file so the database is one self-contained file.
    pub async fn close(&self) {
        if let Some(w) = &self.writer {
            let _ = w.shutdown().await;
        }
        self.store.close().await;
    }

    fn member_of(&self, s: StoredRobot, heritage: Heritage) -> Result<Member, EvolveError> {
        let r = &s.robot.robot;
        Ok(Member {
            id: s.robot.id,
            slot: r.slot as usize,
            body: self.store.body(&s.robot)?,
            genome: r.genome.clone(),
            fitness: r.fitness,
            before_fitness: r.before_fitness.unwrap_or(f64::NAN),
            heritable: heritage.keep(&s.trials.iter().map(TrialRow::to_trial).collect::<Vec<_>>()),
        })
    }
}
