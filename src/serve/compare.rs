//! `/compare/{env}`: the conditions of one environment side by side, where a researcher would
//! otherwise leave the browser for `lamarck report` and `lamarck compare`.
//!
//! One chart overlays the conditions chosen (all by default): each one's median across runs
//! and 25-75 % band, raw by default (each generation's own values, so the lines start where
//! the runs start; a centred window at the edges averages one side only) or smoothed as
//! `lamarck report` smooths them; the before-learning fitness of the Lamarckian conditions
//! dotted on the same axes; every run's own line on demand. Under it, `lamarck compare`'s
//! table over the same runs: per pair of conditions the medians, Mann-Whitney U, p and
//! Vargha-Delaney A of the mean fitness over the last generations (`last`, default 3, as
//! `compare --last`). The numbers come from `report::study` and `report::compare`, so the
//! view, `report` and `compare` cannot disagree.
//!
//! The study page shows each environment's view with the defaults; this page adds the form
//! (`c` repeated for the conditions, `lines=raw|smoothed`, `runs=1`, `before=0`, `last=N`).

use super::error::PageError;
use super::layout::{self, fit};
use super::request::{Params, Segments, parse};
use super::sql::encode;
use super::state::AppState;
use super::table::{self, Answer, Ask, DataTable, Value};
use crate::report::ReportConfig;
use crate::report::chart::{Chart, ChartLine, Dash, LinePoint, chart_svg};
use crate::report::compare::{self as cmp, Cell, Comparison};
use crate::report::stats::Smoothing;
use crate::report::study::{
    RunCurve, Series, SeriesKind, build_series, condition_label, environment_chart,
    environment_title, inheritance_dash, learner_colour,
};
use crate::scenario::{Condition, Inheritance};
use axum::extract::State;
use axum::response::Response;
use maud::{Markup, PreEscaped, html};
use plotters::style::RGBColor;
use std::collections::BTreeMap;
use std::sync::Arc;

/// `compare --last`'s default: the final generations each run's value averages.
pub const DEFAULT_LAST: usize = 3;

/// Every run with a finished generation, of every database, as `report` reads them (its
/// finished generations from 0 on), and notes on what was left out. A run found in two
/// databases is counted once, with a note (`report` refuses it; a page says it).
pub async fn curves(state: &AppState) -> Result<(Vec<RunCurve>, Vec<String>), PageError> {
    let mut curves: Vec<RunCurve> = Vec::new();
    let mut notes = Vec::new();
    for db in &state.dbs {
        let means = db.store.finished_means().await?;
        for run in db.store.runs().await? {
            let info = state.run_info(db, &run)?;
            let mine: Vec<_> = means
                .iter()
                .filter(|m| m.run_id == run.id)
                .enumerate()
                .take_while(|(i, m)| m.generation as usize == *i)
                .map(|(_, m)| m)
                .collect();
            if mine.is_empty() {
                continue;
            }
            if let Some(other) = curves.iter().find(|c| {
                c.scenario_hash == run.run.scenario_hash
                    && c.condition.name() == info.condition.name()
                    && c.repetition == run.run.repetition
            }) {
                notes.push(format!(
                    "{} repetition {} is in both {} and {}; its curve is counted once",
                    info.condition.name(),
                    run.run.repetition,
                    other.db.display(),
                    db.path.display()
                ));
                continue;
            }
            curves.push(RunCurve {
                db: db.path.clone(),
                run_id: run.id,
                scenario_hash: run.run.scenario_hash.clone(),
                condition: info.condition,
                repetition: run.run.repetition,
                generations: run.run.generations,
                mean: mine.iter().map(|m| m.mean).collect(),
                before: mine.iter().map(|m| m.before).collect(),
            });
        }
    }
    Ok((curves, notes))
}

