//! `lamarck calibrate`: lifetime learning measured as the authors' code was measured in EvoGym
//! (`../shared/calibration/README.md`, docs/CALIBRATION.md), per body and learner over seeds.
//!
//! Seed `s` is the lifetime `lamarck learn --seed s` runs (its random start genome and its
//! learning stream), so any row of the table can be looked at trial by trial with
//! `lamarck learn --seed s --plain`.

use super::common::{check_output, print_lines, runtime, threads_or_default, write_output};
use super::robot::{BudgetArgs, WorldArgs, random_genome};
use lamarck::evolve::ComputePool;
use lamarck::learn::calibrate::{self, CHECKPOINTS, MeanSe, Measured, RlGain};
use lamarck::learn::{Seed, TrialKind};
use lamarck::report::percentile;
use lamarck::scenario::LearnerKind;
use lamarck::seed;
use std::path::PathBuf;
use std::process::ExitCode;

use super::exit::usage;

/// The walker of the calibration (three horizontal actuators on two rigid legs) and the body
/// on which lamarck's BO found nothing (issue 23): the default bodies.
const DEFAULT_BODIES: &str = "00000/00000/03330/01010/01010,00300/01330/11111/01010/01010";

/// `lamarck calibrate`'s arguments.
#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// The world, goal, sensor, steps and reading.
    #[command(flatten)]
    world: WorldArgs,
    /// Bodies, comma-separated, in text form.
    #[arg(long, default_value = DEFAULT_BODIES)]
    bodies: String,
    /// Seeds 1..=N (seed s is `lamarck learn --seed s`).
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Learners to measure, comma-separated: bo, rl.
    #[arg(long, default_value = "bo,rl", value_delimiter = ',')]
    learners: Vec<String>,
    #[command(flatten)]
    budget: BudgetArgs,
    /// Lifetimes run at once [default: every core].
    #[arg(long)]
    threads: Option<usize>,
    /// Also write every lifetime (trials, plain fitness) as JSON lines to this file.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// One row of the table: a lifetime of one learner on one body from one seed.
#[derive(serde::Serialize)]
struct Row {
    body: String,
    learner: &'static str,
    seed: u64,
    measured: Measured,
}

pub fn calibrate(a: CalibrateArgs) -> anyhow::Result<ExitCode> {
    if a.seeds == 0 {
        return Err(usage("--seeds must be at least 1"));
    }
    let threads = threads_or_default(a.threads)?;
    if let Some(path) = &a.out {
        check_output("--out", path)?;
    }
    let mut kinds = Vec::new();
    for l in &a.learners {
        let kind = match l.as_str() {
            "bo" => LearnerKind::Bo,
            "rl" => LearnerKind::Rl,
            other => return Err(usage(format!("--learners: {other} is not bo or rl"))),
        };
        if kinds.contains(&kind) {
            return Err(usage(format!("--learners: {l} is given twice")));
        }
        kinds.push(kind);
    }
    if a.budget.lr.is_some() && !kinds.contains(&LearnerKind::Rl) {
        return Err(usage(
            "--lr is DDPG's learning rate, and --learners has no rl; BO has none",
        ));
    }
    let bodies: Vec<&str> = a.bodies.split(',').map(str::trim).collect();
    let mut jobs = Vec::new();
    let mut keys = Vec::new();
    for &kind in &kinds {
        for body in &bodies {
            for s in 1..=a.seeds {
                let setting = a.world.setting_for("--bodies", body, s)?;
                // --lr is DDPG's; the BO lifetimes beside it keep their budget only.
                let budget = match kind {
                    LearnerKind::Bo => BudgetArgs {
                        trials: a.budget.trials,
                        lr: None,
                    },
                    LearnerKind::Rl => BudgetArgs {
                        trials: a.budget.trials,
                        lr: a.budget.lr,
                    },
                };
                let spec = setting.learner(kind, &budget)?;
                let life = setting.life;
                let p = lamarck::brain::param_count(life.spec.inputs());
                let start = Seed {
                    genome: random_genome(s, p),
                    kind: TrialKind::Initial,
                    source: None,
                };
                let learn_seed = seed::derive(s, 0, 0, seed::Purpose::Learning);
                keys.push((body.to_string(), kind, s));
                jobs.push(move || calibrate::measure(&spec, &life, start, learn_seed));
            }
        }
    }
    let pool = ComputePool::new(threads, Default::default());
    let results = runtime()?.block_on(pool.run_all(jobs))?;
    let mut rows = Vec::new();
    for ((body, kind, seed), r) in keys.into_iter().zip(results) {
        rows.push(Row {
            body,
            learner: name(kind),
            seed,
            measured: r?,
        });
    }
    if let Some(path) = &a.out {
        let mut text = String::new();
        for r in &rows {
            text.push_str(&serde_json::to_string(r)?);
            text.push('\n');
        }
        write_output("--out", path, text)?;
    }
    print_lines(table(&rows, &kinds, &bodies))?;
    Ok(ExitCode::SUCCESS)
}

