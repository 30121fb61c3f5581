//! `/db/{d}/run/{run}/gen/{g}`: one generation: its population as body thumbnails sorted by
//! fitness (with before-learning fitness and parent), and what selection picked from it.

use super::error::{PageError, Params, Segments, parse};
use super::layout::{self, fit, fit_opt};
use super::queries::{self, RobotLine};
use super::run::{environment, run_id};
use super::state::AppState;
use super::thumb;
use crate::episode::Goal;
use crate::ids::MAX_INDEX;
use axum::extract::State;
use maud::{Markup, html};
use std::sync::Arc;

/// Robots shown per page (the paper's population is 100).
pub const ROBOTS_PER_PAGE: usize = 100;

/// `GET /db/{d}/run/{run}/gen/{g}?page=N`.
pub async fn page(
    State(state): State<Arc<AppState>>,
    Segments((d, run, g)): Segments<(String, String, String)>,
    Params(q): Params,
) -> Result<Markup, PageError> {
    let db = state.db(&d)?;
    let run_id = run_id(&run)?;
    let g: u32 = parse(
        "generation",
        &g,
        &format!("a generation index from 0 to {MAX_INDEX}"),
    )?;
    let row = db.store.run(run_id).await?.ok_or_else(|| {
        PageError::not_found(format!("{} has no run {run_id}", db.path.display()))
    })?;
    let info = state.run_info(db, &row)?;
    let generation = db.store.generation(run_id, g).await?.ok_or_else(|| {
        PageError::not_found(format!(
            "run {run_id} has no generation {g} (yet): it plans generations 0 to {}",
            row.run.generations.saturating_sub(1)
        ))
    })?;
    let total = queries::robot_count(&db.pool, run_id, g).await?;
    let pages = total.div_ceil(ROBOTS_PER_PAGE).max(1);
    let p = layout::page_of(q.get("page"), pages)?;
    let (robots, total) =
        queries::generation_robots(&db.pool, run_id, g, ROBOTS_PER_PAGE, p * ROBOTS_PER_PAGE)
            .await?;
    let (parents, children) = queries::selection(&db.pool, run_id, g).await?;
    let goal = match generation.goal {
        Goal::Right => "right",
        Goal::Left => "left",
    };
    let base = format!("/db/{}/run/{run_id}", db.index);
    let title = format!("Run {run_id} · generation {g}");
    let population = info.scenario.evolution.population;
    let live = !generation.is_finished() || (children > 0 && (children as usize) < population);
    let body = html! {
        h1 { (title) }
        p {
            a href=(base) { "run " (run_id) " · " (info.condition.name()) }
            @if g > 0 { " · " a href=(format!("{base}/gen/{}", g - 1)) { "← generation " (g - 1) } }
            @if g + 1 < row.run.generations { " · " a href=(format!("{base}/gen/{}", g + 1)) { "generation " (g + 1) " →" } }
        }
        p {
            "Environment: " (environment(&generation.environment_json, goal))
            " · goal " (goal) " · sensor " (if generation.sensor { "on" } else { "off" })
        }
        p {
            (total) " of " (population) " robots stored"
            @if let Some(s) = generation.stats {
                " · mean " (fit(s.mean)) " · best " (fit(s.best))
                " · mean before learning " (fit_opt(s.mean_before))
            } @else { " · still running" }
        }
        h2 { "Selection" }
        @if children == 0 {
            p.muted { "No robot of generation " (g + 1) " is stored yet." }
        } @else {
            p {
                (parents) " of " (total) " robots became parents of the " (children)
                " robots stored in generation " (g + 1)
                " (green border; the count under each is its children)."
            }
        }
        h2 { "Population, best first" }
        p { (thumb::key()) }
        (layout::pager(p, pages, |i| format!("{base}/gen/{g}?page={}", i + 1)))
        div.grid {
            @for (i, r) in robots.iter().enumerate() {
                (card(db.index, r, p * ROBOTS_PER_PAGE + i + 1))
            }
        }
    };
    Ok(layout::page(&title, body, live))
}

/// A robot's thumbnail with its rank, fitness, before-learning fitness, parent and children.
fn card(d: usize, r: &RobotLine, rank: usize) -> Markup {
    html! {
        div class=(if r.children > 0 { "card parent" } else { "card" }) {
            a href=(format!("/db/{d}/robot/{}", r.id)) { (thumb::body(&r.body, 14)) }
            div { "#" (rank) " · " a href=(format!("/db/{d}/robot/{}", r.id)) { "robot " (r.id) } }
            div { "slot " (r.slot) }
            div { "fitness " (fit(r.fitness)) }
            div { "before " (fit_opt(r.before)) }
            div {
                "parent "
                @if let Some(p) = r.parent_id { a href=(format!("/db/{d}/robot/{p}")) { (p) } }
                @else { "–" }
            }
            div { "children " (r.children) }
        }
    }
}