/// The environments of `curves` in the report's order, each with one of its conditions.
pub fn environments(curves: &[RunCurve]) -> Vec<(String, Condition)> {
    let series = build_series(curves, &ReportConfig::new(Vec::new(), ".".into()));
    let mut envs: Vec<(String, Condition)> = Vec::new();
    for (c, s) in &series {
        if !envs.iter().any(|(e, _)| *e == s.environment) {
            envs.push((s.environment.clone(), c.clone()));
        }
    }
    envs
}

/// Raw or smoothed lines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lines {
    /// Each generation's own median and band.
    Raw,
    /// Smoothed as `lamarck report` smooths them (its default window).
    Smoothed,
}

/// What the view shows.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct View {
    /// The conditions overlaid (names), in the report's order.
    pub conditions: Vec<String>,
    /// Raw or smoothed.
    pub lines: Lines,
    /// Every run's own line too.
    pub per_run: bool,
    /// The before-learning fitness too (dotted).
    pub before: bool,
    /// The final generations the table's values average.
    pub last: usize,
}

impl View {
    /// The defaults over `available` conditions: all of them, raw, before-learning on.
    pub fn default_of(available: &[String]) -> View {
        View {
            conditions: available.to_vec(),
            lines: Lines::Raw,
            per_run: false,
            before: true,
            last: DEFAULT_LAST,
        }
    }

    /// The view a query string asks for, checked against the `available` conditions.
    pub fn of(q: &Params, available: &[String]) -> Result<View, PageError> {
        let mut v = View::default_of(available);
        let asked = q.all("c");
        if !asked.is_empty() {
            for c in &asked {
                if !available.iter().any(|a| a == c) {
                    return Err(PageError::bad_request(format!(
                        "condition {c:?} is not one of this environment's: {}",
                        available.join(", ")
                    )));
                }
            }
            v.conditions = available
                .iter()
                .filter(|a| asked.contains(&a.as_str()))
                .cloned()
                .collect();
        }
        v.lines = match q.get("lines") {
            None | Some("raw") => Lines::Raw,
            Some("smoothed") => Lines::Smoothed,
            Some(other) => {
                return Err(PageError::bad_request(format!(
                    "lines {other:?} is not valid: lines is raw or smoothed"
                )));
            }
        };
        v.per_run = flag(q, "runs", false)?;
        v.before = flag(q, "before", true)?;
        if let Some(raw) = q.get("last") {
            let n: usize = parse("last", raw, "a number of final generations from 1")?;
            if n == 0 {
                return Err(PageError::bad_request(
                    "last 0 is not valid: last is a number of final generations from 1",
                ));
            }
            v.last = n;
        }
        Ok(v)
    }

    /// The query string of this view (without the leading `?`).
    pub fn query(&self) -> String {
        let mut parts: Vec<String> = self
            .conditions
            .iter()
            .map(|c| format!("c={}", encode(c)))
            .collect();
        parts.push(format!(
            "lines={}",
            match self.lines {
                Lines::Raw => "raw",
                Lines::Smoothed => "smoothed",
            }
        ));
        if self.per_run {
            parts.push("runs=1".into());
        }
        if !self.before {
            parts.push("before=0".into());
        }
        parts.push(format!("last={}", self.last));
        parts.join("&")
    }
}

/// A 1/0 option; the last value counts, so a form can send a hidden `0` before its checkbox.
fn flag(q: &Params, name: &str, default: bool) -> Result<bool, PageError> {
    match q.all(name).last().copied() {
        None => Ok(default),
        Some("1" | "on" | "true") => Ok(true),
        Some("0" | "off" | "false") => Ok(false),
        Some(other) => Err(PageError::bad_request(format!(
            "{name} {other:?} is not valid: {name} is 1 or 0"
        ))),
    }
}

/// One environment's view: its chart, its table and their data.
pub struct Section {
    /// The environment's title.
    pub title: String,
    /// The chart as SVG.
    pub svg: String,
    /// The pairwise comparisons.
    pub comparisons: Vec<Comparison>,
    /// Runs per condition that `compare` counts (finished runs).
    pub finished: BTreeMap<String, usize>,
    /// The plotted series, as `report.csv` has them.
    pub series: DataTable,
    /// The comparisons, as `compare --csv` has them.
    pub table: DataTable,
}

