//! `lamarck report`: the study's curves (SPEC §7, the paper's fig:rugged, fig:bidirectional
//! and fig:before-learning) from one or more lineage databases.
//!
//! # What is computed
//! - Per run and finished generation: the population's mean fitness (`generations.mean_fitness`,
//!   the mean over the generation's robots), and the mean before-learning fitness
//!   (`generations.mean_before_fitness`, the mean of `robots.before_fitness`). Only finished
//!   generations count, from 0 up to the first unfinished one: a generation still running has a
//!   biased mean (its robots finish in no particular order).
//! - Runs are grouped by condition name (`runs.condition`) across all the databases given, so
//!   the databases of a job array (one task each) report together. The same run (scenario hash,
//!   condition, repetition) found twice is an error, since counting it twice would move the
//!   median.
//! - Per condition and generation, across the runs that reached that generation: the median
//!   and the 25th and 75th percentiles ([`super::stats`], linear interpolation between order
//!   statistics), then each of the three series smoothed over generations with a centred
//!   moving window ([`super::stats::smooth_with`]): 4 generations on rugged terrain, 2 on
//!   bidirectional (the paper's captions; configurable).
//!
//! # What is written (to `--out`)
//! - `fitness-ENV.svg|png` for every environment `ENV` (e.g. `rugged-c10`, `bidirectional`,
//!   `bidirectional-sensor`): one line per condition (colour per learner: BO black, RL blue;
//!   Darwinian dashed, Lamarckian solid) with its interquartile band.
//! - `before-learning-ENV.svg|png`: the same for before-learning fitness, Lamarckian conditions
//!   only (a Darwinian robot's before-learning fitness is its unlearned genome's).
//! - `fitness-rugged-all.svg|png` and `fitness-bidirectional-all.svg|png` when a family has
//!   several environments: one panel per environment, stacked (the paper's fig:rugged and
//!   fig:bidirectional).
//! - `before-learning-bidirectional-both.svg|png` when both bidirectional environments are
//!   present: the paper's fig:before-learning (without sensor dotted, with sensor dash-dotted).
//! - `report.csv`: every plotted number, one row per (environment, condition, series,
//!   generation): runs, raw median/q25/q75 and their smoothed values.

use super::chart::{Chart, ChartLine, Dash, LinePoint, Panel, write_chart};
use super::stats::{Band, Smoothing, smooth_with};
use super::{ReportError, csv_num, ensure_dir, open_all};
use crate::scenario::{Condition, EnvironmentKind, Inheritance, LearnerKind};
use plotters::style::RGBColor;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Options of `lamarck report`.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportConfig {
    /// Lineage databases; runs are grouped by condition across all of them.
    pub dbs: Vec<PathBuf>,
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// Smoothing window on rugged terrain, generations (paper: 4).
    pub window_rugged: usize,
    /// Smoothing window on bidirectional ground, generations (paper: 2).
    pub window_bidirectional: usize,
    /// Which centred window (lamarck's "2×w" average, or the authors' plotting code's).
    pub smoothing: Smoothing,
}

impl ReportConfig {
    /// The paper's windows for the given databases and folder.
    pub fn new(dbs: Vec<PathBuf>, out: PathBuf) -> ReportConfig {
        ReportConfig {
            dbs,
            out,
            window_rugged: 4,
            window_bidirectional: 2,
            smoothing: Smoothing::Centred2xw,
        }
    }
}

/// One run's per-generation population means.
#[derive(Clone, Debug, PartialEq)]
pub struct RunCurve {
    /// The database it came from.
    pub db: PathBuf,
    /// Its id there.
    pub run_id: i64,
    /// Its scenario's hash (with condition and repetition: the run's identity).
    pub scenario_hash: String,
    /// Its condition.
    pub condition: Condition,
    /// Its repetition.
    pub repetition: u32,
    /// Generations it was planned to run (finished when `mean` has them all).
    pub generations: u32,
    /// Mean fitness of each finished generation, from generation 0.
    pub mean: Vec<f64>,
    /// Mean before-learning fitness of the same generations (`None` where absent).
    pub before: Vec<Option<f64>>,
}

