//! `lamarck audit`: does any robot's fitness come from a simulation that diverged?
//!
//! A numerical blow-up can be scored as a gait (docs/WORLD.md, "Rare blow-ups"). World
//! version 3 ends a diverging episode and scores the state before it, but a database of world
//! version 2 scored the explosion, and even in world 3 the steps before the stop may have been
//! violent. The audit re-simulates the best trial (with `before`: the before-learning trial, the
//! best inherited one or trial 0) of every robot of each finished run's last `last` generations
//! (the robots `lamarck compare --last` averages), watching every state: a
//! trial *diverged* when a corner passes [`DIVERGED_SPEED`], and the fastest corner of every
//! trial is kept, so near misses show too. It then recomputes compare's per-run statistic from
//! the robots, once with all of them (which must equal compare's, a check of the audit itself)
//! and once without the diverged ones, and compares the conditions again.
//!
//! Cost: a BO robot is one episode; an RL robot whose best trial is a learning episode is its
//! lifetime re-run up to that episode (as `lamarck replay`), so RL audits cost about what the
//! audited generations cost to run.
//!
//! A world-2 database was audited by the world-3 build: those two worlds are bit-identical
//! until an episode diverges, so every trial that did not diverge had to reproduce its stored
//! fitness exactly (else [`ReportError::Mismatch`]). World version 4 replaced ground friction
//! (issue 23), so no earlier world's trial is reproduced any more: databases of versions 2 and
//! 3 are refused with [`ReportError::OtherWorld`], as every other version is; audit them with
//! a build of their world (world 3: commit e4738ac).

use super::compare::{ConditionRuns, compare, table};
use super::replay::{StoredTrial, TrialChoice, resimulate, stored_trial};
use super::study::curves_of;
use super::{ReportError, open_all};
use crate::evolve::pool::ComputePool;
use crate::world::{DIVERGED_SPEED, WORLD_VERSION, World};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The oldest world version whose non-diverging episodes this build reproduces bit for bit
/// (world 4 changed friction, so only its own).
const SAME_UNTIL_DIVERGED_SINCE: u32 = 4;

/// Options of `lamarck audit`.
#[derive(Clone, Debug, PartialEq)]
pub struct AuditConfig {
    /// The databases.
    pub dbs: Vec<PathBuf>,
    /// How many final generations of each finished run are audited (as `compare --last`).
    pub last: usize,
    /// Compute threads.
    pub threads: usize,
    /// Audit the trial each robot's before-learning fitness is (and compare that) instead of
    /// its best trial (as `compare --before`).
    pub before: bool,
}

/// One robot's audited trial (its best, or with `before` its before-learning one), re-simulated.
#[derive(Clone, Debug, PartialEq)]
pub struct AuditedTrial {
    /// The condition.
    pub condition: String,
    /// The run's id in its database, and its repetition.
    pub run: (i64, u32),
    /// The generation.
    pub generation: u32,
    /// `robots.id`.
    pub robot: i64,
    /// The trial's index.
    pub trial: u32,
    /// Its stored fitness (the robot's fitness, or its before-learning fitness).
    pub stored: f64,
    /// The re-simulated fitness (equal to `stored` unless a world-2 trial diverged).
    pub replayed: f64,
    /// Simulation steps run, a diverging one included (fewer than `planned` when it diverged).
    pub steps: usize,
    /// The episode's steps.
    pub planned: usize,
    /// The fastest corner of the valid states, m/s (a diverged state is not observed).
    pub peak_speed: f32,
    /// Whether the simulation diverged.
    pub diverged: bool,
}

/// What the audit found.
#[derive(Clone, Debug, PartialEq)]
pub struct AuditReport {
    /// Every audited trial, by database, run, generation and slot.
    pub trials: Vec<AuditedTrial>,
    /// Compare's per-run statistic recomputed from all the audited robots.
    pub all: Vec<ConditionRuns>,
    /// The same without the robots whose best trial diverged.
    pub without: Vec<ConditionRuns>,
    /// The world versions of the databases.
    pub worlds: Vec<u32>,
    /// Generations averaged.
    pub last: usize,
    /// Whether the before-learning trials were audited.
    pub before: bool,
}