/// The conditions of `env` among `curves`, in the report's order.
pub fn conditions_of(curves: &[RunCurve], env: &str) -> Vec<String> {
    let series = build_series(curves, &ReportConfig::new(Vec::new(), ".".into()));
    let mut out: Vec<String> = Vec::new();
    for (_, s) in series.iter().filter(|(_, s)| s.environment == env) {
        if !out.contains(&s.condition) {
            out.push(s.condition.clone());
        }
    }
    out
}

/// A colour lightened towards white, for the per-run lines under the medians.
fn faded(c: RGBColor) -> RGBColor {
    let f = |v: u8| (f64::from(v) + (255.0 - f64::from(v)) * 0.6).round() as u8;
    RGBColor(f(c.0), f(c.1), f(c.2))
}

/// Builds one environment's view.
pub fn section(
    curves: &[RunCurve],
    env: &str,
    example: &Condition,
    view: &View,
) -> Result<Section, PageError> {
    let chosen: Vec<RunCurve> = curves
        .iter()
        .filter(|c| c.condition.environment_name() == env)
        .filter(|c| view.conditions.contains(&c.condition.name()))
        .cloned()
        .collect();
    let cfg = ReportConfig {
        smoothing: match view.lines {
            Lines::Raw => Smoothing::None,
            Lines::Smoothed => Smoothing::Centred2xw,
        },
        ..ReportConfig::new(Vec::new(), ".".into())
    };
    let series = build_series(&chosen, &cfg);
    let title = environment_title(example);
    let chart = chart_of(&series, &chosen, env, example, view);
    let svg = chart_svg(&chart)?;
    let runs = cmp::condition_runs(&chosen, view.last, false);
    let comparisons = cmp::compare(&runs);
    let finished = runs
        .iter()
        .map(|r| (r.condition.clone(), r.values.len()))
        .collect();
    Ok(Section {
        title,
        svg,
        series: series_table(series.iter().map(|(_, s)| s)),
        table: comparisons_table(&comparisons),
        comparisons,
        finished,
    })
}

/// The chart: fitness medians and bands, before-learning medians dotted, per-run lines faded
/// underneath.
fn chart_of(
    series: &[(Condition, Series)],
    chosen: &[RunCurve],
    env: &str,
    example: &Condition,
    view: &View,
) -> Chart {
    let empty = || Chart {
        notes: vec!["No run of the conditions chosen has a finished generation.".into()],
        x_label: "Generation".into(),
        y_label: "Mean population fitness (voxel lengths)".into(),
        x_numbers: true,
        panels: vec![crate::report::chart::Panel {
            title: environment_title(example),
            lines: Vec::new(),
        }],
        columns: 1,
    };
    let mut chart =
        environment_chart(series, env, example, SeriesKind::Fitness).unwrap_or_else(empty);
    let mut under: Vec<ChartLine> = Vec::new();
    if view.per_run {
        for c in chosen {
            let mut add = |values: Vec<Option<f64>>, dash: Dash, what: &str| {
                under.push(ChartLine {
                    label: format!("{}{what}, each run", condition_label(&c.condition)),
                    colour: faded(learner_colour(c.condition.learner)),
                    dash,
                    band: false,
                    markers: false,
                    points: values
                        .iter()
                        .enumerate()
                        .filter_map(|(g, v)| {
                            v.map(|y| LinePoint {
                                x: g as f64,
                                y,
                                lo: y,
                                hi: y,
                            })
                        })
                        .collect(),
                });
            };
            add(
                c.mean.iter().map(|&m| Some(m)).collect(),
                inheritance_dash(c.condition.inheritance),
                "",
            );
            if view.before && c.condition.inheritance == Inheritance::Lamarckian {
                add(c.before.clone(), Dash::Dotted, " before learning");
            }
        }
    }
    let mut over: Vec<ChartLine> = Vec::new();
    if view.before
        && let Some(b) = environment_chart(series, env, example, SeriesKind::BeforeLearning)
    {
        for mut l in b.panels.into_iter().flat_map(|p| p.lines) {
            // "BO-Lamarckian (3 runs)" → "BO-Lamarckian before learning (3 runs)".
            l.label = match l.label.find(" (") {
                Some(i) => format!("{} before learning{}", &l.label[..i], &l.label[i..]),
                None => format!("{} before learning", l.label),
            };
            l.dash = Dash::Dotted;
            // The median alone: two sets of bands on one panel hide each other.
            l.band = false;
            over.push(l);
        }
    }
    if let Some(panel) = chart.panels.first_mut() {
        let medians = std::mem::take(&mut panel.lines);
        panel.lines = under.into_iter().chain(medians).chain(over).collect();
    }
    chart
}