/// Which quantity a series shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum SeriesKind {
    /// Mean population fitness (after learning).
    Fitness,
    /// Mean before-learning fitness.
    BeforeLearning,
}

impl SeriesKind {
    /// The name in the CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            SeriesKind::Fitness => "fitness",
            SeriesKind::BeforeLearning => "before_learning",
        }
    }
}

/// One generation of a series.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeriesPoint {
    /// Generation.
    pub generation: u32,
    /// Runs that have a value at this generation.
    pub runs: usize,
    /// Median and band across those runs.
    pub raw: Band,
    /// The same, each smoothed over generations.
    pub smoothed: Band,
}

/// One plotted curve: a condition's quantity over generations.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Environment name, e.g. `rugged-c10`.
    pub environment: String,
    /// Condition name, e.g. `bo-lamarckian-rugged-c10`.
    pub condition: String,
    /// What it shows.
    pub kind: SeriesKind,
    /// Smoothing window, generations.
    pub window: usize,
    /// Which centred window smoothed it.
    pub smoothing: Smoothing,
    /// Runs of the condition.
    pub runs: usize,
    /// One point per generation, from 0.
    pub points: Vec<SeriesPoint>,
}

/// What `report` did.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportSummary {
    /// Runs used.
    pub runs: usize,
    /// Every series plotted (and written to the CSV).
    pub series: Vec<Series>,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Things the user should know (runs skipped, and why).
    pub notes: Vec<String>,
}

impl std::fmt::Display for ReportSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for n in &self.notes {
            writeln!(f, "note: {n}")?;
        }
        writeln!(f, "{} runs, {} series:", self.runs, self.series.len())?;
        for s in &self.series {
            writeln!(
                f,
                "  {:<36} {:<15} {:>3} runs, {:>4} generations, window {}{}",
                s.condition,
                s.kind.as_str(),
                s.runs,
                s.points.len(),
                s.window,
                match s.smoothing {
                    Smoothing::Centred2xw => "",
                    Smoothing::Authors => " (authors' smoothing)",
                    Smoothing::None => " (not smoothed)",
                }
            )?;
        }
        for p in &self.files {
            writeln!(f, "wrote {}", p.display())?;
        }
        Ok(())
    }
}

/// Reads every run's curves from the databases. Runs without a finished generation are
/// skipped with a note.
pub async fn load_curves(dbs: &[PathBuf]) -> Result<(Vec<RunCurve>, Vec<String>), ReportError> {
    curves_of(&open_all(dbs).await?, dbs).await
}

/// [`load_curves`] of databases already open (`stores[i]` is `dbs[i]`), for a caller that goes
/// on reading them (`lamarck audit`).
pub(crate) async fn curves_of(
    stores: &[crate::store::Store],
    dbs: &[PathBuf],
) -> Result<(Vec<RunCurve>, Vec<String>), ReportError> {
    if dbs.is_empty() {
        return Err(ReportError::Usage(
            "give at least one database: --db FILE (repeat it for several)".into(),
        ));
    }
    let mut curves: Vec<RunCurve> = Vec::new();
    let mut notes = Vec::new();
    for (store, db) in stores.iter().zip(dbs) {
        for run in store.runs().await? {
            let condition = store.condition(&run)?;
            if let Some(other) = curves.iter().find(|c| {
                c.scenario_hash == run.run.scenario_hash
                    && c.condition.name() == condition.name()
                    && c.repetition == run.run.repetition
            }) {
                return Err(ReportError::Usage(format!(
                    "run {} repetition {} of scenario {} is in both {} (run {}) and {} (run {}); \
                     give each database once",
                    condition.name(),
                    run.run.repetition,
                    run.run.scenario_hash,
                    other.db.display(),
                    other.run_id,
                    db.display(),
                    run.id
                )));
            }
            let (mean, before): (Vec<f64>, Vec<Option<f64>>) = store
                .finished_generations(run.id)
                .await?
                .iter()
                .filter_map(|g| g.stats)
                .map(|s| (s.mean, s.mean_before))
                .unzip();
            if mean.is_empty() {
                notes.push(format!(
                    "{}: run {} ({} repetition {}) has no finished generation; skipped",
                    db.display(),
                    run.id,
                    condition.name(),
                    run.run.repetition
                ));
                continue;
            }
            curves.push(RunCurve {
                db: db.clone(),
                run_id: run.id,
                scenario_hash: run.run.scenario_hash.clone(),
                condition,
                repetition: run.run.repetition,
                generations: run.run.generations,
                mean,
                before,
            });
        }
    }
    Ok((curves, notes))
}