impl AuditReport {
    /// Which trial of each robot was audited.
    fn which(&self) -> &'static str {
        if self.before {
            "before-learning"
        } else {
            "best"
        }
    }

    /// The trials that diverged.
    pub fn diverged(&self) -> impl Iterator<Item = &AuditedTrial> {
        self.trials.iter().filter(|t| t.diverged)
    }
}

impl std::fmt::Display for AuditReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let runs: usize = self.all.iter().map(|c| c.values.len()).sum();
        let diverged = self.diverged().count();
        writeln!(
            f,
            "audited the {} trial of {} robots: the last {} generations of {runs} finished \
             runs (databases of world version {}, re-simulated by world version {})",
            self.which(),
            self.trials.len(),
            self.last,
            self.worlds
                .iter()
                .map(u32::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            WORLD_VERSION,
        )?;
        writeln!(
            f,
            "diverged (a corner faster than {DIVERGED_SPEED} m/s): {diverged}"
        )?;
        if diverged > 0 {
            writeln!(
                f,
                "{:<36} {:>4} {:>4} {:>11} {:>5} {:>10} {:>10} {:>9}",
                "condition", "rep", "gen", "robot", "trial", "stored", "replayed", "at step"
            )?;
            for t in self.diverged() {
                writeln!(
                    f,
                    "{:<36} {:>4} {:>4} {:>11} {:>5} {:>10.3} {:>10.3} {:>5}/{:<3}",
                    t.condition,
                    t.run.1,
                    t.generation,
                    t.robot,
                    t.trial,
                    t.stored,
                    t.replayed,
                    t.steps,
                    t.planned
                )?;
            }
        }
        writeln!(
            f,
            "fastest corner of the trials that did not diverge, per condition (m/s):"
        )?;
        let mut peaks: BTreeMap<&str, (f32, usize)> = BTreeMap::new();
        for t in self.trials.iter().filter(|t| !t.diverged) {
            let e = peaks.entry(&t.condition).or_insert((0.0, 0));
            e.0 = e.0.max(t.peak_speed);
            e.1 += 1;
        }
        for (c, (peak, n)) in peaks {
            writeln!(f, "  {c:<36} {peak:>6.2} over {n} trials")?;
        }
        writeln!(
            f,
            "\nthe comparison without the robots whose {} trial diverged (per run: the mean \
             {}fitness of the remaining robots of each generation, averaged over the last {}):",
            self.which(),
            if self.before { "before-learning " } else { "" },
            self.last
        )?;
        write!(f, "{}", table(&compare(&self.without)))
    }
}