/// The series as `report.csv` has them ([`crate::report::study::CSV_HEADER`]).
fn series_table<'a>(series: impl Iterator<Item = &'a Series>) -> DataTable {
    let header: Vec<&str> = crate::report::study::CSV_HEADER.split(',').collect();
    let mut t = DataTable::new("series", &header);
    for s in series {
        for p in &s.points {
            t.push(vec![
                Value::text(&s.environment),
                Value::text(&s.condition),
                Value::text(s.kind.as_str()),
                Value::Int(s.window as i64),
                Value::Int(i64::from(p.generation)),
                Value::Int(p.runs as i64),
                Value::Real(p.raw.median),
                Value::Real(p.raw.q25),
                Value::Real(p.raw.q75),
                Value::Real(p.smoothed.median),
                Value::Real(p.smoothed.q25),
                Value::Real(p.smoothed.q75),
            ]);
        }
    }
    t
}

/// The comparisons as `compare --csv` has them: [`Comparison::fields`], typed.
fn comparisons_table(comparisons: &[Comparison]) -> DataTable {
    let header: Vec<&str> = cmp::CSV_HEADER.split(',').collect();
    let mut t = DataTable::new("comparisons", &header);
    for c in comparisons {
        t.push(
            c.fields()
                .into_iter()
                .map(|f| match f.value {
                    Cell::Text(s) => Value::Text(s),
                    Cell::Real(x) => Value::Real(x),
                    Cell::Count(n) => Value::Int(n as i64),
                    // As the CSV writes it.
                    Cell::Flag(b) => Value::text(b.to_string()),
                })
                .collect(),
        );
    }
    t
}

/// The chart and table of a section, with their download links at `here` (a page URL whose
/// table and figure names are `compare`/`series`/`comparisons`, suffixed by `suffix`).
pub fn render(s: &Section, view: &View, here: &str, suffix: &str) -> Markup {
    html! {
        div.chart { (PreEscaped(&s.svg)) }
        p.muted {
            (match view.lines {
                Lines::Raw => "Raw lines: each generation's own median and 25-75 % band across runs.",
                Lines::Smoothed => "Smoothed lines, as lamarck report draws them (a centred window; at the first and last generations it averages one side only).",
            })
            @if view.before { " Dotted: the before-learning fitness of the Lamarckian conditions (the inherited brain, before learning; median only), on the same axes." }
            @if view.per_run { " Faded: every run's own mean fitness per generation." }
            " " (table::figure_link(here, &format!("compare{suffix}")))
            " · plotted numbers " (table::links(here, &format!("series{suffix}")))
        }
        h4 {
            "Mann-Whitney U over the runs' mean fitness in their last "
            (layout::count(view.last, "generation", "generations"))
            " (as " code { "lamarck compare --last " (view.last) } ") "
            (table::links(here, &format!("comparisons{suffix}")))
        }
        @if s.comparisons.is_empty() {
            p.muted {
                "No pair to compare: "
                @if s.finished.is_empty() { "no run of these conditions is finished yet." }
                @else { "it takes two conditions with finished runs." }
            }
        } @else {
            table {
                tr {
                    th.l { "a" } th { "median a" } th.l { "b" } th { "median b" }
                    th { "runs" } th { "U" } th { "A = P(a > b)" } th { "p (two-sided)" }
                }
                @for c in &s.comparisons {
                    tr {
                        td.l { (c.a.0) } td { (fit(c.a.1)) } td.l { (c.b.0) } td { (fit(c.b.1)) }
                        td { (c.n.0) " / " (c.n.1) } td { (format!("{:.1}", c.test.u)) }
                        td { (format!("{:.2}", c.superiority())) }
                        td { (cmp::p_text(c.test.p)) @if !c.test.exact { " (approx.)" } }
                    }
                }
            }
            p.muted { "A (Vargha-Delaney): the chance that a run of a beats a run of b; 0.5 is no difference. Unfinished runs are left out, as compare leaves them out." }
        }
    }
}