/// Median and band per generation across `runs` (each a per-generation series, `None` where a
/// run has no value), then smoothed with `smoothing`'s centred window of `window` generations.
/// The series runs from generation 0 to the last generation any run has a value for; a
/// generation where no run has one ends it.
pub fn series_points(
    runs: &[Vec<Option<f64>>],
    window: usize,
    smoothing: Smoothing,
) -> Vec<SeriesPoint> {
    let len = runs.iter().map(Vec::len).max().unwrap_or(0);
    let mut raw: Vec<(usize, Band)> = Vec::with_capacity(len);
    for g in 0..len {
        let values: Vec<f64> = runs
            .iter()
            .filter_map(|r| r.get(g).copied().flatten())
            .filter(|v| !v.is_nan())
            .collect();
        if values.is_empty() {
            break;
        }
        raw.push((values.len(), Band::of(&values)));
    }
    let pick = |f: fn(&Band) -> f64| {
        smooth_with(
            &raw.iter().map(|(_, b)| f(b)).collect::<Vec<_>>(),
            window,
            smoothing,
        )
    };
    let (m, lo, hi) = (pick(|b| b.median), pick(|b| b.q25), pick(|b| b.q75));
    raw.iter()
        .enumerate()
        .map(|(g, &(n, b))| SeriesPoint {
            generation: g as u32,
            runs: n,
            raw: b,
            smoothed: Band {
                median: m[g],
                q25: lo[g],
                q75: hi[g],
            },
        })
        .collect()
}

/// "1 run", "3 runs": a legend's run count.
pub fn runs_text(n: usize) -> String {
    if n == 1 {
        "1 run".into()
    } else {
        format!("{n} runs")
    }
}

/// Display name of a condition's learner and inheritance, as in the paper's legends.
pub fn condition_label(c: &Condition) -> String {
    let l = match c.learner {
        LearnerKind::Bo => "BO",
        LearnerKind::Rl => "RL",
    };
    let i = match c.inheritance {
        Inheritance::Darwinian => "Darwinian",
        Inheritance::Lamarckian => "Lamarckian",
    };
    format!("{l}-{i}")
}

/// Display title of an environment.
pub fn environment_title(c: &Condition) -> String {
    match c.environment {
        EnvironmentKind::Rugged => format!(
            "Rugged terrain, {} % change per generation",
            (c.change * 100.0).round() as i64
        ),
        EnvironmentKind::Bidirectional => "Bidirectional, without direction sensor".into(),
        EnvironmentKind::BidirectionalSensor => "Bidirectional, with direction sensor".into(),
    }
}

/// The paper's colour of a learner: BO black, RL blue.
pub fn learner_colour(l: LearnerKind) -> RGBColor {
    match l {
        LearnerKind::Bo => RGBColor(0, 0, 0),
        LearnerKind::Rl => RGBColor(0, 60, 255),
    }
}

/// The paper's line style of an inheritance: Darwinian dashed, Lamarckian solid.
pub fn inheritance_dash(i: Inheritance) -> Dash {
    match i {
        Inheritance::Darwinian => Dash::Dashed,
        Inheritance::Lamarckian => Dash::Solid,
    }
}

