//! `/db/{d}/run/{run}/gen/{g}`: one generation: its population as body thumbnails sorted by
//! fitness (with before-learning fitness and parent), and what selection picked from it, or
//! why nothing was picked (the run's last generation, or a run that stopped).

use super::error::PageError;
use super::layout::{self, fit, fit_opt};
use super::request::{Params, Segments, page_of, parse};
use super::run::{environment, run_id};
use super::state::AppState;
use super::table::{self, Answer, Ask, DataTable, Value};
use super::thumb;
use crate::ids::MAX_INDEX;
use crate::store::{Activity, RobotView};
use axum::extract::State;
use axum::response::Response;
use maud::{Markup, html};
use std::sync::Arc;

/// Robots shown per page (the paper's population is 100).
pub const ROBOTS_PER_PAGE: usize = 100;

/// `GET /db/{d}/run/{run}/gen/{g}?page=N` (and `format=csv|json`: its robots).
pub async fn page(
    State(state): State<Arc<AppState>>,
    Segments((d, run, g)): Segments<(String, String, String)>,
    q: Params,
) -> Result<Response, PageError> {
    let ask = Ask::of(&q)?;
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
    let activity = db.store.activity(row.status);
    let planned = row.run.generations;
    let last = planned.saturating_sub(1);
    let generation = match db.store.generation(run_id, g).await? {
        Some(generation) => generation,
        None if g >= planned => {
            return Err(PageError::not_found(format!(
                "run {run_id} has no generation {g}: it plans generations 0 to {last}{}",
                match activity {
                    Activity::Finished => ", and is finished",
                    _ => "",
                }
            )));
        }
        None => {
            return Err(PageError::not_found(format!(
                "run {run_id} has no generation {g} yet: it plans generations 0 to {last} and \
                 is {}{}",
                activity.as_str(),
                activity
                    .advice(&db.path)
                    .map(|a| format!(" ({a})"))
                    .unwrap_or_default()
            )));
        }
    };
    let view = db
        .store
        .generation_views(run_id)
        .await?
        .into_iter()
        .find(|v| v.row.generation == g);
    let total = view.as_ref().map_or(0, |v| v.robots as usize);
    let pages = total.div_ceil(ROBOTS_PER_PAGE).max(1);
    let p = page_of(q.get("page"), pages)?;
    let (robots, total) = db
        .store
        .generation_robots(run_id, g, ROBOTS_PER_PAGE, p * ROBOTS_PER_PAGE)
        .await?;
    let all = match ask {
        Ask::Table(..) if pages > 1 => {
            db.store
                .generation_robots(run_id, g, total.max(1), 0)
                .await?
                .0
        }
        _ => robots.clone(),
    };
    let (parents, children) = db.store.selection(run_id, g).await?;
    let base = format!("/db/{}/run/{run_id}", db.index);
    let here = format!("{base}/gen/{g}");
    let title = format!("Run {run_id} · generation {g}");
    let population = info.scenario.evolution.population;
    let live = activity.is_running()
        && (!generation.is_finished() || (g < last && (children as usize) < population));
    let selection = if children > 0 {
        html! {
            p {
                (parents) " of " (total) " robots became parents of the " (children)
                " robots stored in generation " (g + 1)
                " (green border; the count under each is its children)."
            }
        }
    } else if g >= last {
        html! {
            p.muted {
                "Generation " (g) " is the run's last (it plans generations 0 to " (last) "), so \
                 selection picks no parents from it"
                @if activity == Activity::Finished { "; the run is finished" }
                "."
            }
        }
    } else {
        html! {
            p.muted {
                "No robot of generation " (g + 1) " is stored yet; the run is "
                (activity.as_str())
                @if let Some(advice) = activity.advice(&db.path) { " (" (advice) ")" }
                "."
            }
        }
    };
    let body = html! {
        h1 { (title) }
        p {
            a href=(base) { "run " (run_id) " · " (info.condition.name()) }
            @if g > 0 { " · " a href=(format!("{base}/gen/{}", g - 1)) { "← generation " (g - 1) } }
            @if g < last { " · " a href=(format!("{base}/gen/{}", g + 1)) { "generation " (g + 1) " →" } }
        }
        @if let Some(v) = &view {
            p {
                "Environment: " (environment(v))
                " · goal " (thumb::goal_name(v.row.goal)) " · sensor " (if v.row.sensor { "on" } else { "off" })
            }
        }
        p {
            (total) " of " (population) " robots stored"
            @if let Some(s) = generation.stats {
                " · mean " (fit(s.mean)) " · best "
                @match view.as_ref().and_then(|v| v.best_robot) {
                    Some(id) => a href=(format!("/db/{}/robot/{id}", db.index)) { (fit(s.best)) },
                    None => (fit(s.best)),
                }
                " · mean before learning " (fit_opt(s.mean_before))
            } @else { " · still running" }
        }
        h2 { "Selection" }
        (selection)
        h2 { "Population, fittest first " (table::links(&here, "robots")) }
        p { (thumb::key()) }
        (layout::pager(p, pages, |i| format!("{here}?page={}", i + 1)))
        div.grid {
            @for (i, r) in robots.iter().enumerate() {
                (card(db.index, r, p * ROBOTS_PER_PAGE + i + 1))
            }
        }
    };
    Answer {
        title,
        body,
        live,
        tables: vec![robots_table(&all)],
        figures: Vec::new(),
        stem: format!("db{}-run{run_id}-gen{g}", db.index),
    }
    .respond(&ask)
}

/// The robots of a generation as data, fittest first.
pub fn robots_table(robots: &[RobotView]) -> DataTable {
    let mut t = DataTable::new(
        "robots",
        &[
            "rank",
            "robot",
            "slot",
            "body",
            "fitness",
            "before_fitness",
            "parent_id",
            "children",
        ],
    );
    for (i, r) in robots.iter().enumerate() {
        t.push(vec![
            Value::Int(i as i64 + 1),
            Value::Int(r.id),
            Value::Int(i64::from(r.slot)),
            Value::text(&r.body_text),
            Value::Real(r.fitness),
            Value::real(r.before),
            Value::int(r.parent_id),
            Value::Int(i64::from(r.children)),
        ]);
    }
    t
}

/// A robot's thumbnail with its rank, fitness, before-learning fitness, parent and children.
fn card(d: usize, r: &RobotView, rank: usize) -> Markup {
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
