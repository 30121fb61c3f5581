//! `/db/{d}/run/{run}`: one run: the per-generation mean, best and before-learning fitness,
//! each generation's environment (terrain profile, goal direction, sensor) and links to it
//! and to its fittest robot; what the run is doing ([`crate::store::Activity`]) and, while it
//! runs, its pace from its own stored generation timings.

use super::error::PageError;
use super::layout::{self, fit, fit_opt};
use super::request::{Params, Segments, page_of, parse};
use super::state::AppState;
use super::table::{self, Answer, Ask, DataTable, Value};
use super::thumb;
use crate::report::chart::{Chart, ChartLine, Dash, LinePoint, Panel, chart_svg};
use crate::report::study::{condition_label, environment_title};
use crate::store::{GenerationView, RunPace};
use crate::terrain::Terrain;
use axum::extract::State;
use axum::response::Response;
use maud::{Markup, PreEscaped, html};
use plotters::style::RGBColor;
use std::sync::Arc;

/// Generations listed per page (the paper's runs have 100).
pub const GENERATIONS_PER_PAGE: usize = 100;

/// Parses a run id path segment.
pub fn run_id(raw: &str) -> Result<i64, PageError> {
    let id: i64 = parse("run id", raw, "a positive integer (runs.id)")?;
    if id <= 0 {
        return Err(PageError::bad_request(format!(
            "run id {id} is not valid: run ids are positive integers (runs.id)"
        )));
    }
    Ok(id)
}

/// `GET /db/{d}/run/{run}?page=N` (and its downloads: `format=csv|json`, `figure=fitness`).
pub async fn page(
    State(state): State<Arc<AppState>>,
    Segments((d, run)): Segments<(String, String)>,
    q: Params,
) -> Result<Response, PageError> {
    let ask = Ask::of(&q)?;
    let db = state.db(&d)?;
    let run_id = run_id(&run)?;
    let row = db.store.run(run_id).await?.ok_or_else(|| {
        PageError::not_found(format!(
            "{} has no run {run_id}; the study page lists its runs",
            db.path.display()
        ))
    })?;
    let info = state.run_info(db, &row)?;
    let activity = db.store.activity(row.status);
    let gens = db.store.generation_views(run_id).await?;
    let pace = db.store.run_paces().await?.remove(&run_id);
    let pages = gens.len().div_ceil(GENERATIONS_PER_PAGE).max(1);
    let p = page_of(q.get("page"), pages)?;
    let shown = gens
        .iter()
        .skip(p * GENERATIONS_PER_PAGE)
        .take(GENERATIONS_PER_PAGE);
    let chart = chart_svg(&curve_chart(&gens))?;
    let title = format!("Run {run_id} · {}", info.condition.name());
    let base = format!("/db/{}/run/{run_id}", db.index);
    let finished = gens.iter().filter(|g| g.row.is_finished()).count();
    let population = info.scenario.evolution.population;
    let robots: u64 = gens.iter().map(|g| u64::from(g.robots)).sum();
    let body = html! {
        h1 { (title) }
        p {
            (condition_label(&info.condition)) " · " (environment_title(&info.condition))
            " · repetition " (row.run.repetition) " · " strong { (activity.as_str()) }
            " · " (finished) " of " (row.run.generations)
            " generations finished · population " (population)
        }
        @if let Some(advice) = activity.advice(&db.path) {
            p.error { "This run is " (activity.as_str()) ": " (advice) "." }
        }
        @if activity.is_running() {
            p { (pace_text(pace.as_ref(), finished as u32, row.run.generations, robots)) }
        }
        p.muted {
            "Database " (db.path.display()) " · scenario " (row.run.scenario_name)
            " · seed " (row.run.seed) " · created " (row.created_at)
        }
        h2 { "Fitness per generation " (table::figure_link(&base, "fitness")) }
        div.chart { (PreEscaped(&chart)) }
        h2 { "Generations " (table::links(&base, "generations")) }
        (layout::pager(p, pages, |i| format!("{base}?page={}", i + 1)))
        table {
            tr {
                th { "generation" } th.l { "environment" } th.l { "goal" } th.l { "sensor" }
                th { "mean fitness" } th { "best fitness" } th { "mean before learning" }
                th { "robots stored" }
            }
            @for g in shown {
                tr {
                    td { a href=(format!("{base}/gen/{}", g.row.generation)) { (g.row.generation) } }
                    td.l { (environment(g)) }
                    td.l { (thumb::goal_name(g.row.goal)) }
                    td.l { (if g.row.sensor { "on" } else { "off" }) }
                    td { (fit_opt(g.row.stats.map(|s| s.mean))) }
                    td { (best_link(db.index, g)) }
                    td { (fit_opt(g.row.stats.and_then(|s| s.mean_before))) }
                    td { (g.robots) }
                }
            }
        }
    };
    Answer {
        title,
        body,
        live: activity.is_running(),
        tables: vec![generations_table(&gens)],
        figures: vec![("fitness".into(), chart)],
        stem: format!("db{}-run{run_id}", db.index),
    }
    .respond(&ask)
}