fn sort_key(c: &Condition) -> (u8, i64, u8, u8) {
    let env = match c.environment {
        EnvironmentKind::Rugged => 0,
        EnvironmentKind::Bidirectional => 1,
        EnvironmentKind::BidirectionalSensor => 2,
    };
    (
        env,
        (c.change * 1e6).round() as i64,
        (c.learner == LearnerKind::Rl) as u8,
        (c.inheritance == Inheritance::Lamarckian) as u8,
    )
}

/// Builds every series from run curves: the fitness of every condition, and the
/// before-learning fitness of the Lamarckian ones.
pub fn build_series(curves: &[RunCurve], cfg: &ReportConfig) -> Vec<(Condition, Series)> {
    let mut groups: BTreeMap<String, (Condition, Vec<&RunCurve>)> = BTreeMap::new();
    for c in curves {
        groups
            .entry(c.condition.name())
            .or_insert_with(|| (c.condition.clone(), Vec::new()))
            .1
            .push(c);
    }
    let mut conds: Vec<(Condition, Vec<&RunCurve>)> = groups.into_values().collect();
    conds.sort_by_key(|(c, _)| sort_key(c));
    let mut out = Vec::new();
    for (c, runs) in conds {
        // Not smoothed is a window of one generation, and says so in the CSV.
        let window = match (cfg.smoothing, c.environment) {
            (Smoothing::None, _) => 1,
            (_, EnvironmentKind::Rugged) => cfg.window_rugged,
            _ => cfg.window_bidirectional,
        };
        let mut kinds = vec![SeriesKind::Fitness];
        if c.inheritance == Inheritance::Lamarckian {
            kinds.push(SeriesKind::BeforeLearning);
        }
        for kind in kinds {
            let values: Vec<Vec<Option<f64>>> = runs
                .iter()
                .map(|r| match kind {
                    SeriesKind::Fitness => r.mean.iter().map(|&m| Some(m)).collect(),
                    SeriesKind::BeforeLearning => r.before.clone(),
                })
                .collect();
            let points = series_points(&values, window, cfg.smoothing);
            if points.is_empty() {
                continue;
            }
            out.push((
                c.clone(),
                Series {
                    environment: c.environment_name(),
                    condition: c.name(),
                    kind,
                    window,
                    smoothing: cfg.smoothing,
                    runs: runs.len(),
                    points,
                },
            ));
        }
    }
    out
}

fn line_of(s: &Series, label: String, colour: RGBColor, dash: Dash) -> ChartLine {
    ChartLine {
        label,
        colour,
        dash,
        band: true,
        markers: false,
        points: s
            .points
            .iter()
            .map(|p| LinePoint {
                x: p.generation as f64,
                y: p.smoothed.median,
                lo: p.smoothed.q25,
                hi: p.smoothed.q75,
            })
            .collect(),
    }
}

const X_LABEL: &str = "Generation";
const Y_FITNESS: &str = "Mean population fitness (voxel lengths)";
const Y_BEFORE: &str = "Mean before-learning fitness (voxel lengths)";

/// The chart's notes; `(window, smoothing)` of its series.
fn notes(kind: SeriesKind, (window, smoothing): (usize, Smoothing)) -> Vec<String> {
    let what = match kind {
        SeriesKind::Fitness => "Per run: the population's mean fitness in each generation.",
        SeriesKind::BeforeLearning => {
            "Per run: the population's mean before-learning fitness (the inherited brain, before learning) in each generation."
        }
    };
    vec![
        what.into(),
        match smoothing {
            Smoothing::Centred2xw => format!(
                "Lines: median across runs; bands: 25th-75th percentile; both smoothed with a centred window of {window} generations."
            ),
            Smoothing::Authors => format!(
                "Lines: median across runs; bands: 25th-75th percentile; both smoothed as the authors' plots (window {window}: the unweighted mean of {} generations, centred).",
                2 * (window / 2) + 1
            ),
            Smoothing::None => {
                "Lines: median across runs; bands: 25th-75th percentile; each generation's own, not smoothed.".into()
            }
        },
        "Fitness: distance travelled towards the goal in voxel lengths (0.1 m).".into(),
    ]
}

