//! `lamarck evaluate` and `lamarck learn`: one robot, outside any experiment.

use super::common::print_lines;
use super::exit::usage;
use anyhow::Context;
use clap::ValueEnum;
use lamarck::body::Body;
use lamarck::episode::{self, EpisodeSpec, Goal};
use lamarck::evolve;
use lamarck::learn::{self, Lifetime, Seed, TrialKind};
use lamarck::seed;
use lamarck::terrain::{RuggedProfile, Terrain};
use std::path::PathBuf;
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
    /// Ground: flat, or a rugged profile drawn from --seed.
    #[arg(long, value_enum, default_value = "flat")]
    terrain: TerrainArg,
    /// Seed of the rugged profile and any random genome.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Goal direction.
    #[arg(long, value_enum, default_value = "right")]
    goal: GoalArg,
    /// Give actuators the direction-sensor input (genomes then have 331 values).
    #[arg(long)]
    sensor: bool,
    /// Simulation steps per episode.
    #[arg(long, default_value_t = 500)]
    steps: usize,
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

/// `lamarck learn`'s arguments.
#[derive(clap::Args)]
pub struct LearnArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Lifetime learner.
    #[arg(long, value_enum, default_value = "bo")]
    learner: LearnerArg,
    /// Trials (BO) or episodes (RL).
    #[arg(long, default_value_t = 50)]
    trials: usize,
}

impl RobotArgs {
    fn terrain(&self) -> Terrain {
        match self.terrain {
            TerrainArg::Flat => Terrain::Flat,
            TerrainArg::Rugged => Terrain::Rugged(RuggedProfile::random(&mut seed::rng(
                seed::derive(self.seed, 0, 0, seed::Purpose::Environment),
            ))),
        }
    }

    fn lifetime(&self) -> anyhow::Result<Lifetime> {
        let body = Body::parse(&self.body).context("--body")?;
        if self.steps == 0 {
            return Err(usage("--steps must be at least 1"));
        }
        let spec = EpisodeSpec {
            steps: self.steps,
            goal: match self.goal {
                GoalArg::Right => Goal::Right,
                GoalArg::Left => Goal::Left,
            },
            sensor: self.sensor,
            ..EpisodeSpec::default()
        };
        Ok(Lifetime {
            body,
            terrain: self.terrain(),
            spec,
        })
    }

    fn random_genome(&self, p: usize) -> Vec<f64> {
        evolve::inheritance::random_genome(
            p,
            &mut seed::rng(seed::derive(self.seed, 0, 0, seed::Purpose::Genome)),
        )
    }
}

pub fn evaluate(a: EvaluateArgs) -> anyhow::Result<ExitCode> {
    let life = a.robot.lifetime()?;
    let p = lamarck::brain::param_count(life.spec.inputs());
    let genome: Vec<f64> = match a.genome {
        Some(path) => {
            let text = std::fs::read_to_string(&path)
                .map_err(|e| usage(format!("cannot read genome file {}: {e}", path.display())))?;
            serde_json::from_str(&text).map_err(|e| {
                usage(format!(
                    "genome file {} must be a JSON array of {p} numbers in [-1, 1]: {e}",
                    path.display()
                ))
            })?
        }
        None if a.random_genome => a.robot.random_genome(p),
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

pub fn learn(a: LearnArgs) -> anyhow::Result<ExitCode> {
    let life = a.robot.lifetime()?;
    if a.trials == 0 {
        return Err(usage("--trials must be at least 1"));
    }
    let inputs = life.spec.inputs();
    let p = lamarck::brain::param_count(inputs);
    let start = Seed {
        genome: a.robot.random_genome(p),
        kind: TrialKind::Initial,
        source: None,
    };
    let learn_seed = seed::derive(a.robot.seed, 0, 0, seed::Purpose::Learning);
    let spec = match a.learner {
        LearnerArg::Bo => learn::LearnerSpec::Bo(learn::bo::BoConfig {
            trials: a.trials,
            ..Default::default()
        }),
        LearnerArg::Rl => learn::LearnerSpec::Rl(learn::ddpg::DdpgConfig {
            episodes: a.trials,
            ..Default::default()
        }),
    };
    let mut l = learn::driver::build(&spec, &life, vec![start], learn_seed)?;
    let t0 = Instant::now();
    while let Some(trial) = learn::driver::step(&mut *l, &life, None) {
        print_lines([format!(
            "trial {:>3}  {:<9}  {:>10.4}",
            trial.index,
            trial.kind.as_str(),
            trial.fitness.unwrap_or(f64::NAN)
        )])?;
    }
    let best = l.best().expect("at least one trial");
    print_lines([format!(
        "best: trial {} fitness {:.4} ({:.1} s)",
        best.index,
        best.fitness.unwrap_or(f64::NAN),
        t0.elapsed().as_secs_f64()
    )])?;
    Ok(ExitCode::SUCCESS)
}
