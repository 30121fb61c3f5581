//! `lamarck replay`: re-simulates one stored trial and renders it.
//!
//! No physics state is stored, so the trial is rebuilt from its rows: the body from
//! `robots.body`, the terrain and goal from the generation row (`environment_json`, `goal`),
//! the sensor and episode settings from the run's stored scenario and condition, the genome
//! from the trial. The simulation is deterministic, so the replay must reproduce the stored
//! fitness bit for bit; a difference is an error ([`ReportError::Mismatch`]), not a warning.
//!
//! - A BO trial (kind `initial`, `inherited`, `suggested`) is one plain episode of its genome.
//! - An RL trial is one DDPG *learning* episode: the actor changes during it. The learner is
//!   deterministic from the robot's stored seed (`robots.seed`), so the replay re-runs the
//!   robot's lifetime up to that episode (restoring the learner, which checks every earlier
//!   episode's genome and fitness bit for bit), then runs the episode itself with learning,
//!   exactly as during evolution, while recording it. Episode N therefore costs N learning
//!   episodes first. The last RL trial is a plain episode of the best genome (no learning).
//!
//! Which trials stand alone, and how a learning episode runs, is the learners' knowledge: the
//! replay asks [`driver::rerun`], which evaluates the trial with the learner's own
//! `evaluate` and only adds the recorder as its observer, so the replay cannot drift from how
//! the learner ran it; the fitness check confirms it.

use super::render::{Recorder, Scene, write_gif, write_png_frames, write_svg};
use super::{ReportError, open_all};
use crate::evolve::robot::before_learning_trial;
use crate::ids::split_robot_id;
use crate::learn::{Lifetime, Trial, TrialKind, best_of, driver};
use crate::scenario::{Condition, LearnerKind, Scenario};
use crate::store::{GenerationRow, Run, RunRow, StoredRobot, TrialRow};
use crate::world::World;
use std::path::{Path, PathBuf};

/// Which trial of the robot to replay.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrialChoice {
    /// Trial with this index.
    Index(u32),
    /// The robot's best trial (the earliest among equals): the one its fitness is.
    Best,
    /// The trial its before-learning fitness is: the best inherited trial, else trial 0.
    BeforeLearning,
}

/// What to write.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReplayOutput {
    /// A looping GIF.
    Gif(PathBuf),
    /// An animated SVG (SMIL).
    Svg(PathBuf),
    /// One PNG per frame in this folder.
    Frames(PathBuf),
}

impl ReplayOutput {
    /// The output for `--out FILE`, by its extension (`.gif` or `.svg`).
    pub fn from_path(path: &Path) -> Result<ReplayOutput, ReportError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("gif") => Ok(ReplayOutput::Gif(path.to_path_buf())),
            Some("svg") => Ok(ReplayOutput::Svg(path.to_path_buf())),
            _ => Err(ReportError::Usage(format!(
                "--out {}: the file must end in .gif or .svg (or use --frames DIR for PNG frames)",
                path.display()
            ))),
        }
    }
}

/// Options of `lamarck replay`.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayConfig {
    /// The database.
    pub db: PathBuf,
    /// `robots.id`.
    pub robot: i64,
    /// Which trial.
    pub trial: TrialChoice,
    /// What to write.
    pub output: ReplayOutput,
    /// One frame every this many simulation steps (`None`: the control interval, 5 by
    /// default, i.e. 20 frames per simulated second).
    pub every: Option<usize>,
    /// Image size, pixels.
    pub size: (u32, u32),
}

/// What `replay` did.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplaySummary {
    /// Condition name.
    pub condition: String,
    /// The robot.
    pub robot: i64,
    /// The trial's index.
    pub trial: u32,
    /// The trial's kind.
    pub kind: TrialKind,
    /// Fitness in the database.
    pub stored_fitness: f64,
    /// Fitness of the re-simulation (equal to the stored one, or `replay` fails).
    pub replayed_fitness: f64,
    /// Frames rendered.
    pub frames: usize,
    /// Frame interval, simulation steps.
    pub every: usize,
    /// How the trial was re-simulated.
    pub method: String,
    /// Files written.
    pub files: Vec<PathBuf>,
}

impl std::fmt::Display for ReplaySummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} robot {} trial {} ({})",
            self.condition,
            self.robot,
            self.trial,
            self.kind.as_str()
        )?;
        writeln!(f, "re-simulated: {}", self.method)?;
        writeln!(
            f,
            "stored fitness {:?}, replayed fitness {:?}: identical",
            self.stored_fitness, self.replayed_fitness
        )?;
        writeln!(
            f,
            "{} frames, one every {} simulation steps",
            self.frames, self.every
        )?;
        match self.files.as_slice() {
            [one] => writeln!(f, "wrote {}", one.display())?,
            [first, .., last] => writeln!(
                f,
                "wrote {} files: {} ... {}",
                self.files.len(),
                first.display(),
                last.display()
            )?,
            [] => {}
        }
        Ok(())
    }
}

