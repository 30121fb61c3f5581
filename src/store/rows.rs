//! The plain owned rows that go into and come out of the store (serde-serialisable, like
//! every message between actors).

use crate::episode::Goal;
use crate::learn::TrialKind;
use serde::{Deserialize, Serialize};

/// The state of a run, as stored in `runs.status`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunState {
    /// Created and not yet finished (or killed without a chance to say so).
    Running,
    /// All planned generations are stored.
    Finished,
    /// Stopped on purpose (Ctrl-C); `resume` continues it.
    Interrupted,
}

impl RunState {
    /// The name stored in the database.
    pub fn as_str(self) -> &'static str {
        match self {
            RunState::Running => "running",
            RunState::Finished => "finished",
            RunState::Interrupted => "interrupted",
        }
    }

    /// Parses a stored name.
    pub fn parse(s: &str) -> Option<RunState> {
        Some(match s {
            "running" => RunState::Running,
            "finished" => RunState::Finished,
            "interrupted" => RunState::Interrupted,
            _ => return None,
        })
    }
}

/// What a run is doing now, as every reader shows it (`status`, `serve`, the Python
/// package): its stored [`RunState`] read together with whether a process holds the
/// database's writer lock ([`super::writer_present`]). The stored state alone cannot say it:
/// a writer killed with SIGKILL (or a node that died) leaves its runs stored as `running`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activity {
    /// Stored as running, and a process holds the writer lock.
    Running,
    /// Stored as running, but no process holds the writer lock: the writer is gone without
    /// finishing (killed, crashed, or the file was copied mid-run); `resume` continues it.
    Stopped,
    /// Stopped on purpose (Ctrl-C, SIGTERM); `resume` continues it.
    Interrupted,
    /// All planned generations are stored.
    Finished,
}

impl Activity {
    /// The activity of a run stored as `stored` while a writer is (`writer`) or is not
    /// present. A finished or interrupted run stays so whoever holds the lock (a `resume`
    /// marks what it continues as running when it starts).
    pub fn of(stored: RunState, writer: bool) -> Activity {
        match (stored, writer) {
            (RunState::Running, true) => Activity::Running,
            (RunState::Running, false) => Activity::Stopped,
            (RunState::Interrupted, _) => Activity::Interrupted,
            (RunState::Finished, _) => Activity::Finished,
        }
    }

    /// Its name, as shown and as serialised.
    pub fn as_str(self) -> &'static str {
        match self {
            Activity::Running => "running",
            Activity::Stopped => "stopped",
            Activity::Interrupted => "interrupted",
            Activity::Finished => "finished",
        }
    }

    /// Whether the run is being run now (pages showing it refresh themselves).
    pub fn is_running(self) -> bool {
        self == Activity::Running
    }

    /// What a reader can do about a run that is neither running nor finished, for the
    /// database at `db`: how it stopped and the command that continues it.
    pub fn advice(self, db: &std::path::Path) -> Option<String> {
        let how = match self {
            Activity::Stopped => "its writer is gone without finishing it",
            Activity::Interrupted => "Ctrl-C or SIGTERM stopped it",
            Activity::Running | Activity::Finished => return None,
        };
        Some(format!(
            "{how}: lamarck resume --db {} continues it",
            db.display()
        ))
    }
}

/// A run to create: one condition × repetition of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NewRun {
    /// The scenario's name.
    pub scenario_name: String,
    /// Hex digest of the scenario's canonical text; with `condition` and `repetition` it
    /// identifies the run (unique), so a scenario cannot be started twice in one file.
    pub scenario_hash: String,
    /// The scenario's canonical text, so a database is self-describing.
    pub scenario_text: String,
    /// The condition's name, e.g. `bo-lamarckian-rugged-c10`.
    pub condition: String,
    /// The resolved condition as JSON.
    pub condition_json: String,
    /// 0-based repetition index.
    pub repetition: u32,
    /// The run's root seed (stored as the i64 with the same bits).
    pub seed: u64,
    /// Planned number of generations.
    pub generations: u32,
}

/// A stored run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    /// Row id.
    pub id: i64,
    /// What was created.
    pub run: NewRun,
    /// Current state.
    pub status: RunState,
    /// Creation time (UTC, ISO 8601); never part of determinism comparisons.
    pub created_at: String,
}

/// A generation's population statistics, filled in when the generation finishes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationStats {
    /// Mean fitness of the population.
    pub mean: f64,
    /// Best fitness of the population.
    pub best: f64,
    /// Mean before-learning fitness (`None` when no robot has one).
    pub mean_before: Option<f64>,
}

/// How long one generation of a run took on the wall clock. Not a result: it is stored
/// apart from the results (`generation_timings`), which identity dumps leave out, so that
/// `status` can show a running run's pace without making the results depend on the machine.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationTiming {
    /// Wall seconds from the generation's start (or from the resume) to its end.
    pub seconds: f64,
    /// Robots computed in those seconds (fewer than the population after a resume).
    pub robots: u32,
    /// The generation's population, so a partly timed generation scales to a whole one.
    pub population: u32,
}

