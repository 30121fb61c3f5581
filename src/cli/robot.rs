//! `lamarck evaluate` and `lamarck learn`: one robot, outside any experiment.

use super::common::print_lines;
use super::exit::usage;
use anyhow::Context;
use clap::ValueEnum;
use lamarck::body::Body;
use lamarck::episode::{self, EpisodeSpec, Goal};
use lamarck::evolve;
use lamarck::learn::{self, LearnerSpec, Lifetime, Seed, TrialKind};
use lamarck::scenario::{Condition, EnvironmentKind, Inheritance, LearnerKind, Scenario};
use lamarck::seed;
use lamarck::terrain::{RuggedProfile, Terrain};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Clone, Copy, ValueEnum)]
enum TerrainArg {
    Flat,
    Rugged,
}

#[derive(Clone, Copy, ValueEnum)]
enum GoalArg {
    Right,
    Left,
}

#[derive(Clone, Copy, ValueEnum)]
enum LearnerArg {
    Bo,
    Rl,
}

/// The robot and its world, shared by `evaluate` and `learn`.
#[derive(clap::Args)]
pub struct RobotArgs {
    /// Body in text form: 5 rows of 5 digits joined by '/', e.g. 00300/01330/11111/01010/01010
    /// (0 empty, 1 rigid, 2 soft, 3 horizontal actuator, 4 vertical actuator).
    #[arg(long)]
    body: String,
    /// Seed of the rugged profile and any random genome (and, for `learn`, of the learning).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    world: WorldArgs,
}

/// The world a robot runs in, shared by `evaluate`, `learn` and `calibrate`. The seed is not
/// here: `evaluate` and `learn` take one `--seed`, `calibrate` runs seeds 1..=N, each drawing
/// its own rugged profile (a `--seed` it would ignore is not offered).
#[derive(clap::Args)]
pub struct WorldArgs {
    /// Ground: flat, or a rugged profile drawn from the seed.
    #[arg(long, value_enum, default_value = "flat")]
    terrain: TerrainArg,
    /// Goal direction.
    #[arg(long, value_enum, default_value = "right")]
    goal: GoalArg,
    /// Give actuators the direction-sensor input (genomes then have 331 values).
    #[arg(long)]
    sensor: bool,
    /// Simulation steps per episode [default: 500, or the scenario's with --scenario].
    #[arg(long)]
    steps: Option<usize>,
    #[command(flatten)]
    reading: ReadingArgs,
}

/// Where the episode's and learners' settings come from: SPEC's defaults, or a scenario.
#[derive(clap::Args, Clone)]
pub struct ReadingArgs {
    /// Take the episode's and the learners' settings from this scenario file (its profile,
    /// e.g. `profile = "authors-code"`, and top-level sections included).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// With --scenario: the condition (0-based index, as `lamarck tasks` orders them, or its
    /// name) whose overrides, learner and sensor apply.
    #[arg(long, requires = "scenario")]
    condition: Option<String>,
}

/// `lamarck evaluate`'s arguments.
#[derive(clap::Args)]
pub struct EvaluateArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// JSON array of P numbers in [-1, 1] (P = 321, or 331 with --sensor).
    #[arg(long, conflicts_with = "random_genome")]
    genome: Option<PathBuf>,
    /// Use a uniform random genome drawn from --seed.
    #[arg(long)]
    random_genome: bool,
}

/// The learner choice and its budget, shared by `learn` and `calibrate`.
#[derive(clap::Args)]
pub struct BudgetArgs {
    /// Trials (BO) or episodes (RL) [default: 50, or the scenario's with --scenario].
    #[arg(long)]
    pub(super) trials: Option<usize>,
    /// DDPG's Adam learning rate of actor and critic [default: 1e-4, or the scenario's].
    #[arg(long)]
    pub(super) lr: Option<f64>,
}

/// `lamarck learn`'s arguments.
#[derive(clap::Args)]
pub struct LearnArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Lifetime learner [default: bo, or the condition's with --condition].
    #[arg(long, value_enum)]
    learner: Option<LearnerArg>,
    #[command(flatten)]
    budget: BudgetArgs,
    /// The start genome: a JSON array of P numbers in [-1, 1] [default: a uniform random
    /// genome drawn from --seed].
    #[arg(long)]
    genome: Option<PathBuf>,
    /// Print one JSON object per trial (index, kind, source, fitness, genome; for RL the
    /// genome is the start-of-episode actor) instead of the table.
    #[arg(long)]
    json: bool,
    /// Also evaluate each trial's genome in a plain episode without learning (for RL the
    /// start-of-episode actor's own fitness; for BO the same as the trial's).
    #[arg(long)]
    plain: bool,
}

/// The settings a robot command runs with, resolved once from its flags and scenario.
pub struct Setting {
    /// The robot, its ground and its episodes.
    pub life: Lifetime,
    /// The scenario as the chosen condition sees it (overrides merged), if one was given.
    scenario: Option<Scenario>,
    /// The chosen condition's learner, if a condition was given.
    condition_learner: Option<LearnerKind>,
}