/// A stored trial with everything needed to re-simulate it.
#[derive(Clone, Debug)]
pub struct StoredTrial {
    /// The run.
    pub run: RunRow,
    /// Its scenario, parsed from `runs.scenario_text`.
    pub scenario: Scenario,
    /// Its condition, from `runs.condition_json`.
    pub condition: Condition,
    /// The generation row (terrain, goal, sensor).
    pub generation: GenerationRow,
    /// The robot with all its trials.
    pub robot: StoredRobot,
    /// Index into `robot.trials` of the chosen trial.
    pub index: usize,
    /// Body, terrain and episode settings.
    pub life: Lifetime,
    /// The world version the database's runs were simulated in.
    pub world: u32,
}

impl StoredTrial {
    /// The chosen trial.
    pub fn trial(&self) -> &crate::store::TrialRow {
        &self.robot.trials[self.index]
    }
}

/// Reads a robot's trial and rebuilds its lifetime from the store.
pub async fn load_trial(
    db: &Path,
    robot_id: i64,
    choice: TrialChoice,
) -> Result<StoredTrial, ReportError> {
    let store = open_all(&[db.to_path_buf()]).await?.remove(0);
    let missing = |why: String| {
        ReportError::Usage(format!(
            "{}: there is no robot with id {robot_id} ({why}); `lamarck lineage` and \
             `lamarck export` show robot ids",
            db.display()
        ))
    };
    let (run_id, g, slot) = split_robot_id(robot_id)
        .ok_or_else(|| missing(format!("a robot id is {}", crate::ids::robot_id_layout())))?;
    let run = store
        .decoded_run(run_id)
        .await?
        .ok_or_else(|| missing(format!("the database has no run {run_id}")))?;
    let generation = store
        .generation(run_id, g)
        .await?
        .ok_or_else(|| missing(format!("run {run_id} has no generation {g}")))?;
    let robot = store
        .robots(run_id, g)
        .await?
        .into_iter()
        .find(|r| r.robot.id == robot_id)
        .ok_or_else(|| {
            missing(format!(
                "slot {slot} of generation {g} of run {run_id} is not stored"
            ))
        })?;
    let world = store.world_version().await?;
    stored_trial(&store, db, run, generation, robot, choice, world)
}

/// The chosen trial of a robot already read from `store` with its run and generation: the
/// part of [`load_trial`] that `lamarck audit` repeats for every robot of a generation
/// without reading the generation again for each.
pub fn stored_trial(
    store: &crate::store::Store,
    db: &Path,
    run: Run,
    generation: GenerationRow,
    robot: StoredRobot,
    choice: TrialChoice,
    world: u32,
) -> Result<StoredTrial, ReportError> {
    let (run_id, g, robot_id) = (run.row.id, generation.generation, robot.robot.id);
    let body = store.body(&robot.robot)?;
    let terrain = store.terrain(&generation)?;
    let Run {
        row: run,
        scenario,
        condition,
    } = run;
    let spec = scenario.episode_spec(&condition, generation.goal);
    if spec.sensor != generation.sensor {
        return Err(ReportError::Data(format!(
            "{}: generation {g} of run {run_id} says sensor = {}, but its condition {} says {}",
            db.display(),
            generation.sensor,
            condition.name(),
            spec.sensor
        )));
    }
    let chosen = |t: Option<&Trial>| {
        t.map(|t| t.index)
            .ok_or_else(|| ReportError::Data(format!("robot {robot_id} has no trials")))
    };
    let index = match choice {
        TrialChoice::Index(n) => robot
            .trials
            .iter()
            .position(|t| t.trial.idx == n)
            .ok_or_else(|| {
                ReportError::Usage(format!(
                    "robot {robot_id} has trials 0 to {}, not {n}",
                    robot.trials.len().saturating_sub(1)
                ))
            })?,
        TrialChoice::Best => chosen(best_of(&as_trials(&robot)))?,
        TrialChoice::BeforeLearning => chosen(before_learning_trial(&as_trials(&robot)))?,
    };
    Ok(StoredTrial {
        run,
        scenario,
        condition,
        generation,
        robot,
        index,
        life: Lifetime {
            body,
            terrain,
            spec,
        },
        world,
    })
}

fn as_trials(robot: &StoredRobot) -> Vec<Trial> {
    robot.trials.iter().map(TrialRow::to_trial).collect()
}

/// Re-simulates the trial, calling `observer` after building and after every step. Returns
/// the fitness and a description of how it was re-simulated.
pub fn resimulate(
    t: &StoredTrial,
    observer: &mut dyn FnMut(&World),
) -> Result<(f64, String), ReportError> {
    let trial = t.trial();
    let idx = trial.trial.idx;
    let spec = t.scenario.learner_for(&t.condition);
    let rerun = driver::rerun(
        &spec,
        &t.life,
        t.robot.robot.robot.seed,
        &as_trials(&t.robot),
        t.index,
        Some(observer),
    )
    .map_err(|e| {
        ReportError::Data(format!(
            "replaying trial {idx} of robot {}: {e}",
            trial.robot_id
        ))
    })?;
    let method = match (t.condition.learner, rerun.learning) {
        (LearnerKind::Bo, _) => "one episode of the trial's genome".to_string(),
        (LearnerKind::Rl, false) => {
            "the final RL episode: the best start-of-episode genome, without learning".into()
        }
        (LearnerKind::Rl, true) => format!(
            "RL learning episode {idx}: the lifetime re-run from the robot's seed \
             ({idx} earlier episodes, each checked), then this episode with learning"
        ),
    };
    Ok((rerun.fitness, method))
}