/// A run's recent pace, from its stored generation timings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunPace {
    /// Mean wall seconds per whole generation over the last timed generations (at most
    /// [`RunPace::WINDOW`]), each partly timed one scaled by population / robots computed.
    pub seconds_per_generation: f64,
    /// The population of the last timed generation.
    pub population: u32,
    /// How many generations the mean is over.
    pub generations_timed: u32,
}

impl RunPace {
    /// Generations the pace is averaged over: recent enough to follow a run whose robots
    /// speed up or slow down as bodies evolve, long enough to smooth one slow generation.
    pub const WINDOW: usize = 5;

    /// The pace of one run from its timings, latest last; `None` without a usable one.
    pub fn from_timings(timings: &[GenerationTiming]) -> Option<RunPace> {
        let recent: Vec<&GenerationTiming> = timings
            .iter()
            .rev()
            .filter(|t| t.robots > 0 && t.population > 0 && t.seconds.is_finite())
            .take(Self::WINDOW)
            .collect();
        let last = recent.first()?;
        let total: f64 = recent
            .iter()
            .map(|t| t.seconds * f64::from(t.population) / f64::from(t.robots))
            .sum();
        Some(RunPace {
            seconds_per_generation: total / recent.len() as f64,
            population: last.population,
            generations_timed: recent.len() as u32,
        })
    }

    /// Wall seconds until a run with `done` of `planned` generations finished and `robots`
    /// stored in all is finished, at this pace (the unfinished generation counts by the
    /// share of its robots still missing).
    pub fn seconds_left(&self, done: u32, planned: u32, robots: u64) -> f64 {
        let population = u64::from(self.population.max(1));
        let in_current = robots
            .saturating_sub(u64::from(done) * population)
            .min(population);
        let left = f64::from(planned.saturating_sub(done)) - in_current as f64 / population as f64;
        left.max(0.0) * self.seconds_per_generation
    }
}

/// One generation of a run: its environment, and its statistics once finished.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationRow {
    /// The run.
    pub run_id: i64,
    /// 0-based generation index.
    pub generation: u32,
    /// The generation's terrain as JSON (rugged profile steps, or flat).
    pub environment_json: String,
    /// The goal direction of this generation.
    pub goal: Goal,
    /// Whether robots get the direction-sensor input.
    pub sensor: bool,
    /// `None` until `finish_generation`.
    pub stats: Option<GenerationStats>,
}

impl GenerationRow {
    /// Whether the generation's statistics were stored, i.e. every robot of it is stored.
    pub fn is_finished(&self) -> bool {
        self.stats.is_some()
    }
}

/// A robot to store (together with its trials, in one transaction).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NewRobot {
    /// The run.
    pub run_id: i64,
    /// Its generation (the generation row must already exist).
    pub generation: u32,
    /// Its slot in the population, 0-based.
    pub slot: u32,
    /// The parent's row id; `None` exactly in generation 0.
    pub parent_id: Option<i64>,
    /// Body text form, e.g. `00300/01330/11111/01010/01010`.
    pub body: String,
    /// The robot's own genome: the random generation-0 genome or the Darwinian genotype.
    /// `None` for Lamarckian offspring: what they start from is their inherited trials.
    pub genome: Option<Vec<f64>>,
    /// Fitness: the best trial's.
    pub fitness: f64,
    /// Before-learning fitness (SPEC §5).
    pub before_fitness: Option<f64>,
    /// The robot's derived seed, so resume can re-run it (stored as i64 bits).
    pub seed: u64,
}

/// One trial to store with its robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NewTrial {
    /// 0-based index within the lifetime.
    pub idx: u32,
    /// Where the genome came from.
    pub kind: TrialKind,
    /// The row id of the parent's trial this one copies (required for `Inherited`).
    pub source_trial_id: Option<i64>,
    /// The evaluated genome.
    pub genome: Vec<f64>,
    /// Its fitness (NaN is rejected: SQLite would store it as NULL).
    pub fitness: f64,
}

/// A stored robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotRow {
    /// Row id.
    pub id: i64,
    /// What was stored.
    pub robot: NewRobot,
}

/// A stored trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialRow {
    /// Row id.
    pub id: i64,
    /// The robot it belongs to.
    pub robot_id: i64,
    /// What was stored.
    pub trial: NewTrial,
}

impl TrialRow {
    /// The learner's view of the stored trial: its source as the parent's trial index.
    pub fn to_trial(&self) -> crate::learn::Trial {
        crate::learn::Trial {
            index: self.trial.idx as usize,
            kind: self.trial.kind,
            source: self
                .trial
                .source_trial_id
                .map(|id| crate::ids::trial_index(id) as usize),
            genome: self.trial.genome.clone(),
            fitness: Some(self.trial.fitness),
        }
    }
}

