//! Scenario files (TOML): what to run, with every SPEC *default* as a field.
//!
//! A scenario names one or more conditions (learner × inheritance × environment) and a number of
//! repetitions; each (condition, repetition) is one run, numbered as a task (see [`Scenario::tasks`]).
//! Unknown fields are errors, not silently ignored, because a misspelt field would otherwise run
//! the default and spoil an experiment. Errors name the file, the line and the field.

mod readings;

pub use readings::{LearnConfig, Profile, TerrainConfig, WorldConfig};

use crate::body::BodyMutation;
use crate::episode::{EpisodeSpec, Sensing};
use crate::exit::{Exit, ExitClass};
use crate::learn::LearnerSpec;
use crate::learn::bo::BoConfig;
use crate::learn::ddpg::DdpgConfig;
use crate::world::{Placement, WorldParams};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;
use thiserror::Error;

/// Why a scenario cannot be used.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed or a field has the wrong type or name.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// toml's message, which names the line, column and field.
        message: String,
    },
    /// A field has a value outside its valid range.
    #[error("{path}:{line}: field `{field}`: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// 1-based line of the field (or of its table when the field is absent).
        line: usize,
        /// Dotted field name.
        field: String,
        /// What is wrong and what would be valid.
        message: String,
    },
}

/// A scenario file that cannot be read or is invalid: the user's input.
impl ExitClass for ScenarioError {
    fn exit_class(&self) -> Exit {
        Exit::Usage
    }
}

/// The lifetime learner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LearnerKind {
    /// Bayesian optimisation (SPEC §5.1).
    Bo,
    /// DDPG reinforcement learning (SPEC §5.2).
    Rl,
}

/// How learned behaviour passes to offspring.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Inheritance {
    /// Learned trials are inherited.
    Lamarckian,
    /// The genome (before learning) is inherited, with Gaussian mutation.
    Darwinian,
}

/// The environment family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnvironmentKind {
    /// Rugged terrain that changes with probability `change` per step each generation.
    Rugged,
    /// Flat ground, goal direction flips every generation.
    Bidirectional,
    /// As bidirectional, with the direction-sensor input.
    BidirectionalSensor,
}

/// One experimental condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Condition {
    /// `bo` or `rl`.
    pub learner: LearnerKind,
    /// `lamarckian` or `darwinian`.
    pub inheritance: Inheritance,
    /// `rugged`, `bidirectional` or `bidirectional-sensor`.
    pub environment: EnvironmentKind,
    /// Rugged only: probability that a terrain step changes between generations, in [0, 1].
    #[serde(default)]
    pub change: f64,
    /// Tells apart conditions that differ only in their overrides; appended to the name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Per-condition overrides of the scenario's sections (`[condition.bo]` and so on),
    /// applied to this condition only; see [`Scenario::for_condition`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evolution: Option<toml::Table>,
    /// Override of `[episode]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episode: Option<toml::Table>,
    /// Override of `[sensing]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensing: Option<toml::Table>,
    /// Override of `[terrain]` (rugged conditions only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terrain: Option<toml::Table>,
    /// Override of `[bo]` (BO conditions only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bo: Option<toml::Table>,
    /// Override of `[ddpg]` (RL conditions only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ddpg: Option<toml::Table>,
    /// Override of `[learn]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learn: Option<toml::Table>,
    /// Override of `[world]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<toml::Table>,
}

impl Condition {
    /// A condition without label or overrides.
    pub fn new(
        learner: LearnerKind,
        inheritance: Inheritance,
        environment: EnvironmentKind,
        change: f64,
    ) -> Condition {
        Condition {
            learner,
            inheritance,
            environment,
            change,
            label: None,
            evolution: None,
            episode: None,
            sensing: None,
            terrain: None,
            bo: None,
            ddpg: None,
            learn: None,
            world: None,
        }
    }

    /// The same condition, label kept, with every override section dropped: built from
    /// [`Condition::new`], so an override section added there is dropped here too.
    pub fn without_overrides(&self) -> Condition {
        Condition {
            label: self.label.clone(),
            ..Condition::new(
                self.learner,
                self.inheritance,
                self.environment,
                self.change,
            )
        }
    }