/// A re-simulated trial whose fitness matched the stored one bit for bit.
#[derive(Clone, Debug)]
pub struct Recorded {
    /// The frames with everything drawn around them.
    pub scene: Scene,
    /// The re-simulated fitness (bit-identical to the stored one).
    pub fitness: f64,
    /// How the trial was re-simulated.
    pub method: String,
}

/// Re-simulates the trial with a frame every `every` steps and checks that it reproduces
/// the stored fitness exactly ([`ReportError::Mismatch`] if not): the shared core of
/// `lamarck replay` and `lamarck serve`'s replays, so both apply the same check.
pub fn record(t: &StoredTrial, every: usize, size: (u32, u32)) -> Result<Recorded, ReportError> {
    let trial = t.trial();
    let what = || {
        format!(
            "robot {} trial {} ({})",
            trial.robot_id,
            trial.trial.idx,
            trial.trial.kind.as_str()
        )
    };
    if t.world != crate::world::WORLD_VERSION {
        return Err(ReportError::OtherWorld {
            what: what(),
            stored: t.world,
            current: crate::world::WORLD_VERSION,
        });
    }
    let mut rec = Recorder::new(every, t.life.spec.steps);
    let (fitness, method) = resimulate(t, &mut |w| rec.observe(w))?;
    let stored = trial.trial.fitness;
    if fitness.to_bits() != stored.to_bits() {
        return Err(ReportError::Mismatch {
            what: what(),
            stored,
            replayed: fitness,
        });
    }
    let scene = Scene {
        title: format!(
            "{} · robot {} (run {}, generation {}) · trial {} ({})",
            t.condition.name(),
            trial.robot_id,
            t.run.id,
            t.generation.generation,
            trial.trial.idx,
            trial.trial.kind.as_str()
        ),
        terrain: t.life.terrain.clone(),
        goal: t.life.spec.goal,
        steps: t.life.spec.steps,
        frames: rec.frames,
        size,
    };
    Ok(Recorded {
        scene,
        fitness,
        method,
    })
}

/// `lamarck replay`: re-simulates the trial, checks its fitness and renders it.
pub async fn replay(cfg: &ReplayConfig) -> Result<ReplaySummary, ReportError> {
    if cfg.every == Some(0) {
        return Err(ReportError::Usage(
            "--every must be at least 1 simulation step".into(),
        ));
    }
    if cfg.size.0 < 320 || cfg.size.1 < 180 || cfg.size.0 > 4096 || cfg.size.1 > 4096 {
        return Err(ReportError::Usage(format!(
            "image size {}x{} must be between 320x180 and 4096x4096",
            cfg.size.0, cfg.size.1
        )));
    }
    if let ReplayOutput::Frames(d) = &cfg.output {
        super::check_out_dir(d)?;
    }
    let t = load_trial(&cfg.db, cfg.robot, cfg.trial).await?;
    let every = cfg.every.unwrap_or(t.life.spec.control_every);
    if every > t.life.spec.steps {
        // It would draw the first and the last frame only, which no one asks for on purpose.
        return Err(ReportError::Usage(format!(
            "--every {every} is more than the episode's {} simulation steps; give 1 to {} \
             (the episode's control interval, the default, is {})",
            t.life.spec.steps, t.life.spec.steps, t.life.spec.control_every
        )));
    }
    let Recorded {
        scene,
        fitness,
        method,
    } = record(&t, every, cfg.size)?;
    let trial = t.trial();
    let stored = trial.trial.fitness;
    let files = match &cfg.output {
        ReplayOutput::Gif(p) => {
            write_gif(&scene, p)?;
            vec![p.clone()]
        }
        ReplayOutput::Svg(p) => {
            write_svg(&scene, p)?;
            vec![p.clone()]
        }
        ReplayOutput::Frames(d) => write_png_frames(&scene, d)?,
    };
    Ok(ReplaySummary {
        condition: t.condition.name(),
        robot: cfg.robot,
        trial: trial.trial.idx,
        kind: trial.trial.kind,
        stored_fitness: stored,
        replayed_fitness: fitness,
        frames: scene.frames.len(),
        every,
        method,
        files,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exit::ExitClass;

    #[test]
    fn outputs_are_chosen_by_extension() {
        assert_eq!(
            ReplayOutput::from_path(Path::new("a/r.GIF")).unwrap(),
            ReplayOutput::Gif("a/r.GIF".into())
        );
        assert!(matches!(
            ReplayOutput::from_path(Path::new("r.svg")).unwrap(),
            ReplayOutput::Svg(_)
        ));
        let e = ReplayOutput::from_path(Path::new("r.mp4")).unwrap_err();
        assert!(
            e.is_usage() && e.to_string().contains(".gif or .svg"),
            "{e}"
        );
    }
}