impl Setting {
    /// The learner of `kind` with the scenario's settings (SPEC's without one), then the
    /// command line's budget and learning rate on top.
    pub fn learner(&self, kind: LearnerKind, budget: &BudgetArgs) -> anyhow::Result<LearnerSpec> {
        let base = match &self.scenario {
            Some(s) => s.learner(kind),
            None => match kind {
                LearnerKind::Bo => LearnerSpec::Bo(Default::default()),
                LearnerKind::Rl => LearnerSpec::Rl(Default::default()),
            },
        };
        if budget.trials == Some(0) {
            return Err(usage("--trials must be at least 1"));
        }
        Ok(match base {
            LearnerSpec::Bo(mut c) => {
                if budget.lr.is_some() {
                    return Err(usage("--lr is DDPG's learning rate; BO has none"));
                }
                if let Some(n) = budget.trials {
                    c.trials = n;
                }
                LearnerSpec::Bo(c)
            }
            LearnerSpec::Rl(mut c) => {
                if let Some(n) = budget.trials {
                    c.episodes = n;
                }
                if let Some(lr) = budget.lr {
                    c.lr = lr;
                }
                // DDPG's own ranges, said in terms of the flag that set the field.
                c.validate().map_err(|(field, m)| match field {
                    "episodes" if budget.trials.is_some() => usage(format!("--trials {m}")),
                    "lr" if budget.lr.is_some() => usage(format!("--lr {m}")),
                    _ => usage(format!("ddpg.{field} {m}")),
                })?;
                LearnerSpec::Rl(c)
            }
        })
    }
}

impl RobotArgs {
    /// Resolves the flags (and the scenario, if given) into the robot's [`Setting`].
    pub fn setting(&self) -> anyhow::Result<Setting> {
        self.world.setting_for("--body", &self.body, self.seed)
    }
}

impl WorldArgs {
    fn terrain(&self, seed_value: u64) -> Terrain {
        match self.terrain {
            TerrainArg::Flat => Terrain::Flat,
            TerrainArg::Rugged => Terrain::Rugged(RuggedProfile::from_seed(seed_value)),
        }
    }

    fn goal(&self) -> Goal {
        match self.goal {
            GoalArg::Right => Goal::Right,
            GoalArg::Left => Goal::Left,
        }
    }

    /// The [`Setting`] of `body` with the terrain `--seed seed_value` would draw (`calibrate`
    /// runs several bodies and seeds).
    /// `flag` names the body's flag in messages (`--body`, or `calibrate`'s `--bodies`).
    pub fn setting_for(&self, flag: &str, body: &str, seed_value: u64) -> anyhow::Result<Setting> {
        let body = Body::parse(body).with_context(|| flag.to_string())?;
        use lamarck::scenario::MAX_STEPS;
        if let Some(n) = self.steps
            && !(1..=MAX_STEPS).contains(&n)
        {
            return Err(usage(format!("--steps is {n}, must be 1 to {MAX_STEPS}")));
        }
        let (spec, scenario, condition_learner) = match &self.reading.scenario {
            None => (
                EpisodeSpec {
                    goal: self.goal(),
                    sensor: self.sensor,
                    ..EpisodeSpec::default()
                },
                None,
                None,
            ),
            Some(path) => {
                let s = Scenario::load(path)?;
                match &self.reading.condition {
                    None => {
                        let mut spec = s.episode_spec(&plain_condition(), self.goal());
                        spec.sensor = self.sensor;
                        (spec, Some(s), None)
                    }
                    Some(which) => {
                        let c = pick_condition(&s, which, path)?;
                        let mut spec = s.episode_spec(&c, self.goal());
                        spec.sensor |= self.sensor;
                        (spec, Some(s.for_condition(&c)), Some(c.learner))
                    }
                }
            }
        };
        let spec = EpisodeSpec {
            steps: self.steps.unwrap_or(spec.steps),
            ..spec
        };
        if spec.control_every > spec.steps {
            return Err(usage(format!(
                "--steps {} is fewer than the control period ({} steps): the brain would never act",
                spec.steps, spec.control_every
            )));
        }
        Ok(Setting {
            life: Lifetime {
                body,
                terrain: self.terrain(seed_value),
                spec,
            },
            scenario,
            condition_learner,
        })
    }
}

/// The uniform random genome `--seed seed_value` draws (`evaluate --random-genome`, and the
/// start genome of `learn` and `calibrate`).
pub fn random_genome(seed_value: u64, p: usize) -> Vec<f64> {
    evolve::random_genome(
        p,
        &mut seed::rng(seed::derive(seed_value, 0, 0, seed::Purpose::Genome)),
    )
}

