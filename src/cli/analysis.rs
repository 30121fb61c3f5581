//! The commands that analyse finished databases: `report`, `compare`, `audit`, `fixed-robots`,
//! `replay`.

use super::common::{print, refuse_repeated, runtime, threads_or_default, write_output};
use lamarck::report::Smoothing;
use lamarck::report::{
    AuditConfig, FixedConfig, ReplayConfig, ReplayOutput, ReportConfig, ReportError, TrialChoice,
};
use std::path::PathBuf;
use std::process::ExitCode;

/// The databases and final generations that `compare` compares and `audit` audits: one
/// declaration, so the two commands read the same runs the same way.
#[derive(clap::Args)]
pub struct FinalGenerations {
    /// Run databases (several: one per environment or per task).
    #[arg(long, required = true, num_args = 1..)]
    db: Vec<PathBuf>,
    /// How many final generations each run's value averages (at least 1).
    #[arg(long, default_value_t = 3, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=100_000))]
    last: usize,
}

/// `lamarck compare`'s arguments.
#[derive(clap::Args)]
pub struct CompareArgs {
    #[command(flatten)]
    runs: FinalGenerations,
    /// Compare before-learning fitness instead of fitness (`--measure before`).
    #[arg(long, conflicts_with = "measure")]
    before: bool,
    /// What each run's value measures: `fitness`; `before` (the stored before-learning
    /// fitness: Lamarckian BO's best inherited trial against Darwinian's trial 0, unequal by
    /// construction); `before-trial0` (every robot's trial 0, one evaluation each: Lamarckian's
    /// first inherited trial against Darwinian's own genome).
    #[arg(long, value_enum, default_value_t = MeasureArg::Fitness)]
    measure: MeasureArg,
    /// One value per goal direction: each run's last `--last` generations with the goal at +x,
    /// and those with it at -x, compared separately (bidirectional environments).
    #[arg(long)]
    by_goal: bool,
    /// Also write every run's value that the tests used to this CSV (run, condition,
    /// environment, measure, goals, generations averaged, value), which `lamarck recompute`
    /// reads back.
    #[arg(long = "runs", value_name = "FILE")]
    runs_csv: Option<PathBuf>,
    /// Print CSV (full precision) instead of the aligned table.
    #[arg(long)]
    csv: bool,
}

/// `--measure` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum MeasureArg {
    /// The population's mean fitness.
    Fitness,
    /// The stored before-learning fitness.
    Before,
    /// Every robot's trial 0.
    #[value(name = "before-trial0")]
    BeforeTrial0,
}

/// `lamarck recompute`'s arguments.
#[derive(clap::Args)]
pub struct RecomputeArgs {
    /// Runs CSVs written by `compare --runs`: their comparisons are recomputed and printed as
    /// `compare` prints them.
    #[arg(long, num_args = 1..)]
    runs: Vec<PathBuf>,
    /// A declared-tests CSV (docs/REPLICATION.md, "Recomputing the numbers"): every test's p
    /// from its runs CSV or its reported U and n, the Holm values per family and Stouffer's
    /// combined verdict per finding, each checked against the reported value it carries.
    #[arg(long)]
    tests: Option<PathBuf>,
    /// With --tests: also combine, per finding, these samples alone (comma-separated sample
    /// names of the file, e.g. one reading's samples across experiments).
    #[arg(long, requires = "tests", value_delimiter = ',')]
    samples: Vec<String>,
    /// Print CSV (full precision) instead of the aligned table.
    #[arg(long)]
    csv: bool,
}

/// `lamarck audit`'s arguments.
#[derive(clap::Args)]
pub struct AuditArgs {
    #[command(flatten)]
    runs: FinalGenerations,
    /// Compute threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Audit each robot's before-learning trial and compare before-learning fitness (as
    /// `compare --before`) instead of its best trial and fitness.
    #[arg(long)]
    before: bool,
}

/// `lamarck report`'s arguments.
#[derive(clap::Args)]
pub struct ReportArgs {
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
    /// Which centred window smooths the curves: `centred-2xw` (a window of w generations,
    /// the outermost two at half weight when w is even), `authors` (the authors' plotting
    /// code: the unweighted mean of 2·⌊w/2⌋ + 1 generations, truncated at the ends) or `none`
    /// (each generation's own median and band; a window moves the first and last points).
    #[arg(long, value_enum, default_value_t = SmoothingArg::Centred2xw)]
    smoothing: SmoothingArg,
}

/// `--smoothing` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum SmoothingArg {
    /// Lamarck's centred "2×w" moving average.
    #[value(name = "centred-2xw")]
    Centred2xw,
    /// The authors' `analysis/baseline_plot.py: smooth`.
    Authors,
    /// No smoothing: each generation's own values.
    None,
}

/// `lamarck fixed-robots`'s arguments.
#[derive(clap::Args)]
pub struct FixedRobotsArgs {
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
}

/// `lamarck replay`'s arguments.
#[derive(clap::Args)]
pub struct ReplayArgs {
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
}