/// The panel of one environment's `kind` series (and its window and smoothing), if it has any; legend
/// labels carry the run counts when `counts`.
fn env_panel(
    series: &[(Condition, Series)],
    env: &str,
    example: &Condition,
    kind: SeriesKind,
    counts: bool,
) -> Option<(Panel, (usize, Smoothing))> {
    let mine: Vec<&(Condition, Series)> = series
        .iter()
        .filter(|(_, s)| s.environment == env && s.kind == kind)
        .collect();
    let first = &mine.first()?.1;
    let window = (first.window, first.smoothing);
    let lines = mine
        .iter()
        .map(|(c, s)| {
            let label = if counts {
                format!("{} ({})", condition_label(c), runs_text(s.runs))
            } else {
                condition_label(c)
            };
            line_of(
                s,
                label,
                learner_colour(c.learner),
                inheritance_dash(c.inheritance),
            )
        })
        .collect();
    Some((
        Panel {
            title: environment_title(example),
            lines,
        },
        window,
    ))
}

/// The chart of one environment's `kind` series (`fitness-ENV` or `before-learning-ENV`),
/// if it has any: shared by `report`'s files and `serve`'s study page, so both draw the
/// same figure from the same numbers.
pub fn environment_chart(
    series: &[(Condition, Series)],
    env: &str,
    example: &Condition,
    kind: SeriesKind,
) -> Option<Chart> {
    let (panel, window) = env_panel(series, env, example, kind, true)?;
    Some(Chart {
        notes: notes(kind, window),
        x_label: X_LABEL.into(),
        y_label: match kind {
            SeriesKind::Fitness => Y_FITNESS,
            SeriesKind::BeforeLearning => Y_BEFORE,
        }
        .into(),
        x_numbers: true,
        panels: vec![panel],
        columns: 1,
    })
}

