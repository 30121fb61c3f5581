//! The `lamarck` command line. Clap options are resolved here into the library's plain config
//! types; no clap type goes below `main`.
//!
//! Exit codes: 0 success; 1 runtime failure (I/O, database, simulation); 2 usage or
//! configuration error (bad flags, scenario, body, genome, a database of another scenario);
//! 130 interrupted by Ctrl-C or SIGTERM (the run is resumable).

use anyhow::{Context, anyhow};
use clap::{Parser, Subcommand, ValueEnum};
use lamarck::body::Body;
use lamarck::episode::{self, EpisodeSpec, Goal};
use lamarck::evolve::{self, Outcome, Progress, lineage::Lineage};
use lamarck::learn::{self, Learner, Lifetime, Seed, TrialKind};
use lamarck::scenario::{Scenario, Task};
use lamarck::seed;
use lamarck::terrain::{RuggedProfile, Terrain};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(
    name = "lamarck",
    version,
    about = "Evolve voxel soft robots that learn, with Lamarckian or Darwinian inheritance"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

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

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    Csv,
}

#[derive(clap::Args)]
struct RobotArgs {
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

#[derive(Subcommand)]
enum Command {
    /// Evaluate one body with one genome for one episode and print its fitness.
    Evaluate {
        #[command(flatten)]
        robot: RobotArgs,
        /// JSON array of P numbers in [-1, 1] (P = 321, or 331 with --sensor).
        #[arg(long, conflicts_with = "random_genome")]
        genome: Option<PathBuf>,
        /// Use a uniform random genome drawn from --seed.
        #[arg(long)]
        random_genome: bool,
    },
    /// Run one robot's lifetime learning and print each trial's fitness.
    Learn {
        #[command(flatten)]
        robot: RobotArgs,
        /// Lifetime learner.
        #[arg(long, value_enum, default_value = "bo")]
        learner: LearnerArg,
        /// Trials (BO) or episodes (RL).
        #[arg(long, default_value_t = 50)]
        trials: usize,
    },
    /// Print benchmark figures (release build, one thread unless stated).
    Bench {
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// Which groups to run (default: world, bo, ddpg, lifetime).
        #[arg(long, value_delimiter = ',')]
        only: Vec<String>,
    },
    /// Validate a scenario file without running it.
    Check {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
    },
    /// Run a scenario into a database (resumes it if the database already holds it).
    Run {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// SQLite database file; created if missing.
        #[arg(long, default_value = "lamarck.db")]
        db: PathBuf,
        /// Override the scenario's master seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Compute threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Run only this task of `lamarck tasks` (for job arrays).
        #[arg(long)]
        task_index: Option<usize>,
    },
    /// Resume every unfinished run in a database.
    Resume {
        /// SQLite database file written by `lamarck run`.
        #[arg(long)]
        db: PathBuf,
        /// Compute threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Show the runs in a database, the generation each reached and its best fitness.
    Status {
        /// SQLite database file.
        #[arg(long)]
        db: PathBuf,
        /// Also scan the whole file for damage (PRAGMA quick_check; slow on big files), e.g.
        /// before copying a database off a node or archiving it.
        #[arg(long)]
        check: bool,
    },
    /// Show a robot's ancestry with fitness and what it inherited.
    Lineage {
        /// SQLite database file.
        #[arg(long)]
        db: PathBuf,
        /// Robot id (robots.id).
        #[arg(long)]
        robot: i64,
    },
    /// Export per-generation statistics.
    Export {
        /// SQLite database file.
        #[arg(long)]
        db: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value = "csv")]
        format: FormatArg,
        /// Output file (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Compare conditions at the final generations: Mann-Whitney U over runs, per environment.
    Compare {
        /// Run databases (several: one per environment or per task).
        #[arg(long, required = true, num_args = 1..)]
        db: Vec<PathBuf>,
        /// How many final generations each run's value averages (at least 1).
        #[arg(long, default_value_t = 3, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=100_000))]
        last: usize,
        /// Compare before-learning fitness instead of fitness.
        #[arg(long)]
        before: bool,
        /// Print CSV (full precision) instead of the aligned table.
        #[arg(long)]
        csv: bool,
    },
    /// Merge run databases of one scenario (e.g. a job array's run-I.db files) into OUT.
    Merge {
        /// Output database; created if missing, else the new runs are added in one transaction.
        out: PathBuf,
        /// Input databases (only read).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
    },
    /// Print the numbered task list (condition × repetition) and the job-array size.
    Tasks {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
    },
    /// Draw the study's figures and CSV: per environment, mean population fitness over
    /// generations per condition (median and 25-75 % band across runs, smoothed), and the
    /// before-learning fitness of the Lamarckian conditions.
    Report {
        /// Lineage databases (`--db a.db b.db` or `--db a.db --db b.db`); runs are grouped by
        /// condition across all of them, e.g. one database per job-array task.
        #[arg(long = "db", required = true, num_args = 1..)]
        dbs: Vec<PathBuf>,
        /// Output folder (created if missing).
        #[arg(long, default_value = "report")]
        out: PathBuf,
        /// Smoothing window on rugged terrain, in generations.
        #[arg(long, default_value_t = 4)]
        window_rugged: usize,
        /// Smoothing window on bidirectional ground, in generations.
        #[arg(long, default_value_t = 2)]
        window_bidirectional: usize,
    },
    /// Fixed-robot analysis: evolved bodies × random genomes, each evaluated with the goal at
    /// +x and at -x, without and with the direction sensor.
    FixedRobots {
        /// SQLite database the bodies come from.
        #[arg(long)]
        db: PathBuf,
        /// Distinct bodies: the best robots of each run's last finished generation.
        #[arg(long, default_value_t = 10)]
        bodies: usize,
        /// Random genomes per body.
        #[arg(long, default_value_t = 10)]
        genomes: usize,
        /// Seed of the random genomes.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Take bodies only from runs of this condition, e.g. rl-lamarckian-bidirectional-sensor.
        #[arg(long)]
        condition: Option<String>,
        /// Output folder (created if missing).
        #[arg(long, default_value = "fixed-robots")]
        out: PathBuf,
        /// Compute threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Re-simulate a stored trial (checking it reproduces its stored fitness) and render it.
    Replay {
        /// SQLite database file.
        #[arg(long)]
        db: PathBuf,
        /// Robot id (robots.id).
        #[arg(long)]
        robot: i64,
        /// Trial index to replay.
        #[arg(long, conflicts_with = "best")]
        trial: Option<u32>,
        /// Replay the robot's best trial (the default).
        #[arg(long)]
        best: bool,
        /// Animation file: .gif, or .svg (animated SVG).
        #[arg(long, required_unless_present = "frames", conflicts_with = "frames")]
        out: Option<PathBuf>,
        /// Write one PNG per frame into this folder instead.
        #[arg(long)]
        frames: Option<PathBuf>,
        /// One frame every this many simulation steps (default: the control interval, 5).
        #[arg(long)]
        every: Option<usize>,
        /// Image width in pixels.
        #[arg(long, default_value_t = 720)]
        width: u32,
        /// Image height in pixels.
        #[arg(long, default_value_t = 405)]
        height: u32,
    },
    /// Serve a read-only web view of lineage databases (safe while `lamarck run` writes).
    Serve {
        /// SQLite database files (repeat --db, or give several after it).
        #[arg(long, required = true, num_args = 1..)]
        db: Vec<PathBuf>,
        /// HOST:PORT to listen on; another address than loopback makes the data readable by
        /// anyone who can reach it.
        #[arg(long, default_value = lamarck::serve::DEFAULT_BIND)]
        bind: String,
    },
}

/// A failure with its exit code.
enum Failure {
    /// Usage or configuration: exit code 2.
    Config(anyhow::Error),
    /// Runtime: exit code 1.
    Runtime(anyhow::Error),
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Runtime(e.into())
    }
}

fn config<E: Into<anyhow::Error>>(e: E) -> Failure {
    Failure::Config(e.into())
}

/// A library error that says whether it is the user's input (exit code 2) or a runtime
/// failure (exit code 1).
trait Kind: Into<anyhow::Error> {
    fn is_input(&self) -> bool;
}

impl Kind for lamarck::store::StoreError {
    fn is_input(&self) -> bool {
        self.is_usage()
    }
}

impl Kind for evolve::EvolveError {
    fn is_input(&self) -> bool {
        self.is_usage()
    }
}

impl Kind for lamarck::report::ReportError {
    fn is_input(&self) -> bool {
        self.is_usage()
    }
}

impl Kind for lamarck::serve::ServeError {
    fn is_input(&self) -> bool {
        self.is_usage()
    }
}

impl Kind for lamarck::store::merge::MergeError {
    fn is_input(&self) -> bool {
        self.is_refusal()
    }
}

/// A library error with the exit code its kind calls for.
fn failure<E: Kind>(e: E) -> Failure {
    if e.is_input() {
        Failure::Config(e.into())
    } else {
        Failure::Runtime(e.into())
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(code) => code,
        Err(Failure::Config(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
        Err(Failure::Runtime(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn runtime() -> Result<tokio::runtime::Runtime, Failure> {
    Ok(tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?)
}

fn dispatch(cli: Cli) -> Result<ExitCode, Failure> {
    match cli.command {
        Command::Evaluate {
            robot,
            genome,
            random_genome,
        } => evaluate(robot, genome, random_genome),
        Command::Learn {
            robot,
            learner,
            trials,
        } => learn_cmd(robot, learner, trials),
        Command::Bench { json, only } => bench(json, only),
        Command::Check { scenarios } => {
            for path in scenarios {
                let s = Scenario::load(&path).map_err(config)?;
                println!(
                    "{}: ok ({} conditions × {} repetitions = {} runs, {} generations of {} robots)",
                    path.display(),
                    s.conditions.len(),
                    s.repetitions,
                    s.tasks().len(),
                    s.evolution.generations,
                    s.evolution.population
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Tasks { scenarios } => tasks_cmd(scenarios),
        Command::Compare {
            db,
            last,
            before,
            csv,
        } => runtime()?.block_on(async {
            use lamarck::significance as sig;
            let runs = sig::collect(&db, last, before).await.map_err(failure)?;
            for c in runs.iter().filter(|c| c.shortest < last) {
                eprintln!(
                    "note: --last {last} is more than the {} generations of {}'s runs; its \
                     values average whole runs",
                    c.shortest, c.condition
                );
            }
            let comparisons = sig::compare(&runs);
            match csv {
                true => print!("{}", sig::csv(&comparisons)),
                false => print!("{}", sig::table(&comparisons)),
            }
            Ok(ExitCode::SUCCESS)
        }),
        Command::Run {
            scenario,
            db,
            seed,
            threads,
            task_index,
        } => {
            let mut s = Scenario::load(&scenario).map_err(config)?;
            if let Some(seed) = seed {
                s.seed = seed;
            }
            let tasks = s.tasks();
            let tasks = match task_index {
                None => tasks,
                Some(i) => vec![tasks.get(i).cloned().ok_or_else(|| {
                    config(anyhow!(
                        "--task-index {i} is out of range: {} has tasks 0 to {}",
                        scenario.display(),
                        tasks.len() - 1
                    ))
                })?],
            };
            run_scenario(s, tasks, &db, threads)
        }
        Command::Resume { db, threads } => resume(&db, threads),
        Command::Status { db, check } => status(&db, check),
        Command::Lineage { db, robot } => lineage_cmd(&db, robot),
        Command::Export { db, format, out } => export(&db, format, out),
        Command::Merge { out, inputs } => {
            let report = runtime()?
                .block_on(lamarck::store::merge::merge(&out, &inputs))
                .map_err(failure)?;
            print!("{report}");
            Ok(ExitCode::SUCCESS)
        }
        Command::Report {
            dbs,
            out,
            window_rugged,
            window_bidirectional,
        } => {
            let cfg = lamarck::report::ReportConfig {
                window_rugged,
                window_bidirectional,
                ..lamarck::report::ReportConfig::new(dbs, out)
            };
            print_report(lamarck::report::report(&cfg))
        }
        Command::FixedRobots {
            db,
            bodies,
            genomes,
            seed,
            condition,
            out,
            threads,
        } => {
            let cfg = lamarck::report::FixedConfig {
                db,
                bodies,
                genomes,
                seed,
                condition,
                out,
                threads: threads_or_default(threads)?,
            };
            print_report(lamarck::report::fixed_robots(&cfg))
        }
        Command::Replay {
            db,
            robot,
            trial,
            best: _,
            out,
            frames,
            every,
            width,
            height,
        } => {
            use lamarck::report::{ReplayConfig, ReplayOutput, TrialChoice};
            let output = match (out, frames) {
                (_, Some(dir)) => ReplayOutput::Frames(dir),
                (Some(path), None) => ReplayOutput::from_path(&path).map_err(failure)?,
                (None, None) => unreachable!("clap requires --out or --frames"),
            };
            let cfg = ReplayConfig {
                db,
                robot,
                trial: trial.map_or(TrialChoice::Best, TrialChoice::Index),
                output,
                every,
                size: (width, height),
            };
            print_report(lamarck::report::replay(&cfg))
        }
        Command::Serve { db, bind } => {
            let cfg = lamarck::serve::ServeConfig { dbs: db, bind };
            runtime()?
                .block_on(lamarck::serve::serve(cfg, |line| eprintln!("{line}")))
                .map_err(failure)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Runs one of the report commands to its end and prints its summary.
fn print_report<S: std::fmt::Display>(
    job: impl std::future::Future<Output = Result<S, lamarck::report::ReportError>>,
) -> Result<ExitCode, Failure> {
    let summary = runtime()?.block_on(job).map_err(failure)?;
    print!("{summary}");
    Ok(ExitCode::SUCCESS)
}

fn terrain_of(robot: &RobotArgs) -> Terrain {
    match robot.terrain {
        TerrainArg::Flat => Terrain::Flat,
        TerrainArg::Rugged => Terrain::Rugged(RuggedProfile::random(&mut seed::rng(seed::derive(
            robot.seed,
            0,
            0,
            seed::Purpose::Environment,
        )))),
    }
}

fn lifetime_of(robot: &RobotArgs) -> Result<Lifetime, Failure> {
    let body = Body::parse(&robot.body).map_err(|e| config(anyhow!("--body: {e}")))?;
    if robot.steps == 0 {
        return Err(config(anyhow!("--steps must be at least 1")));
    }
    let spec = EpisodeSpec {
        steps: robot.steps,
        goal: match robot.goal {
            GoalArg::Right => Goal::Right,
            GoalArg::Left => Goal::Left,
        },
        sensor: robot.sensor,
        ..EpisodeSpec::default()
    };
    Ok(Lifetime {
        body,
        terrain: terrain_of(robot),
        spec,
    })
}

fn evaluate(robot: RobotArgs, genome: Option<PathBuf>, random: bool) -> Result<ExitCode, Failure> {
    let life = lifetime_of(&robot)?;
    let p = lamarck::brain::param_count(life.spec.inputs());
    let genome: Vec<f64> = match genome {
        Some(path) => {
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("cannot read genome file {}", path.display()))
                .map_err(config)?;
            serde_json::from_str(&text)
                .with_context(|| {
                    format!(
                        "genome file {} must be a JSON array of {p} numbers in [-1, 1]",
                        path.display()
                    )
                })
                .map_err(config)?
        }
        None if random => evolve::inheritance::random_genome(
            p,
            &mut seed::rng(seed::derive(robot.seed, 0, 0, seed::Purpose::Genome)),
        ),
        None => {
            return Err(config(anyhow!(
                "give a genome: --genome FILE (a JSON array of {p} numbers in [-1, 1]) or --random-genome"
            )));
        }
    };
    let fitness = episode::evaluate_genome(&life.body, &life.terrain, &life.spec, &genome)
        .map_err(|e| config(anyhow!("{e}")))?;
    println!("{fitness}");
    Ok(ExitCode::SUCCESS)
}

fn learn_cmd(robot: RobotArgs, learner: LearnerArg, trials: usize) -> Result<ExitCode, Failure> {
    let life = lifetime_of(&robot)?;
    if trials == 0 {
        return Err(config(anyhow!("--trials must be at least 1")));
    }
    let inputs = life.spec.inputs();
    let p = lamarck::brain::param_count(inputs);
    let genome = evolve::inheritance::random_genome(
        p,
        &mut seed::rng(seed::derive(robot.seed, 0, 0, seed::Purpose::Genome)),
    );
    let start = Seed {
        genome,
        kind: TrialKind::Initial,
        source: None,
    };
    let learn_seed = seed::derive(robot.seed, 0, 0, seed::Purpose::Learning);
    let mut l: Box<dyn Learner> = match learner {
        LearnerArg::Bo => Box::new(
            learn::bo::BoLearner::new(
                learn::bo::BoConfig {
                    trials,
                    ..Default::default()
                },
                p,
                vec![start],
                learn_seed,
            )
            .map_err(config)?,
        ),
        LearnerArg::Rl => Box::new(learn::ddpg::DdpgLearner::new(
            learn::ddpg::DdpgConfig {
                episodes: trials,
                ..Default::default()
            },
            life.body.actuators().len(),
            inputs,
            start,
            learn_seed,
        )),
    };
    let t0 = Instant::now();
    while let Some(trial) = l.ask() {
        let f = l.evaluate(&trial, &life);
        l.tell(f);
        println!(
            "trial {:>3}  {:<9}  {f:>10.4}",
            trial.index,
            trial.kind.as_str()
        );
    }
    let best = l.best().expect("at least one trial");
    println!(
        "best: trial {} fitness {:.4} ({:.1} s)",
        best.index,
        best.fitness.unwrap_or(f64::NAN),
        t0.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

fn bench(json: bool, only: Vec<String>) -> Result<ExitCode, Failure> {
    let groups = if only.is_empty() {
        vec![
            "world".to_string(),
            "bo".into(),
            "ddpg".into(),
            "lifetime".into(),
        ]
    } else {
        only
    };
    let mut out = serde_json::Map::new();
    for g in &groups {
        if !json {
            eprintln!("measuring {g} ...");
        }
        let v = lamarck::bench::group(g).map_err(|e| config(anyhow!(e)))?;
        if !json {
            println!("{g}: {}", serde_json::to_string_pretty(&v)?);
        }
        out.insert(g.clone(), v);
    }
    if json {
        println!("{}", serde_json::Value::Object(out));
    }
    Ok(ExitCode::SUCCESS)
}

fn tasks_cmd(paths: Vec<PathBuf>) -> Result<ExitCode, Failure> {
    let mut total = 0;
    for path in &paths {
        let s = Scenario::load(path).map_err(config)?;
        println!("# {} ({})", path.display(), s.name);
        for t in s.tasks() {
            println!(
                "{:>4}  {:<36} repetition {:>3}  seed {}",
                t.index,
                t.condition.name(),
                t.repetition,
                t.seed
            );
        }
        println!(
            "# array size {}: sbatch --array=0-{} (one task per run)",
            s.tasks().len(),
            s.tasks().len() - 1
        );
        total += s.tasks().len();
    }
    if paths.len() > 1 {
        println!("# {total} tasks in all");
    }
    Ok(ExitCode::SUCCESS)
}

fn threads_or_default(threads: Option<usize>) -> Result<usize, Failure> {
    match threads {
        Some(0) => Err(config(anyhow!("--threads must be at least 1"))),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)),
    }
}

fn run_scenario(
    scenario: Scenario,
    tasks: Vec<Task>,
    db: &Path,
    threads: Option<usize>,
) -> Result<ExitCode, Failure> {
    let threads = threads_or_default(threads)?;
    let rt = runtime()?;
    rt.block_on(async move {
        let lineage = Lineage::open(db).await.map_err(failure)?;
        lineage.check_scenario(&scenario).await.map_err(failure)?;
        drive(lineage, scenario, tasks, db, threads).await
    })
}

fn resume(db: &Path, threads: Option<usize>) -> Result<ExitCode, Failure> {
    let threads = threads_or_default(threads)?;
    let rt = runtime()?;
    rt.block_on(async move {
        if !db.exists() {
            return Err(config(anyhow!(
                "database {} does not exist; start a run with `lamarck run SCENARIO --db {}`",
                db.display(),
                db.display()
            )));
        }
        let lineage = Lineage::open(db).await.map_err(failure)?;
        let (scenario, tasks) = lineage.unfinished().await.map_err(failure)?;
        drive(lineage, scenario, tasks, db, threads).await
    })
}

async fn drive(
    lineage: Lineage,
    scenario: Scenario,
    tasks: Vec<Task>,
    db: &Path,
    threads: usize,
) -> Result<ExitCode, Failure> {
    let cancel = Arc::new(AtomicBool::new(false));
    let progress = Arc::new(Progress::default());
    let signals = tokio::spawn(watch_signals(cancel.clone()));
    let ticker = tokio::spawn(show_progress(progress.clone(), cancel.clone()));
    let t0 = Instant::now();
    let n_tasks = tasks.len();
    let scenario = Arc::new(scenario);
    let outcome = evolve::run_tasks(
        scenario.clone(),
        tasks,
        lineage.clone(),
        threads,
        cancel.clone(),
        progress.clone(),
    )
    .await;
    ticker.abort();
    signals.abort();
    lineage.flush().await?;
    eprintln!();
    let summary = lineage.status_lines().await;
    lineage.close().await;
    match outcome? {
        Outcome::Finished if progress.robots_total.load(Ordering::Relaxed) == 0 => {
            println!(
                "nothing to do: the {n_tasks} run(s) asked for are already finished in {}",
                db.display()
            );
            for line in summary? {
                println!("{line}");
            }
            Ok(ExitCode::SUCCESS)
        }
        Outcome::Finished => {
            let trials = progress.trials_done.load(Ordering::Relaxed);
            let secs = t0.elapsed().as_secs_f64();
            println!(
                "finished {n_tasks} run(s) of {} in {:.1} s: {} robots, {} trials ({:.1} trials/s) on {threads} thread(s)",
                scenario.name,
                secs,
                progress.robots_done.load(Ordering::Relaxed),
                trials,
                trials as f64 / secs.max(1e-9)
            );
            for line in summary? {
                println!("{line}");
            }
            println!("database: {}", db.display());
            Ok(ExitCode::SUCCESS)
        }
        Outcome::Interrupted => {
            eprintln!(
                "interrupted: every finished robot is stored. Resume with:\n  lamarck resume --db {}",
                db.display()
            );
            Ok(ExitCode::from(130))
        }
    }
}

/// Ctrl-C and SIGTERM (SLURM pre-emption) set the cancel flag; robots stop between trials.
async fn watch_signals(cancel: Arc<AtomicBool>) {
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .expect("installing a SIGTERM handler");
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = term.recv() => {}
    }
    eprintln!("\nstopping: finishing the store, unfinished robots will be re-run on resume ...");
    cancel.store(true, Ordering::Relaxed);
}

async fn show_progress(p: Arc<Progress>, cancel: Arc<AtomicBool>) {
    let tty = std::io::stderr().is_terminal();
    let every = if tty {
        Duration::from_millis(500)
    } else {
        Duration::from_secs(30)
    };
    let t0 = Instant::now();
    loop {
        tokio::time::sleep(every).await;
        if cancel.load(Ordering::Relaxed) {
            return;
        }
        let done = p.robots_done.load(Ordering::Relaxed);
        let skipped = p.robots_skipped.load(Ordering::Relaxed);
        let total = p.robots_total.load(Ordering::Relaxed);
        let trials = p.trials_done.load(Ordering::Relaxed);
        let secs = t0.elapsed().as_secs_f64();
        let left = total.saturating_sub(done + skipped);
        let eta = if done > 0 {
            format!("{:.0} s", secs / done as f64 * left as f64)
        } else {
            "?".into()
        };
        let line = format!(
            "generations done {} | robots {}/{} | {:.1} trials/s | ETA {}",
            p.generations_done.load(Ordering::Relaxed),
            done + skipped,
            total,
            trials as f64 / secs.max(1e-9),
            eta
        );
        if tty {
            eprint!("\r{line}   ");
        } else {
            eprintln!("{line}");
        }
    }
}

fn status(db: &Path, check: bool) -> Result<ExitCode, Failure> {
    runtime()?.block_on(async {
        let lineage = Lineage::open_read_only(db).await.map_err(failure)?;
        for line in lineage.status_lines().await? {
            println!("{line}");
        }
        if check {
            lineage.store().quick_check().await.map_err(failure)?;
            println!("integrity: ok (PRAGMA quick_check scanned the whole file)");
        }
        Ok(ExitCode::SUCCESS)
    })
}

fn lineage_cmd(db: &Path, robot: i64) -> Result<ExitCode, Failure> {
    runtime()?.block_on(async {
        let lineage = Lineage::open_read_only(db).await.map_err(failure)?;
        let lines = lineage.lineage_lines(robot).await?;
        if lines.is_empty() {
            return Err(config(anyhow!(
                "{}: there is no robot with id {robot}",
                db.display()
            )));
        }
        for line in lines {
            println!("{line}");
        }
        Ok(ExitCode::SUCCESS)
    })
}

fn export(db: &Path, _format: FormatArg, out: Option<PathBuf>) -> Result<ExitCode, Failure> {
    runtime()?.block_on(async {
        let lineage = Lineage::open_read_only(db).await.map_err(failure)?;
        let csv = lineage.export_csv().await?;
        match out {
            Some(path) => std::fs::write(&path, csv)
                .with_context(|| format!("cannot write {}", path.display()))?,
            None => print!("{csv}"),
        }
        Ok(ExitCode::SUCCESS)
    })
}