    /// A stable name, e.g. `bo-lamarckian-rugged-c10`, used in the database and reports.
    pub fn name(&self) -> String {
        let l = match self.learner {
            LearnerKind::Bo => "bo",
            LearnerKind::Rl => "rl",
        };
        let i = match self.inheritance {
            Inheritance::Lamarckian => "lamarckian",
            Inheritance::Darwinian => "darwinian",
        };
        let e = match self.environment {
            EnvironmentKind::Rugged => format!("rugged-c{}", (self.change * 100.0).round() as i64),
            EnvironmentKind::Bidirectional => "bidirectional".into(),
            EnvironmentKind::BidirectionalSensor => "bidirectional-sensor".into(),
        };
        match &self.label {
            Some(label) => format!("{l}-{i}-{e}+{label}"),
            None => format!("{l}-{i}-{e}"),
        }
    }

    /// The environment's name without learner and inheritance (how reports group runs).
    pub fn environment_name(&self) -> String {
        let n = self.name();
        n.splitn(3, '-').nth(2).unwrap_or_default().to_string()
    }

    /// Whether actuators get the direction sensor.
    pub fn sensor(&self) -> bool {
        self.environment == EnvironmentKind::BidirectionalSensor
    }
}

/// Evolution settings (SPEC §6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvolutionConfig {
    /// Robots per generation (default 100).
    pub population: usize,
    /// Generations, including generation 0 (default 100).
    pub generations: usize,
    /// Tournament size for parent selection, drawn with replacement (default 4).
    pub tournament: usize,
    /// Darwinian genome mutation: Gaussian σ per gene (default 0.1).
    pub genome_sigma: f64,
    /// Lamarckian BO: how many of the parent's best trials are inherited (default 8).
    pub inherited_samples: usize,
    /// What body mutation does with an invalid result (default `redraw`; the authors' code
    /// `retry-each`). Left out of the canonical text at its default, so existing scenarios
    /// keep their identity.
    #[serde(skip_serializing_if = "readings::is_default")]
    pub body_mutation: BodyMutation,
}

impl Default for EvolutionConfig {
    fn default() -> Self {
        EvolutionConfig {
            population: 100,
            generations: 100,
            tournament: 4,
            genome_sigma: 0.1,
            inherited_samples: 8,
            body_mutation: BodyMutation::Redraw,
        }
    }
}

/// Episode and physics settings (SPEC §2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// Simulation steps per episode (default 500).
    pub steps: usize,
    /// Control interval in steps (default 5).
    pub control_every: usize,
    /// Ground friction coefficient (default 1.0).
    pub friction: f64,
    /// Where the body starts: `bbox` (default, its filled cells on the surface) or `grid`
    /// (the authors' code: the whole 5×5 array, so bodies with empty bottom rows fall first).
    /// Left out of the canonical text at its default, so existing scenarios keep their
    /// identity.
    #[serde(skip_serializing_if = "readings::is_default")]
    pub placement: Placement,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        EpisodeConfig {
            steps: 500,
            control_every: 5,
            friction: 1.0,
            placement: Placement::Bbox,
        }
    }
}

fn default_seed() -> u64 {
    1
}

fn default_repetitions() -> usize {
    20
}

/// A whole scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A reading of the study whose values fill every field the file does not set. Resolved
    /// at parse time and not part of the canonical text (which holds the resolved values), so
    /// a scenario's identity is what it runs, whichever way it was written.
    #[serde(default, skip_serializing)]
    pub profile: Option<Profile>,
    /// Name, stored with every run.
    pub name: String,
    /// Master seed; every random stream derives from it.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Runs per condition (default 20).
    #[serde(default = "default_repetitions")]
    pub repetitions: usize,
    /// Evolution settings.
    #[serde(default)]
    pub evolution: EvolutionConfig,
    /// Episode settings.
    #[serde(default)]
    pub episode: EpisodeConfig,
    /// Bayesian optimisation settings.
    #[serde(default)]
    pub bo: BoConfig,
    /// DDPG settings.
    #[serde(default)]
    pub ddpg: DdpgConfig,
    /// Sensor encodings; left out of the canonical text at the default.
    #[serde(default, skip_serializing_if = "readings::is_default")]
    pub sensing: Sensing,
    /// Terrain generator settings; left out of the canonical text at the default.
    #[serde(default, skip_serializing_if = "readings::is_default")]
    pub terrain: TerrainConfig,
    /// Settings common to both learners; left out of the canonical text at the default.
    #[serde(default, skip_serializing_if = "readings::is_default")]
    pub learn: LearnConfig,
    /// World-topology settings; left out of the canonical text at the default.
    #[serde(default, skip_serializing_if = "readings::is_default")]
    pub world: WorldConfig,
    /// The conditions, as `[[condition]]` tables.
    #[serde(rename = "condition", default)]
    pub conditions: Vec<Condition>,
}