/// Writes the figures and CSV of `series` into `out`; returns the files.
pub fn write_report(
    series: &[(Condition, Series)],
    out: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    ensure_dir(out)?;
    let mut files = Vec::new();
    let mut envs: Vec<(String, Condition)> = Vec::new();
    for (c, s) in series {
        if !envs.iter().any(|(e, _)| *e == s.environment) {
            envs.push((s.environment.clone(), c.clone()));
        }
    }
    for (env, example) in &envs {
        for (kind, prefix) in [
            (SeriesKind::Fitness, "fitness"),
            (SeriesKind::BeforeLearning, "before-learning"),
        ] {
            let Some(chart) = environment_chart(series, env, example, kind) else {
                continue;
            };
            files.extend(write_chart(&chart, &out.join(format!("{prefix}-{env}")))?);
        }
    }
    // The paper's fig:rugged and fig:bidirectional: one panel per environment of a family.
    for (family, rugged) in [("rugged", true), ("bidirectional", false)] {
        let panels: Vec<(Panel, (usize, Smoothing))> = envs
            .iter()
            .filter(|(_, c)| (c.environment == EnvironmentKind::Rugged) == rugged)
            .filter_map(|(env, c)| env_panel(series, env, c, SeriesKind::Fitness, false))
            .collect();
        if panels.len() < 2 {
            continue;
        }
        let chart = Chart {
            notes: notes(SeriesKind::Fitness, panels[0].1),
            x_label: X_LABEL.into(),
            y_label: Y_FITNESS.into(),
            x_numbers: true,
            // Four rugged changes make the paper's 2 × 2 grid; two panels stack, as in
            // fig:bidirectional.
            columns: if panels.len() >= 4 { 2 } else { 1 },
            panels: panels.into_iter().map(|p| p.0).collect(),
        };
        files.extend(write_chart(
            &chart,
            &out.join(format!("fitness-{family}-all")),
        )?);
    }
    // The paper's fig:before-learning: both bidirectional settings in one panel.
    let both: Vec<&(Condition, Series)> = series
        .iter()
        .filter(|(c, s)| {
            s.kind == SeriesKind::BeforeLearning && c.environment != EnvironmentKind::Rugged
        })
        .collect();
    let has = |k: EnvironmentKind| both.iter().any(|(c, _)| c.environment == k);
    if has(EnvironmentKind::Bidirectional) && has(EnvironmentKind::BidirectionalSensor) {
        let lines = both
            .iter()
            .map(|(c, s)| {
                let sensor = c.sensor();
                line_of(
                    s,
                    format!(
                        "{}, {} sensor ({})",
                        condition_label(c),
                        if sensor { "with" } else { "no" },
                        runs_text(s.runs)
                    ),
                    learner_colour(c.learner),
                    if sensor { Dash::DashDot } else { Dash::Dotted },
                )
            })
            .collect();
        let chart = Chart {
            notes: notes(
                SeriesKind::BeforeLearning,
                (both[0].1.window, both[0].1.smoothing),
            ),
            x_label: X_LABEL.into(),
            y_label: Y_BEFORE.into(),
            x_numbers: true,
            panels: vec![Panel {
                title: "Bidirectional: inherited brains before learning".into(),
                lines,
            }],
            columns: 1,
        };
        files.extend(write_chart(
            &chart,
            &out.join("before-learning-bidirectional-both"),
        )?);
    }
    let csv = out.join("report.csv");
    let f = std::fs::File::create(&csv).map_err(ReportError::io(&csv))?;
    write_csv(std::io::BufWriter::new(f), series.iter().map(|(_, s)| s))
        .map_err(ReportError::io(&csv))?;
    files.push(csv);
    Ok(files)
}

/// The CSV header of `report.csv`.
pub const CSV_HEADER: &str = "environment,condition,series,window,generation,runs,median,q25,q75,median_smoothed,q25_smoothed,q75_smoothed";

/// Writes every point of `series` as CSV (header [`CSV_HEADER`]; floats in shortest
/// round-trip form).
pub fn write_csv<'a, W: Write>(
    mut w: W,
    series: impl IntoIterator<Item = &'a Series>,
) -> std::io::Result<()> {
    writeln!(w, "{CSV_HEADER}")?;
    for s in series {
        for p in &s.points {
            writeln!(
                w,
                "{},{},{},{},{},{},{},{},{},{},{},{}",
                s.environment,
                s.condition,
                s.kind.as_str(),
                s.window,
                p.generation,
                p.runs,
                csv_num(p.raw.median),
                csv_num(p.raw.q25),
                csv_num(p.raw.q75),
                csv_num(p.smoothed.median),
                csv_num(p.smoothed.q25),
                csv_num(p.smoothed.q75),
            )?;
        }
    }
    w.flush()
}