fn name(kind: LearnerKind) -> &'static str {
    match kind {
        LearnerKind::Bo => "bo",
        LearnerKind::Rl => "rl",
    }
}

/// The printed table: per learner and body, a line per seed, then the summary.
fn table(rows: &[Row], kinds: &[LearnerKind], bodies: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    for &kind in kinds {
        for body in bodies {
            let group: Vec<&Row> = rows
                .iter()
                .filter(|r| r.learner == name(kind) && r.body == *body)
                .collect();
            out.push(format!("## {} on {body}", name(kind).to_uppercase()));
            let checkpoints = CHECKPOINTS.map(|n| format!("best@{n:<2}")).join("  ");
            let gains: Vec<RlGain> = group
                .iter()
                .filter_map(|r| RlGain::of(&r.measured))
                .collect();
            let rl = kind == LearnerKind::Rl && gains.len() == group.len();
            if rl {
                out.push(format!(
                    "seed  start-plain       gain  best-episode  {checkpoints}"
                ));
            } else {
                out.push(format!("seed  start-plain  {checkpoints}"));
            }
            for (i, r) in group.iter().enumerate() {
                let best = CHECKPOINTS
                    .map(|n| format!("{:>7.3}", calibrate::best_so_far(&r.measured.trials, n)))
                    .join("  ");
                if rl {
                    let g = gains[i];
                    out.push(format!(
                        "{:>4}  {:>11.3}  {:>+9.3}  {:>12.3}  {best}",
                        r.seed, g.start, g.gain, g.best_episode
                    ));
                } else {
                    out.push(format!(
                        "{:>4}  {:>11.3}  {best}",
                        r.seed, r.measured.plain[0]
                    ));
                }
            }
            let medians = CHECKPOINTS
                .map(|n| {
                    let mut xs: Vec<f64> = group
                        .iter()
                        .map(|r| calibrate::best_so_far(&r.measured.trials, n))
                        .collect();
                    xs.sort_by(f64::total_cmp);
                    format!("{:.3}", percentile(&xs, 0.5))
                })
                .join(" / ");
            let mut last: Vec<f64> = group
                .iter()
                .map(|r| calibrate::best_so_far(&r.measured.trials, usize::MAX))
                .collect();
            last.sort_by(f64::total_cmp);
            out.push(format!(
                "median best after {}: {medians} (IQR of the best of all: {:.3}-{:.3})",
                CHECKPOINTS.map(|n| n.to_string()).join(" / "),
                percentile(&last, 0.25),
                percentile(&last, 0.75)
            ));
            if rl {
                let g = MeanSe::of(&gains.iter().map(|g| g.gain).collect::<Vec<_>>());
                out.push(format!(
                    "plain-fitness gain (start actors of the last {} learning episodes minus the start's): {:+.3} ± {:.3} SE, {} of {} seeds positive",
                    calibrate::GAIN_WINDOW,
                    g.mean,
                    g.se,
                    g.positive,
                    g.n
                ));
            }
            out.push(String::new());
        }
    }
    out
}