/// One run of a scenario: a condition and a repetition.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    /// 0-based task index: condition-major, `condition * repetitions + repetition`.
    pub index: usize,
    /// Index into the scenario's conditions.
    pub condition_index: usize,
    /// The condition.
    pub condition: Condition,
    /// 0-based repetition.
    pub repetition: usize,
    /// The run's derived seed.
    pub seed: u64,
}

impl fmt::Display for Task {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} repetition {} (seed {})",
            self.condition.name(),
            self.repetition,
            self.seed
        )
    }
}

/// A stable 64-bit hash of a string (FNV-1a), for seeds and scenario identity: std's hasher is
/// not guaranteed stable across Rust versions, and a stored seed must mean the same forever.
pub fn stable_hash(s: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in s.as_bytes() {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Scenario::parse(&text, &path.display().to_string())
    }

    /// Parses and validates scenario text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        let parse_error = |e: toml::de::Error| ScenarioError::Parse {
            path: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        };
        // Parsed as written first, so type and name errors carry toml's line and column.
        let mut s: Scenario = toml::from_str(text).map_err(parse_error)?;
        if let Some(profile) = s.profile {
            let mut table: toml::Table = toml::from_str(text).map_err(parse_error)?;
            profile.fill(&mut table);
            s = table.try_into().map_err(parse_error)?;
        }
        s.validate(text, origin)?;
        readings::validate_overrides(&s, text, origin)?;
        Ok(s)
    }

    fn validate(&self, text: &str, origin: &str) -> Result<(), ScenarioError> {
        let err = |table: &str, key: &str, message: String| ScenarioError::Invalid {
            path: origin.to_string(),
            line: line_of(text, table, key),
            field: if table.is_empty() {
                key.to_string()
            } else {
                format!("{table}.{key}")
            },
            message,
        };
        if self.name.trim().is_empty() {
            return Err(err("", "name", "must not be empty".into()));
        }
        if !(1..=MAX_RUNS).contains(&self.repetitions) {
            return Err(err(
                "",
                "repetitions",
                format!("is {}, must be 1 to {MAX_RUNS}", self.repetitions),
            ));
        }
        let ev = &self.evolution;
        if !(1..=MAX_SLOTS).contains(&ev.population) {
            return Err(err(
                "evolution",
                "population",
                format!("is {}, must be 1 to {MAX_SLOTS}", ev.population),
            ));
        }
        if !(1..=MAX_GENERATIONS).contains(&ev.generations) {
            return Err(err(
                "evolution",
                "generations",
                format!("is {}, must be 1 to {MAX_GENERATIONS}", ev.generations),
            ));
        }
        if ev.tournament == 0 {
            return Err(err("evolution", "tournament", "must be at least 1".into()));
        }
        if !(ev.genome_sigma >= 0.0 && ev.genome_sigma.is_finite()) {
            return Err(err(
                "evolution",
                "genome_sigma",
                format!("is {}, must be a number ≥ 0", ev.genome_sigma),
            ));
        }
        if ev.inherited_samples == 0 {
            return Err(err(
                "evolution",
                "inherited_samples",
                "must be at least 1".into(),
            ));
        }
        let ep = &self.episode;
        if !(1..=MAX_STEPS).contains(&ep.steps) {
            return Err(err(
                "episode",
                "steps",
                format!("is {}, must be 1 to {MAX_STEPS}", ep.steps),
            ));
        }
        if !(1..=ep.steps).contains(&ep.control_every) {
            return Err(err(
                "episode",
                "control_every",
                format!(
                    "is {}, must be 1 to the episode's steps ({}): the brain acts once every \
                     control_every steps",
                    ep.control_every, ep.steps
                ),
            ));
        }
        if !(ep.friction >= 0.0 && ep.friction.is_finite()) {
            return Err(err(
                "episode",
                "friction",
                format!("is {}, must be a number ≥ 0", ep.friction),
            ));
        }
        if let Err(crate::learn::bo::BoError::Config {
            field,
            value,
            valid,
        }) = self.bo.validate()
        {
            return Err(err("bo", field, format!("is {value}, must be {valid}")));
        }
        self.ddpg
            .validate()
            .and_then(|()| self.ddpg.validate_for(self.episode.control_every))
            .map_err(|(key, m)| err("ddpg", key, m))?;
        if self.bo.trials > MAX_TRIALS || self.ddpg.episodes > MAX_TRIALS {
            return Err(err(
                "bo",
                "trials",
                format!("trials and episodes must be at most {MAX_TRIALS}"),
            ));
        }
        readings::validate_sections(self).map_err(|(t, k, m)| err(t, k, m))?;
        if self.conditions.is_empty() {
            return Err(err(
                "",
                "condition",
                "the scenario names no condition: add a [[condition]] table with learner, inheritance and environment".into(),
            ));
        }
        if self.conditions.len().saturating_mul(self.repetitions) > MAX_RUNS {
            return Err(err(
                "",
                "repetitions",
                format!(
                    "{} conditions × {} repetitions is {} runs, more than run ids hold \
                     ({MAX_RUNS})",
                    self.conditions.len(),
                    self.repetitions,
                    self.conditions.len().saturating_mul(self.repetitions)
                ),
            ));
        }
        let mut names = std::collections::HashSet::new();
        for c in &self.conditions {
            let rugged = c.environment == EnvironmentKind::Rugged;
            if rugged && !(0.0..=1.0).contains(&c.change) {
                return Err(err(
                    "condition",
                    "change",
                    format!("is {}, must be a probability in [0, 1]", c.change),
                ));
            }
            if !rugged && c.change != 0.0 {
                return Err(err(
                    "condition",
                    "change",
                    "applies to rugged environments only".into(),
                ));
            }
            if !names.insert(c.name()) {
                return Err(err(
                    "condition",
                    "learner",
                    format!(
                        "condition {} appears twice (give one a `label` if they differ in their overrides)",
                        c.name()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Every run of the scenario, numbered condition-major.
    pub fn tasks(&self) -> Vec<Task> {
        let mut out = Vec::new();
        for (ci, c) in self.conditions.iter().enumerate() {
            for r in 0..self.repetitions {
                out.push(Task {
                    index: out.len(),
                    condition_index: ci,
                    condition: c.clone(),
                    repetition: r,
                    seed: self.run_seed(c, r),
                });
            }
        }
        out
    }

    /// A run's seed: from the master seed, the condition's name and the repetition, so a run's
    /// results do not change when conditions are added to or reordered in the file.
    pub fn run_seed(&self, c: &Condition, repetition: usize) -> u64 {
        crate::seed::mix(crate::seed::mix(self.seed ^ stable_hash(&c.name())) ^ repetition as u64)
    }

    /// The seed of the environment sequence of a repetition: shared by every condition with
    /// the same environment family, so Lamarckian and Darwinian runs of one repetition meet the
    /// same terrains (paired comparisons, less variance between conditions).
    pub fn environment_seed(&self, c: &Condition, repetition: usize) -> u64 {
        let family = match c.environment {
            EnvironmentKind::Rugged => format!("rugged-{}", c.change),
            _ => "flat".to_string(),
        };
        crate::seed::mix(crate::seed::mix(self.seed ^ stable_hash(&family)) ^ repetition as u64)
    }

    /// The episode settings for a condition (with its overrides) and goal.
    pub fn episode_spec(&self, c: &Condition, goal: crate::episode::Goal) -> EpisodeSpec {
        let s = self.for_condition(c);
        EpisodeSpec {
            steps: s.episode.steps,
            control_every: s.episode.control_every,
            goal,
            sensor: c.sensor(),
            world: WorldParams {
                friction: s.episode.friction as f32,
                placement: s.episode.placement,
                merge_diagonal_corners: s.world.merge_diagonal_corners,
            },
            sensing: s.sensing.clone(),
        }
    }

    /// The learner of `kind` with this scenario's own settings, overrides not applied: for a
    /// scenario already resolved with [`Scenario::for_condition`]; otherwise use
    /// [`Scenario::learner_for`].
    pub fn learner(&self, kind: LearnerKind) -> LearnerSpec {
        match kind {
            LearnerKind::Bo => LearnerSpec::Bo(self.bo.clone()),
            LearnerKind::Rl => LearnerSpec::Rl(self.ddpg.clone()),
        }
    }

    /// The learner of a condition, with its overrides applied (its budget is
    /// [`LearnerSpec::trials`]), resolved as [`Scenario::episode_spec`] resolves the episode.
    pub fn learner_for(&self, c: &Condition) -> LearnerSpec {
        self.for_condition(c).learner(c.learner)
    }
}

/// Most robots per generation: robot ids pack the slot ([`crate::ids`]).
pub const MAX_SLOTS: usize = crate::ids::MAX_INDEX as usize;
/// Most generations: robot ids pack the generation ([`crate::ids`]).
pub const MAX_GENERATIONS: usize = crate::ids::MAX_INDEX as usize;
/// Most trials per robot: trial ids pack the index ([`crate::ids`]).
pub const MAX_TRIALS: usize = crate::ids::MAX_INDEX as usize;
/// Most runs of a scenario (conditions × repetitions): run ids are task index + 1
/// ([`crate::ids::MAX_RUN`]).
pub const MAX_RUNS: usize = crate::ids::MAX_RUN as usize;
/// Most simulation steps of an episode: 2 000 times the paper's 500. Why a bound at all: a
/// typo (`steps = 5000000000`) would otherwise start a lifetime that never ends.
pub const MAX_STEPS: usize = 1_000_000;

/// 1-based line where `key = ...` appears inside `[table]` (or `[[table]]`), else the table's
/// header line, else 1. A plain scan is enough: this is only for pointing at the line.
fn line_of(text: &str, table: &str, key: &str) -> usize {
    let mut current = String::new();
    let mut table_line = None;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('[') {
            current = line
                .trim_matches(|c| c == '[' || c == ']')
                .trim()
                .to_string();
            if current == table && table_line.is_none() {
                table_line = Some(i + 1);
            }
            continue;
        }
        if current == table
            && let Some((k, _)) = line.split_once('=')
            && k.trim() == key
        {
            return i + 1;
        }
    }
    table_line.unwrap_or(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "t"
seed = 5
repetitions = 2

[evolution]
population = 6
generations = 3

[[condition]]
learner = "bo"
inheritance = "lamarckian"
environment = "rugged"
change = 0.1

[[condition]]
learner = "rl"
inheritance = "darwinian"
environment = "bidirectional-sensor"
"#;

    #[test]
    fn a_good_scenario_parses_with_defaults() {
        let s = Scenario::parse(GOOD, "good.toml").unwrap();
        assert_eq!(s.evolution.population, 6);
        assert_eq!(s.evolution.tournament, 4);
        assert_eq!(s.episode.steps, 500);
        assert_eq!(s.conditions[0].name(), "bo-lamarckian-rugged-c10");
        assert_eq!(s.conditions[1].name(), "rl-darwinian-bidirectional-sensor");
        assert_eq!(s.conditions[0].environment_name(), "rugged-c10");
        let t = s.tasks();
        assert_eq!(t.len(), 4);
        assert_eq!((t[3].condition_index, t[3].repetition), (1, 1));
        assert_ne!(t[0].seed, t[1].seed);
    }

    #[test]
    fn a_condition_s_learner_and_episode_carry_its_overrides() {
        let text = GOOD.replace(
            "change = 0.1\n",
            "change = 0.1\n\n[condition.bo]\ntrials = 7\n\n[condition.episode]\nsteps = 300\n",
        );
        let s = Scenario::parse(&text, "over.toml").unwrap();
        let (bo, rl) = (&s.conditions[0], &s.conditions[1]);
        assert_eq!(s.learner_for(bo).trials(), 7);
        assert_eq!(s.episode_spec(bo, crate::episode::Goal::Right).steps, 300);
        assert_eq!(s.learner_for(rl).trials(), s.ddpg.episodes);
        assert_eq!(s.learner(bo.learner).trials(), s.bo.trials);
        assert_ne!(s.bo.trials, 7);
    }

    #[test]
    fn unknown_fields_name_the_field_and_line() {
        let bad = GOOD.replace("generations = 3", "generatoins = 3");
        let e = Scenario::parse(&bad, "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("generatoins"), "{e}");
        assert!(e.contains("line 8"), "{e}");
    }

    #[test]
    fn a_negative_population_is_rejected_with_its_line() {
        let bad = GOOD.replace("population = 6", "population = -6");
        let e = Scenario::parse(&bad, "neg.toml").unwrap_err().to_string();
        assert!(e.contains("neg.toml") && e.contains("line 7"), "{e}");
        let bad = GOOD.replace("population = 6", "population = 0");
        let e = Scenario::parse(&bad, "zero.toml").unwrap_err().to_string();
        assert!(
            e.contains("zero.toml:7") && e.contains("evolution.population"),
            "{e}"
        );
    }

    #[test]
    fn out_of_range_change_is_rejected() {
        let bad = GOOD.replace("change = 0.1", "change = 1.5");
        let e = Scenario::parse(&bad, "c.toml").unwrap_err().to_string();
        assert!(
            e.contains("c.toml:14") && e.contains("condition.change"),
            "{e}"
        );
    }

    /// Values whose ids could not be packed, or whose cost or memory has no bound, are
    /// refused before anything is built (a typo must not start a lifetime that never ends,
    /// or a task list of 10^8 entries).
    #[test]
    fn sizes_beyond_what_ids_memory_or_time_allow_are_rejected_naming_the_field() {
        let with = |section: &str, line: &str| {
            GOOD.replacen(
                "[[condition]]",
                &format!("{section}\n{line}\n\n[[condition]]"),
                1,
            )
        };
        let cases = [
            (
                GOOD.replace("repetitions = 2", "repetitions = 100000000"),
                "repetitions",
                "must be 1 to 2097151",
            ),
            (
                GOOD.replace("repetitions = 2", "repetitions = 1048576"),
                "repetitions",
                "2 conditions × 1048576 repetitions is 2097152 runs",
            ),
            (
                with("[episode]", "steps = 1000001"),
                "episode.steps",
                "must be 1 to 1000000",
            ),
            (
                with("[episode]", "steps = 20\ncontrol_every = 21"),
                "episode.control_every",
                "1 to the episode's steps (20)",
            ),
            (
                with("[bo]", "candidates = 1000001"),
                "bo.candidates",
                "1 to 1000000",
            ),
            (with("[bo]", "restarts = 1001"), "bo.restarts", "0 to 1000"),
            (
                with("[ddpg]", "buffer = 1000001"),
                "ddpg.buffer",
                "1 to 1000000 transitions",
            ),
        ];
        for (text, field, message) in cases {
            let e = Scenario::parse(&text, "big.toml").unwrap_err().to_string();
            assert!(
                e.contains("big.toml:") && e.contains(field) && e.contains(message),
                "{field}: {e}"
            );
        }
        // The largest allowed values of each are accepted.
        for text in [
            GOOD.replace("repetitions = 2", "repetitions = 1048575"),
            with("[episode]", "steps = 1000000\ncontrol_every = 1000000"),
            with("[bo]", "candidates = 1000000\nrestarts = 1000"),
            with("[ddpg]", "buffer = 1000000"),
        ] {
            Scenario::parse(&text, "max.toml").unwrap();
        }
    }

    #[test]
    fn a_scenario_without_conditions_is_rejected() {
        let e = Scenario::parse("name = \"x\"\n", "e.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("[[condition]]"), "{e}");
    }

    #[test]
    fn run_seeds_do_not_depend_on_condition_order() {
        let s = Scenario::parse(GOOD, "a").unwrap();
        let mut r = s.clone();
        r.conditions.reverse();
        assert_eq!(s.tasks()[0].seed, r.tasks()[2].seed);
    }
}