/// A running run's pace and time left, from its own stored generation timings.
pub fn pace_text(pace: Option<&RunPace>, done: u32, planned: u32, robots: u64) -> String {
    match pace {
        Some(p) => format!(
            "Pace: {} per generation over its last {}, ~{} left",
            layout::duration(p.seconds_per_generation),
            layout::count(
                p.generations_timed as usize,
                "timed generation",
                "timed generations"
            ),
            layout::duration(p.seconds_left(done, planned, robots))
        ),
        None => "Pace: measured once its first generation has finished".into(),
    }
}

/// The generation's best fitness, linking its fittest robot.
fn best_link(d: usize, g: &GenerationView) -> Markup {
    match (g.row.stats, g.best_robot) {
        (Some(s), Some(id)) => html! { a href=(format!("/db/{d}/robot/{id}")) { (fit(s.best)) } },
        (Some(s), None) => html! { (fit(s.best)) },
        (None, _) => html! { "–" },
    }
}

/// The generations as data.
fn generations_table(gens: &[GenerationView]) -> DataTable {
    let mut t = DataTable::new(
        "generations",
        &[
            "generation",
            "terrain",
            "goal",
            "sensor",
            "mean_fitness",
            "best_fitness",
            "best_robot",
            "mean_before_fitness",
            "robots",
        ],
    );
    for g in gens {
        t.push(vec![
            Value::Int(i64::from(g.row.generation)),
            Value::text(terrain_kind(&g.terrain)),
            Value::text(thumb::goal_name(g.row.goal)),
            Value::Int(i64::from(g.row.sensor)),
            Value::real(g.row.stats.map(|s| s.mean)),
            Value::real(g.row.stats.map(|s| s.best)),
            Value::int(g.best_robot),
            Value::real(g.row.stats.and_then(|s| s.mean_before)),
            Value::Int(i64::from(g.robots)),
        ]);
    }
    t
}

fn terrain_kind(t: &Terrain) -> &'static str {
    match t {
        Terrain::Flat => "flat",
        Terrain::Rugged(_) => "rugged",
    }
}

/// A generation's terrain drawn small, with its kind.
pub fn environment(g: &GenerationView) -> Markup {
    html! {
        (thumb::terrain(&g.terrain, g.row.goal, 180, 40))
        " " (terrain_kind(&g.terrain))
    }
}

/// Mean, best and before-learning fitness over the finished generations.
fn curve_chart(gens: &[GenerationView]) -> Chart {
    let line =
        |label: &str, colour: RGBColor, dash: Dash, f: &dyn Fn(&GenerationView) -> Option<f64>| {
            ChartLine {
                label: label.into(),
                colour,
                dash,
                band: false,
                markers: gens.len() <= 40,
                points: gens
                    .iter()
                    .filter(|g| g.row.is_finished())
                    .filter_map(|g| {
                        f(g).map(|y| LinePoint {
                            x: g.row.generation as f64,
                            y,
                            lo: y,
                            hi: y,
                        })
                    })
                    .collect(),
            }
        };
    Chart {
        notes: vec![
            "Per generation: the population's mean and best fitness, and its mean \
             before-learning fitness (the inherited or initial brain, before learning)."
                .into(),
            format!(
                "Last finished generation's mean: {}",
                gens.iter()
                    .rev()
                    .find_map(|g| g.row.stats.map(|s| s.mean))
                    .map_or_else(|| "none yet".into(), fit)
            ),
        ],
        x_label: "Generation".into(),
        y_label: "Fitness (voxel lengths)".into(),
        x_numbers: true,
        panels: vec![Panel {
            title: "Population fitness".into(),
            lines: vec![
                line("mean", RGBColor(0, 0, 0), Dash::Solid, &|g| {
                    g.row.stats.map(|s| s.mean)
                }),
                line("best", RGBColor(0, 60, 255), Dash::Dashed, &|g| {
                    g.row.stats.map(|s| s.best)
                }),
                line(
                    "mean before learning",
                    RGBColor(200, 30, 30),
                    Dash::Dotted,
                    &|g| g.row.stats.and_then(|s| s.mean_before),
                ),
            ],
        }],
        columns: 1,
    }
}