pub fn compare(a: CompareArgs) -> anyhow::Result<ExitCode> {
    use lamarck::report::compare::{self as cmp, Measure};
    let measure = match (a.before, a.measure) {
        (true, _) | (false, MeasureArg::Before) => Measure::Before,
        (false, MeasureArg::Fitness) => Measure::Fitness,
        (false, MeasureArg::BeforeTrial0) => Measure::BeforeTrial0,
    };
    let options = cmp::Options {
        last: a.runs.last,
        measure,
        by_goal: a.by_goal,
    };
    let (values, notes) = runtime()?.block_on(cmp::run_values(&a.runs.db, options))?;
    for n in &notes {
        eprintln!("note: {n}");
    }
    let runs: Vec<cmp::ConditionRuns> = cmp::group(&values).into_iter().map(|(_, c)| c).collect();
    // Split by goal, a run has about half its generations of each goal: not worth a note.
    for c in runs
        .iter()
        .filter(|c| c.shortest < a.runs.last && !a.by_goal)
    {
        eprintln!(
            "note: --last {} is more than the {} generations of {}'s runs; its values average \
             whole runs",
            a.runs.last, c.shortest, c.condition
        );
    }
    if let Some(path) = &a.runs_csv {
        write_output("--runs", path, cmp::runs_csv(&values))?;
    }
    let comparisons = cmp::compare(&runs);
    // Writing the runs CSV of one task's database (one condition) is the usual reason for
    // no pair: no note then.
    if comparisons.is_empty() && a.runs_csv.is_none() {
        eprintln!("note: {}", NOTHING_TO_COMPARE);
    }
    match a.csv {
        true => print(cmp::csv(&comparisons))?,
        false => print(cmp::table(&comparisons))?,
    }
    Ok(ExitCode::SUCCESS)
}

/// Said when no environment has two conditions: the table would be its header alone.
const NOTHING_TO_COMPARE: &str =
    "no environment has runs of two conditions, so there is no pair to compare";

pub fn recompute(a: RecomputeArgs) -> anyhow::Result<ExitCode> {
    use lamarck::report::{compare as cmp, recompute as re};
    if a.runs.is_empty() && a.tests.is_none() {
        return Err(ReportError::Usage(
            "give runs CSVs (--runs FILE...), a declared-tests CSV (--tests FILE), or both".into(),
        )
        .into());
    }
    if !a.runs.is_empty() {
        refuse_repeated("--runs", &a.runs)?;
        let comparisons = re::comparisons(&re::read_runs(&a.runs)?);
        if comparisons.is_empty() {
            eprintln!("note: {}", NOTHING_TO_COMPARE);
        }
        let mut last = None;
        for (measure, c) in comparisons {
            let one = std::slice::from_ref(&c);
            let text = match a.csv {
                true if last.is_none() => cmp::csv(one),
                true => cmp::csv(one)
                    .lines()
                    .skip(1)
                    .map(|l| format!("{l}\n"))
                    .collect(),
                false if last == Some(measure) => cmp::table(one)
                    .lines()
                    .skip(1)
                    .map(|l| format!("{l}\n"))
                    .collect(),
                false => format!("{}:\n{}", measure.describe(), cmp::table(one)),
            };
            print(text)?;
            last = Some(measure);
        }
    }
    if let Some(tests) = &a.tests {
        let mut r = re::recompute_tests(tests)?;
        if !a.samples.is_empty() {
            r.name_samples(&a.samples)?;
        }
        match a.csv {
            true => print(format!("{}\n{}", re::tests_csv(&r), re::verdicts_csv(&r)))?,
            false => print(r.to_string())?,
        }
        let bad = r.mismatches();
        if !bad.is_empty() {
            return Err(ReportError::Data(format!(
                "{}: {} reported numbers differ from their recomputation: {}",
                tests.display(),
                bad.len(),
                bad.join("; ")
            ))
            .into());
        }
    }
    Ok(ExitCode::SUCCESS)
}

pub fn audit(a: AuditArgs) -> anyhow::Result<ExitCode> {
    let cfg = AuditConfig {
        dbs: a.runs.db,
        last: a.runs.last,
        threads: threads_or_default(a.threads)?,
        before: a.before,
    };
    print_summary(lamarck::report::audit(&cfg))
}

pub fn report(a: ReportArgs) -> anyhow::Result<ExitCode> {
    let cfg = ReportConfig {
        window_rugged: a.window_rugged,
        window_bidirectional: a.window_bidirectional,
        smoothing: match a.smoothing {
            SmoothingArg::Centred2xw => Smoothing::Centred2xw,
            SmoothingArg::Authors => Smoothing::Authors,
            SmoothingArg::None => Smoothing::None,
        },
        ..ReportConfig::new(a.dbs, a.out)
    };
    print_summary(lamarck::report::report(&cfg))
}

pub fn fixed_robots(a: FixedRobotsArgs) -> anyhow::Result<ExitCode> {
    let cfg = FixedConfig {
        db: a.db,
        bodies: a.bodies,
        genomes: a.genomes,
        seed: a.seed,
        condition: a.condition,
        out: a.out,
        threads: threads_or_default(a.threads)?,
    };
    print_summary(lamarck::report::fixed_robots(&cfg))
}

pub fn replay(a: ReplayArgs) -> anyhow::Result<ExitCode> {
    let output = match (a.out, a.frames) {
        (_, Some(dir)) => ReplayOutput::Frames(dir),
        (Some(path), None) => ReplayOutput::from_path(&path)?,
        (None, None) => unreachable!("clap requires --out or --frames"),
    };
    let cfg = ReplayConfig {
        db: a.db,
        robot: a.robot,
        trial: a.trial.map_or(TrialChoice::Best, TrialChoice::Index),
        output,
        every: a.every,
        size: (a.width, a.height),
    };
    print_summary(lamarck::report::replay(&cfg))
}

/// Runs one of the report commands to its end and prints its summary.
fn print_summary<S: std::fmt::Display>(
    job: impl std::future::Future<Output = Result<S, ReportError>>,
) -> anyhow::Result<ExitCode> {
    let summary = runtime()?.block_on(job)?;
    print(summary)?;
    Ok(ExitCode::SUCCESS)
}