/// `GET /compare/{env}` with the view's options (and its downloads: `figure=compare`,
/// `format=csv|json` with `table=series|comparisons`).
pub async fn page(
    State(state): State<Arc<AppState>>,
    Segments((env,)): Segments<(String,)>,
    q: Params,
) -> Result<Response, PageError> {
    let ask = Ask::of(&q)?;
    let (curves, notes) = curves(&state).await?;
    let envs = environments(&curves);
    let Some((_, example)) = envs.iter().find(|(e, _)| *e == env) else {
        return Err(PageError::not_found(format!(
            "there is no environment {env:?} with a finished generation; the environments are: {}",
            if envs.is_empty() {
                "none yet".to_string()
            } else {
                envs.iter()
                    .map(|(e, _)| e.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        )));
    };
    let available = conditions_of(&curves, &env);
    let view = View::of(&q, &available)?;
    let s = section(&curves, &env, example, &view)?;
    let here = format!("/compare/{}?{}", encode(&env), view.query());
    let title = format!("Compare conditions · {}", s.title);
    let counts: BTreeMap<String, usize> = curves
        .iter()
        .filter(|c| c.condition.environment_name() == env)
        .fold(BTreeMap::new(), |mut m, c| {
            *m.entry(c.condition.name()).or_insert(0) += 1;
            m
        });
    let body = html! {
        h1 { (title) }
        @for n in &notes { p.error { (n) } }
        form.options method="get" action=(format!("/compare/{}", encode(&env))) {
            p {
                "Conditions: "
                @for c in &available {
                    label {
                        input type="checkbox" name="c" value=(c) checked[view.conditions.contains(c)];
                        " " (c) " (" (layout::count(counts.get(c).copied().unwrap_or(0), "run", "runs")) ")"
                    }
                }
            }
            p {
                "Lines: "
                label { input type="radio" name="lines" value="raw" checked[view.lines == Lines::Raw]; " raw" }
                label { input type="radio" name="lines" value="smoothed" checked[view.lines == Lines::Smoothed]; " smoothed (as lamarck report)" }
                label { input type="checkbox" name="runs" value="1" checked[view.per_run]; " every run's line" }
                input type="hidden" name="before" value="0";
                label { input type="checkbox" name="before" value="1" checked[view.before]; " before-learning fitness" }
                label { "last generations " input type="number" name="last" min="1" value=(view.last) style="width:4em"; }
                " " button type="submit" { "Show" }
            }
        }
        (render(&s, &view, &here, ""))
        p { a href="/" { "← the study" } }
    };
    Answer {
        title,
        body,
        live: false,
        tables: vec![s.series.clone(), s.table.clone()],
        figures: vec![("compare".into(), s.svg.clone())],
        stem: format!("compare-{env}"),
    }
    .respond(&ask)
}
