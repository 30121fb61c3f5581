//! `/db/{d}/run/{run}`: one run: the per-generation mean, best and before-learning fitness,
//! each generation's environment (terrain profile, goal direction, sensor) and links to it.

use super::error::{PageError, Params, Segments, parse};
use super::layout::{self, fit, fit_opt};
use super::queries;
use super::state::AppState;
use super::thumb;
use crate::report::chart::{Chart, ChartLine, Dash, LinePoint, Panel, chart_svg};
use crate::report::study::{condition_label, environment_title};
use crate::store::RunState;
use crate::terrain::Terrain;
use axum::extract::State;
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

/// `GET /db/{d}/run/{run}?page=N`.
pub async fn page(
    State(state): State<Arc<AppState>>,
    Segments((d, run)): Segments<(String, String)>,
    Params(q): Params,
) -> Result<Markup, PageError> {
    let db = state.db(&d)?;
    let run_id = run_id(&run)?;
    let row = db.store.run(run_id).await?.ok_or_else(|| {
        PageError::not_found(format!(
            "{} has no run {run_id}; the study page lists its runs",
            db.path.display()
        ))
    })?;
    let info = state.run_info(db, &row)?;
    let gens = queries::run_generations(&db.pool, run_id).await?;
    let pages = gens.len().div_ceil(GENERATIONS_PER_PAGE).max(1);
    let p = layout::page_of(q.get("page"), pages)?;
    let shown = gens
        .iter()
        .skip(p * GENERATIONS_PER_PAGE)
        .take(GENERATIONS_PER_PAGE);
    let live = row.status == RunState::Running;
    let chart = chart_svg(&curve_chart(&gens))?;
    let title = format!("Run {run_id} · {}", info.condition.name());
    let base = format!("/db/{}/run/{run_id}", db.index);
    let body = html! {
        h1 { (title) }
        p {
            (condition_label(&info.condition)) " · " (environment_title(&info.condition))
            " · repetition " (row.run.repetition) " · " (row.status.as_str())
            " · " (gens.iter().filter(|g| g.mean.is_some()).count()) " of " (row.run.generations)
            " generations finished · population " (info.scenario.evolution.population)
        }
        p.muted {
            "Database " (db.path.display()) " · scenario " (row.run.scenario_name)
            " · seed " (row.run.seed) " · created " (row.created_at)
        }
        h2 { "Fitness per generation" }
        div.chart { (PreEscaped(chart)) }
        h2 { "Generations" }
        (layout::pager(p, pages, |i| format!("{base}?page={}", i + 1)))
        table {
            tr {
                th { "generation" } th.l { "environment" } th.l { "goal" } th.l { "sensor" }
                th { "mean fitness" } th { "best fitness" } th { "mean before learning" }
                th { "robots stored" }
            }
            @for g in shown {
                tr {
                    td { a href=(format!("{base}/gen/{}", g.generation)) { (g.generation) } }
                    td.l { (environment(&g.environment_json, &g.goal)) }
                    td.l { (g.goal) }
                    td.l { (if g.sensor { "on" } else { "off" }) }
                    td { (fit_opt(g.mean)) }
                    td { (fit_opt(g.best)) }
                    td { (fit_opt(g.before)) }
                    td { (g.robots) }
                }
            }
        }
    };
    Ok(layout::page(&title, body, live))
}

/// A generation's terrain drawn small, or what is wrong with its JSON.
pub fn environment(json: &str, goal: &str) -> Markup {
    match serde_json::from_str::<Terrain>(json) {
        Ok(t) => html! {
            (thumb::terrain(&t, goal, 180, 40))
            " " (match t { Terrain::Flat => "flat", Terrain::Rugged(_) => "rugged" })
        },
        Err(e) => html! { span.error { "unreadable environment_json: " (e.to_string()) } },
    }
}

/// Mean, best and before-learning fitness over the finished generations.
fn curve_chart(gens: &[queries::GenerationLine]) -> Chart {
    let line = |label: &str,
                colour: RGBColor,
                dash: Dash,
                f: &dyn Fn(&queries::GenerationLine) -> Option<f64>| {
        ChartLine {
            label: label.into(),
            colour,
            dash,
            band: false,
            markers: gens.len() <= 40,
            points: gens
                .iter()
                .filter(|g| g.mean.is_some())
                .filter_map(|g| {
                    f(g).map(|y| LinePoint {
                        x: g.generation as f64,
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
                    .find_map(|g| g.mean)
                    .map_or_else(|| "none yet".into(), fit)
            ),
        ],
        x_label: "Generation".into(),
        y_label: "Fitness (voxel lengths)".into(),
        x_numbers: true,
        panels: vec![Panel {
            title: "Population fitness".into(),
            lines: vec![
                line("mean", RGBColor(0, 0, 0), Dash::Solid, &|g| g.mean),
                line("best", RGBColor(0, 60, 255), Dash::Dashed, &|g| g.best),
                line(
                    "mean before learning",
                    RGBColor(200, 30, 30),
                    Dash::Dotted,
                    &|g| g.before,
                ),
            ],
        }],
        columns: 1,
    }
}