/// A condition with no overrides, whose episode settings are the scenario's top level.
fn plain_condition() -> Condition {
    Condition::new(
        LearnerKind::Bo,
        Inheritance::Darwinian,
        EnvironmentKind::Bidirectional,
        0.0,
    )
}

/// The scenario's condition named by `which`: a 0-based index or a condition name.
fn pick_condition(s: &Scenario, which: &str, path: &Path) -> anyhow::Result<Condition> {
    let names: Vec<String> = s.conditions.iter().map(|c| c.name()).collect();
    let found = match which.parse::<usize>() {
        Ok(i) => s.conditions.get(i),
        Err(_) => s.conditions.iter().find(|c| c.name() == which),
    };
    found.cloned().ok_or_else(|| {
        usage(format!(
            "--condition {which}: {} has {} conditions; give an index 0-{} or one of: {}",
            path.display(),
            names.len(),
            names.len().saturating_sub(1),
            names.join(", ")
        ))
    })
}

/// Reads a genome file: a JSON array of P numbers in [-1, 1] for `inputs` inputs per actuator.
fn read_genome(path: &Path, inputs: usize) -> anyhow::Result<Vec<f64>> {
    let p = lamarck::brain::param_count(inputs);
    let text = std::fs::read_to_string(path)
        .map_err(|e| usage(format!("cannot read genome file {}: {e}", path.display())))?;
    let genome: Vec<f64> = serde_json::from_str(&text).map_err(|e| {
        usage(format!(
            "genome file {} must be a JSON array of {p} numbers in [-1, 1]: {e}",
            path.display()
        ))
    })?;
    lamarck::brain::check_genome(&genome, inputs)
        .map_err(|e| usage(format!("genome file {}: {e}", path.display())))?;
    Ok(genome)
}

pub fn evaluate(a: EvaluateArgs) -> anyhow::Result<ExitCode> {
    let life = a.robot.setting()?.life;
    let p = lamarck::brain::param_count(life.spec.inputs());
    let genome: Vec<f64> = match a.genome {
        Some(path) => read_genome(&path, life.spec.inputs())?,
        None if a.random_genome => random_genome(a.robot.seed, p),
        None => {
            return Err(usage(format!(
                "give a genome: --genome FILE (a JSON array of {p} numbers in [-1, 1]) or --random-genome"
            )));
        }
    };
    let fitness = episode::evaluate_genome(&life.body, &life.terrain, &life.spec, &genome)?;
    print_lines([fitness])?;
    Ok(ExitCode::SUCCESS)
}

/// One trial of `lamarck learn --json`.
#[derive(serde::Serialize)]
struct TrialLine<'a> {
    index: usize,
    kind: &'a str,
    source: Option<usize>,
    fitness: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    plain: Option<f64>,
    genome: &'a [f64],
}

pub fn learn(a: LearnArgs) -> anyhow::Result<ExitCode> {
    let setting = a.robot.setting()?;
    let kind = match (a.learner, setting.condition_learner) {
        (Some(LearnerArg::Bo), _) => LearnerKind::Bo,
        (Some(LearnerArg::Rl), _) => LearnerKind::Rl,
        (None, Some(k)) => k,
        (None, None) => LearnerKind::Bo,
    };
    let spec = setting.learner(kind, &a.budget)?;
    let life = &setting.life;
    let p = lamarck::brain::param_count(life.spec.inputs());
    let start = Seed {
        genome: match &a.genome {
            Some(path) => read_genome(path, life.spec.inputs())?,
            None => random_genome(a.robot.seed, p),
        },
        kind: TrialKind::Initial,
        source: None,
    };
    let learn_seed = seed::derive(a.robot.seed, 0, 0, seed::Purpose::Learning);
    let mut l = learn::driver::build(&spec, life, vec![start], learn_seed)?;
    let t0 = Instant::now();
    while let Some(trial) = learn::driver::step(&mut *l, life, None) {
        let plain = a
            .plain
            .then(|| learn::calibrate::plain_fitness(&spec, life, &trial));
        if a.json {
            print_lines([serde_json::to_string(&TrialLine {
                index: trial.index,
                kind: trial.kind.as_str(),
                source: trial.source,
                fitness: trial.fitness,
                plain,
                genome: &trial.genome,
            })?])?;
        } else {
            let plain = plain
                .map(|f| format!("  plain {f:>10.4}"))
                .unwrap_or_default();
            print_lines([format!(
                "trial {:>3}  {:<9}  {:>10.4}{plain}",
                trial.index,
                trial.kind.as_str(),
                trial.fitness.unwrap_or(f64::NAN)
            )])?;
        }
    }
    if !a.json {
        let best = l.best().expect("at least one trial");
        print_lines([format!(
            "best: trial {} fitness {:.4} ({:.1} s)",
            best.index,
            best.fitness.unwrap_or(f64::NAN),
            t0.elapsed().as_secs_f64()
        )])?;
    }
    Ok(ExitCode::SUCCESS)
}