/// `lamarck audit`.
pub async fn audit(cfg: &AuditConfig) -> Result<AuditReport, ReportError> {
    if cfg.last == 0 {
        return Err(ReportError::Usage("--last must be at least 1".into()));
    }
    let stores = open_all(&cfg.dbs).await?;
    let (curves, _) = curves_of(&stores, &cfg.dbs).await?;
    let mut world_of = Vec::new();
    for (store, db) in stores.iter().zip(&cfg.dbs) {
        let w = store.world_version().await?;
        if !(SAME_UNTIL_DIVERGED_SINCE..=WORLD_VERSION).contains(&w) {
            return Err(ReportError::OtherWorld {
                what: format!("{}'s runs", db.display()),
                stored: w,
                current: WORLD_VERSION,
            });
        }
        world_of.push(w);
    }
    let mut worlds = world_of.clone();
    worlds.sort_unstable();
    worlds.dedup();
    // Every audited trial, in order; `runs` holds each generation's range of them.
    let mut trials: Vec<AuditedTrial> = Vec::new();
    // Per finished run: its condition, environment, and each audited generation's trials.
    let mut runs: Vec<(String, String, Vec<std::ops::Range<usize>>)> = Vec::new();
    for curve in curves
        .iter()
        .filter(|c| c.mean.len() >= c.generations as usize && !c.mean.is_empty())
    {
        let i = cfg.dbs.iter().position(|d| *d == curve.db).ok_or_else(|| {
            ReportError::Data(format!("{} was not asked for", curve.db.display()))
        })?;
        let (store, db, world) = (&stores[i], &cfg.dbs[i], world_of[i]);
        let run = store.decoded_run(curve.run_id).await?.ok_or_else(|| {
            ReportError::Data(format!("{}: run {} vanished", db.display(), curve.run_id))
        })?;
        let n = curve.mean.len() as u32;
        let mut generations = Vec::new();
        for g in n.saturating_sub(cfg.last as u32)..n {
            let row = store.generation(curve.run_id, g).await?.ok_or_else(|| {
                ReportError::Data(format!(
                    "{}: run {} has no generation {g}",
                    db.display(),
                    curve.run_id
                ))
            })?;
            // One generation at a time, so memory holds one generation's trials, not a run's.
            let mut todo = Vec::new();
            for robot in store.robots(curve.run_id, g).await? {
                let t = stored_trial(
                    store,
                    db,
                    run.clone(),
                    row.clone(),
                    robot,
                    if cfg.before {
                        TrialChoice::BeforeLearning
                    } else {
                        TrialChoice::Best
                    },
                    world,
                )?;
                todo.push((t, world == WORLD_VERSION));
            }
            let first = trials.len();
            trials.extend(resimulate_all(todo, cfg.threads).await?);
            generations.push(first..trials.len());
        }
        runs.push((
            curve.condition.name(),
            curve.condition.environment_name(),
            generations,
        ));
    }
    let statistic = |keep: &dyn Fn(&AuditedTrial) -> bool| {
        let mut by: BTreeMap<String, ConditionRuns> = BTreeMap::new();
        for (condition, environment, generations) in &runs {
            let means: Vec<f64> = generations
                .iter()
                .filter_map(|range| {
                    let kept: Vec<f64> = trials[range.clone()]
                        .iter()
                        .filter(|t| keep(t))
                        .map(|t| t.stored)
                        .collect();
                    (!kept.is_empty()).then(|| kept.iter().sum::<f64>() / kept.len() as f64)
                })
                .collect();
            if means.is_empty() {
                continue;
            }
            by.entry(condition.clone())
                .or_insert_with(|| ConditionRuns {
                    condition: condition.clone(),
                    environment: environment.clone(),
                    shortest: generations.len(),
                    values: Vec::new(),
                })
                .values
                .push(means.iter().sum::<f64>() / means.len() as f64);
        }
        by.into_values().collect::<Vec<_>>()
    };
    Ok(AuditReport {
        all: statistic(&|_| true),
        without: statistic(&|t| !t.diverged),
        trials,
        worlds,
        last: cfg.last,
        before: cfg.before,
    })
}

/// Re-simulates every trial on the compute pool and returns them in `todo`'s order. `exact`
/// (the trial's world is this build's) means even a diverged trial must reproduce its stored
/// fitness; otherwise only one that did not diverge must.
async fn resimulate_all(
    todo: Vec<(StoredTrial, bool)>,
    threads: usize,
) -> Result<Vec<AuditedTrial>, ReportError> {
    let jobs = todo
        .into_iter()
        .map(|(t, exact)| move || audit_trial(&t, exact));
    ComputePool::new(threads, Default::default())
        .run_all(jobs)
        .await
        .map_err(|e| ReportError::Data(format!("a re-simulation failed: {e}")))?
        .into_iter()
        .collect()
}

/// Re-simulates one trial, watching every state's fastest corner.
pub fn audit_trial(t: &StoredTrial, exact: bool) -> Result<AuditedTrial, ReportError> {
    let (mut states, mut peak) = (0usize, 0.0f32);
    let (replayed, _) = resimulate(t, &mut |w: &World| {
        states += 1;
        peak = peak.max(w.max_corner_speed());
    })?;
    let trial = t.trial();
    let planned = t.life.spec.steps;
    // The observer sees the built world and every step up to, not including, a diverged one.
    let steps = states.saturating_sub(1);
    let diverged = steps < planned;
    let stored = trial.trial.fitness;
    if (exact || !diverged) && replayed.to_bits() != stored.to_bits() {
        return Err(ReportError::Mismatch {
            what: format!("robot {} trial {}", trial.robot_id, trial.trial.idx),
            stored,
            replayed,
        });
    }
    Ok(AuditedTrial {
        condition: t.condition.name(),
        run: (t.run.id, t.run.run.repetition),
        generation: t.generation.generation,
        robot: trial.robot_id,
        trial: trial.trial.idx,
        stored,
        replayed,
        steps: if diverged { steps + 1 } else { steps },
        planned,
        peak_speed: peak,
        diverged,
    })
}