/// A robot with its trials in index order: what resume reads back.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StoredRobot {
    /// The robot.
    pub robot: RobotRow,
    /// Its trials, ordered by index.
    pub trials: Vec<TrialRow>,
}

/// One line of `lamarck status`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunStatus {
    /// The run's id.
    pub run_id: i64,
    /// Condition name.
    pub condition: String,
    /// Repetition index.
    pub repetition: u32,
    /// State as stored.
    pub status: RunState,
    /// What it is doing now: the stored state read with the writer lock ([`Activity`]).
    pub activity: Activity,
    /// Generations whose statistics are stored.
    pub generations_done: u32,
    /// Planned generations.
    pub generations_planned: u32,
    /// Robots stored so far (progress within a generation).
    pub robots: u64,
    /// Best robot fitness so far.
    pub best_fitness: Option<f64>,
    /// The robot with that fitness (the earliest stored among equals).
    pub best_robot: Option<i64>,
}

/// One robot of an ancestry chain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineageStep {
    /// The robot.
    pub robot_id: i64,
    /// Its run.
    pub run_id: i64,
    /// Its generation.
    pub generation: u32,
    /// Its slot.
    pub slot: u32,
    /// Its body.
    pub body: String,
    /// Its fitness.
    pub fitness: f64,
    /// Its before-learning fitness.
    pub before_fitness: Option<f64>,
    /// Trials that copy a parent's trial (`source_trial_id` set).
    pub inherited_trials: u32,
    /// Of those, how many scored higher on this robot than the copied trial did on the parent.
    pub inherited_improved: u32,
}

/// Population statistics of one generation of one run, computed from the stored robots.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenStats {
    /// The run.
    pub run_id: i64,
    /// Its condition.
    pub condition: String,
    /// Its repetition.
    pub repetition: u32,
    /// The generation.
    pub generation: u32,
    /// Robots stored in it.
    pub robots: u32,
    /// Mean fitness (summed in slot order).
    pub mean: f64,
    /// Median fitness (mean of the two middle values for an even count).
    pub median: f64,
    /// Best fitness.
    pub best: f64,
    /// Mean before-learning fitness over the robots that have one.
    pub mean_before: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::{Activity, GenerationTiming, RunPace, RunState};

    #[test]
    fn a_run_stored_as_running_runs_only_while_a_writer_is_present() {
        assert_eq!(Activity::of(RunState::Running, true), Activity::Running);
        assert_eq!(Activity::of(RunState::Running, false), Activity::Stopped);
        for writer in [true, false] {
            assert_eq!(Activity::of(RunState::Finished, writer), Activity::Finished);
            assert_eq!(
                Activity::of(RunState::Interrupted, writer),
                Activity::Interrupted
            );
        }
        let db = std::path::Path::new("runs/a.db");
        assert_eq!(
            Activity::Stopped.advice(db).unwrap(),
            "its writer is gone without finishing it: lamarck resume --db runs/a.db continues it"
        );
        assert!(Activity::Interrupted.advice(db).unwrap().contains("resume"));
        assert_eq!(Activity::Running.advice(db), None);
        assert_eq!(Activity::Finished.advice(db), None);
        assert_eq!(
            serde_json::to_string(&Activity::Stopped).unwrap(),
            "\"stopped\""
        );
    }

    fn t(seconds: f64, robots: u32) -> GenerationTiming {
        GenerationTiming {
            seconds,
            robots,
            population: 10,
        }
    }

    #[test]
    fn the_pace_is_the_mean_of_the_last_timed_generations_each_scaled_to_a_whole_one() {
        // Six generations: the first (100 s) falls out of the window of five; the last was
        // resumed with 5 of its 10 robots left, so its 30 s count as 60.
        let timings = [
            t(100.0, 10),
            t(10.0, 10),
            t(20.0, 10),
            t(30.0, 10),
            t(40.0, 10),
        ];
        let mut all = timings.to_vec();
        all.push(t(30.0, 5));
        let p = RunPace::from_timings(&all).unwrap();
        assert_eq!(p.generations_timed, 5);
        assert_eq!(
            p.seconds_per_generation,
            (20.0 + 30.0 + 40.0 + 10.0 + 60.0) / 5.0
        );
        assert_eq!(p.population, 10);
        // Timings that computed no robot say nothing about the pace.
        assert_eq!(RunPace::from_timings(&[t(5.0, 0)]), None);
        assert_eq!(RunPace::from_timings(&[]), None);
    }

    #[test]
    fn the_time_left_counts_the_unfinished_generation_by_its_missing_robots() {
        let p = RunPace::from_timings(&[t(60.0, 10)]).unwrap();
        // 3 of 10 generations done, 4 robots of the fourth stored: 6.6 generations left.
        assert!((p.seconds_left(3, 10, 34) - 6.6 * 60.0).abs() < 1e-9);
        assert_eq!(p.seconds_left(10, 10, 100), 0.0);
        // More robots than planned (a bigger population in an edited file) never goes negative.
        assert_eq!(p.seconds_left(10, 10, 500), 0.0);
    }
}
