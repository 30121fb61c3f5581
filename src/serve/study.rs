//! `/`: the study: every run of every database, grouped by environment and condition, and
//! the report's figures (median and 25-75 % band per condition, fitness and before-learning),
//! refreshing while runs write.

use super::error::PageError;
use super::layout::{self, fit_opt};
use super::queries;
use super::state::AppState;
use crate::report::ReportConfig;
use crate::report::chart::chart_svg;
use crate::report::study::{
    RunCurve, SeriesKind, build_series, condition_label, environment_chart, environment_title,
};
use crate::scenario::Condition;
use crate::store::RunState;
use axum::extract::State;
use maud::{Markup, PreEscaped, html};
use std::collections::BTreeMap;
use std::sync::Arc;

/// One row of the runs table.
struct RunLine {
    db: usize,
    db_name: String,
    run_id: i64,
    condition: Condition,
    repetition: u32,
    status: RunState,
    done: u32,
    planned: u32,
    robots: u64,
    population: usize,
    best: Option<f64>,
    rate: Option<f64>,
}

/// `GET /`.
pub async fn page(State(state): State<Arc<AppState>>) -> Result<Markup, PageError> {
    let mut lines: Vec<RunLine> = Vec::new();
    let mut curves: Vec<RunCurve> = Vec::new();
    let mut notes: Vec<String> = Vec::new();
    for db in &state.dbs {
        let runs = db.store.runs().await?;
        let status = db.store.status().await?;
        let means = queries::finished_means(&db.pool).await?;
        for run in &runs {
            let info = state.run_info(db, run)?;
            let Some(st) = status.iter().find(|s| s.run_id == run.id) else {
                continue; // created between the two reads; the next refresh shows it
            };
            let rate = (st.status == RunState::Running)
                .then(|| state.rate(db.index, run.id, st.robots))
                .flatten();
            lines.push(RunLine {
                db: db.index,
                db_name: db.name(),
                run_id: run.id,
                condition: info.condition.clone(),
                repetition: run.run.repetition,
                status: st.status,
                done: st.generations_done,
                planned: st.generations_planned,
                robots: st.robots,
                population: info.scenario.evolution.population,
                best: st.best_fitness,
                rate,
            });
            let mine: Vec<&queries::FinishedMeans> =
                means.iter().filter(|m| m.run_id == run.id).collect();
            // Only the finished generations from 0 on, as `report` counts them.
            let consecutive = mine
                .iter()
                .enumerate()
                .take_while(|(i, m)| m.generation as usize == *i)
                .count();
            if consecutive == 0 {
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
                condition: info.condition.clone(),
                repetition: run.run.repetition,
                generations: run.run.generations,
                mean: mine[..consecutive].iter().map(|m| m.mean).collect(),
                before: mine[..consecutive].iter().map(|m| m.before).collect(),
            });
        }
    }
    let live = lines.iter().any(|l| l.status == RunState::Running);
    let charts = charts(&curves)?;
    let body = html! {
        h1 { "Study" }
        p.muted {
            (lines.len()) " runs in " (state.dbs.len()) " database(s): "
            @for (i, db) in state.dbs.iter().enumerate() {
                @if i > 0 { ", " }
                (db.index) " = " (db.path.display())
            }
            @if live { " · refreshing every 5 s while runs write" }
        }
        @for n in &notes { p.error { (n) } }
        (runs_table(&lines))
        h2 { "Fitness over generations" }
        @if charts.is_empty() {
            p.muted { "No run has a finished generation yet." }
        }
        @for (title, svg) in &charts {
            h3 { (title) }
            div.chart { (PreEscaped(svg)) }
        }
    };
    Ok(layout::page("Study", body, live))
}

/// The runs grouped by environment (in the report's order) and condition.
fn runs_table(lines: &[RunLine]) -> Markup {
    let mut groups: BTreeMap<String, BTreeMap<String, Vec<&RunLine>>> = BTreeMap::new();
    for l in lines {
        groups
            .entry(environment_title(&l.condition))
            .or_default()
            .entry(condition_label(&l.condition))
            .or_default()
            .push(l);
    }
    html! {
        @for (env, conditions) in &groups {
            h2 { (env) }
            @for (label, runs) in conditions {
                h3 { (label) " · " code { (runs[0].condition.name()) } }
                table {
                    tr {
                        th.l { "run" } th.l { "database" } th { "repetition" } th.l { "status" }
                        th { "generations done / planned" } th { "best fitness" }
                        th { "this generation" } th { "rate" }
                    }
                    @for l in runs {
                        tr class=(if l.status == RunState::Running { "running" } else { "" }) {
                            td.l { a href=(format!("/db/{}/run/{}", l.db, l.run_id)) { "run " (l.run_id) } }
                            td.l { (l.db_name) }
                            td { (l.repetition) }
                            td.l { (l.status.as_str()) }
                            td { (l.done) " / " (l.planned) }
                            td { (fit_opt(l.best)) }
                            td { (progress(l)) }
                            td { (rate(l)) }
                        }
                    }
                }
            }
        }
    }
}

/// Robots stored in the generation being run, of the population.
fn progress(l: &RunLine) -> String {
    if l.status != RunState::Running || l.population == 0 {
        return "–".into();
    }
    let in_gen = l
        .robots
        .saturating_sub(u64::from(l.done) * l.population as u64);
    format!("{in_gen} / {} robots", l.population)
}

/// Robots per minute seen by this server, and the time left at that rate.
fn rate(l: &RunLine) -> String {
    match l.rate {
        Some(r) if r > 0.0 => {
            let total = u64::from(l.planned) * l.population as u64;
            let left = total.saturating_sub(l.robots) as f64 / r;
            format!("{r:.1} robots/min, ~{left:.0} min left")
        }
        Some(_) => "no robot in the last minute".into(),
        None if l.status == RunState::Running => "measuring…".into(),
        None => "–".into(),
    }
}

/// The report's per-environment figures as inline SVG: (title, svg).
fn charts(curves: &[RunCurve]) -> Result<Vec<(String, String)>, PageError> {
    let series = build_series(curves, &ReportConfig::new(Vec::new(), ".".into()));
    let mut envs: Vec<(String, Condition)> = Vec::new();
    for (c, s) in &series {
        if !envs.iter().any(|(e, _)| *e == s.environment) {
            envs.push((s.environment.clone(), c.clone()));
        }
    }
    let mut out = Vec::new();
    for (env, example) in &envs {
        for (kind, what) in [
            (SeriesKind::Fitness, "fitness"),
            (SeriesKind::BeforeLearning, "before-learning fitness"),
        ] {
            if let Some(chart) = environment_chart(&series, env, example, kind) {
                out.push((
                    format!("{}: {what}", environment_title(example)),
                    chart_svg(&chart)?,
                ));
            }
        }
    }
    Ok(out)
}