/// `lamarck report`: reads the databases, builds every series and writes figures and CSV.
pub async fn report(cfg: &ReportConfig) -> Result<ReportSummary, ReportError> {
    // A window is generations, so one longer than a run can be has no meaning (and a huge one
    // would be allocated).
    use crate::scenario::MAX_GENERATIONS;
    for (flag, w) in [
        ("window-rugged", cfg.window_rugged),
        ("window-bidirectional", cfg.window_bidirectional),
    ] {
        if !(1..=MAX_GENERATIONS).contains(&w) {
            return Err(ReportError::Usage(format!(
                "--{flag} is {w}, must be 1 to {MAX_GENERATIONS} generations"
            )));
        }
    }
    super::check_out_dir(&cfg.out)?;
    let (curves, notes) = load_curves(&cfg.dbs).await?;
    if curves.is_empty() {
        return Err(ReportError::Usage(format!(
            "no run with a finished generation in {}; nothing to report",
            cfg.dbs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let mut notes = notes;
    let mut names: Vec<String> = curves.iter().map(|c| c.condition.name()).collect();
    names.sort();
    names.dedup();
    for name in names {
        let mut hashes: Vec<&str> = curves
            .iter()
            .filter(|c| c.condition.name() == name)
            .map(|c| c.scenario_hash.as_str())
            .collect();
        hashes.sort();
        hashes.dedup();
        if hashes.len() > 1 {
            notes.push(format!(
                "{name} combines runs of {} different scenarios ({}); their settings may differ",
                hashes.len(),
                hashes.join(", ")
            ));
        }
    }
    let series = build_series(&curves, cfg);
    let files = write_report(&series, &cfg.out)?;
    Ok(ReportSummary {
        runs: curves.len(),
        series: series.into_iter().map(|(_, s)| s).collect(),
        files,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_that_stop_early_leave_later_generations_to_the_others() {
        let runs = vec![
            vec![Some(1.0), Some(2.0), Some(3.0)],
            vec![Some(3.0), Some(4.0)],
            vec![Some(5.0), None, Some(7.0)],
        ];
        let p = series_points(&runs, 1, Smoothing::Centred2xw);
        assert_eq!(p.len(), 3);
        assert_eq!(p.iter().map(|p| p.runs).collect::<Vec<_>>(), vec![3, 2, 2]);
        assert_eq!(p[0].raw.median, 3.0);
        assert_eq!(p[1].raw.median, 3.0);
        assert_eq!(p[2].raw.q25, 4.0);
        assert_eq!(p[2].raw, p[2].smoothed);
    }

    #[test]
    fn the_report_config_chooses_the_smoothing_of_every_series_and_its_caption() {
        let curve = |rep: u32, mean: Vec<f64>| RunCurve {
            db: PathBuf::from("a.db"),
            run_id: rep as i64,
            scenario_hash: "h".into(),
            condition: Condition::new(
                LearnerKind::Bo,
                Inheritance::Darwinian,
                EnvironmentKind::Rugged,
                0.1,
            ),
            repetition: rep,
            generations: mean.len() as u32,
            before: vec![None; mean.len()],
            mean,
        };
        // One run: the median is the run itself.
        let curves = [curve(0, vec![0.0, 10.0, 0.0, 0.0, 20.0, 0.0])];
        let cfg = |smoothing| ReportConfig {
            smoothing,
            ..ReportConfig::new(Vec::new(), ".".into())
        };
        let medians = |smoothing| {
            let s = build_series(&curves, &cfg(smoothing));
            assert_eq!(s.len(), 1);
            assert_eq!(s[0].1.smoothing, smoothing);
            s[0].1
                .points
                .iter()
                .map(|p| p.smoothed.median)
                .collect::<Vec<_>>()
        };
        // Window 4 on rugged: the authors' mean of 5 at g = 2 is 6, lamarck's 2×4 average 5.
        assert_eq!(medians(Smoothing::Authors)[2], 6.0);
        assert_eq!(medians(Smoothing::Centred2xw)[2], 5.0);
        let s = build_series(&curves, &cfg(Smoothing::Authors));
        let c = s[0].0.clone();
        let chart = environment_chart(&s, "rugged-c10", &c, SeriesKind::Fitness).unwrap();
        assert!(
            chart
                .notes
                .iter()
                .any(|n| n.contains("authors") && n.contains("5 generations")),
            "{:?}",
            chart.notes
        );
    }

    #[test]
    fn labels_follow_the_paper() {
        let c = Condition::new(
            LearnerKind::Rl,
            Inheritance::Darwinian,
            EnvironmentKind::Rugged,
            0.2,
        );
        assert_eq!(condition_label(&c), "RL-Darwinian");
        assert_eq!(inheritance_dash(c.inheritance), Dash::Dashed);
        assert!(environment_title(&c).contains("20 %"));
    }
}
