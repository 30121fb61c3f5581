//! `/db/{d}/robot/{id}`: one robot: body, fitness, before-learning fitness, seed; its ancestry
//! back to generation 0; its children; every trial (an inherited one links the parent's trial
//! it copies, with the fitness there and the gain here); the learning curve; and a replay of
//! its best trial (or the one asked for with `?trial=N`).

use super::error::{PageError, Params, Segments, parse};
use super::layout::{self, fit, fit_opt};
use super::queries::{self, TrialLine};
use super::replay::best_index;
use super::state::AppState;
use super::thumb;
use crate::ids::{split_robot_id, trial_index};
use crate::learn::TrialKind;
use crate::report::chart::{Chart, ChartLine, Dash, LinePoint, Panel, chart_svg};
use axum::extract::State;
use maud::{Markup, PreEscaped, html};
use plotters::style::RGBColor;
use std::sync::Arc;

/// Parses a robot id path segment (`robots.id`, which packs run, generation and slot).
pub fn robot_id(raw: &str) -> Result<i64, PageError> {
    let id: i64 = parse(
        "robot id",
        raw,
        "a positive integer (robots.id, e.g. 268435456 for run 1, generation 0, slot 0)",
    )?;
    if split_robot_id(id).is_none() {
        return Err(PageError::bad_request(format!(
            "robot id {id} is not valid: robot ids are (run << 28) | (generation << 14) | slot \
             with run ≥ 1, e.g. 268435456 for run 1, generation 0, slot 0"
        )));
    }
    Ok(id)
}

/// `GET /db/{d}/robot/{id}?trial=N`.
pub async fn page(
    State(state): State<Arc<AppState>>,
    Segments((d, id)): Segments<(String, String)>,
    Params(q): Params,
) -> Result<Markup, PageError> {
    let db = state.db(&d)?;
    let id = robot_id(&id)?;
    let robot = queries::robot(&db.pool, id).await?.ok_or_else(|| {
        let (run, g, slot) = split_robot_id(id).expect("checked by robot_id");
        PageError::not_found(format!(
            "{} has no robot {id} (run {run}, generation {g}, slot {slot})",
            db.path.display()
        ))
    })?;
    let run = db.store.run(robot.run_id).await?.ok_or_else(|| {
        PageError::internal(format!(
            "robot {id} names run {}, which is absent",
            robot.run_id
        ))
    })?;
    let info = state.run_info(db, &run)?;
    let trials = queries::trials(&db.pool, id).await?;
    let best = best_index(&trials);
    let chosen = match q.get("trial") {
        None => best,
        Some(raw) => {
            let n: u32 = parse("trial", raw, "a trial index (trials.idx)")?;
            if !trials.iter().any(|t| t.idx == n) {
                return Err(PageError::not_found(format!(
                    "robot {id} has trials 0 to {}, not {n}",
                    trials.len().saturating_sub(1)
                )));
            }
            Some(n)
        }
    };
    let ancestry = db.store.lineage(id).await?;
    let children = queries::children(&db.pool, id).await?;
    let d = db.index;
    let base = format!("/db/{d}/run/{}", robot.run_id);
    let title = format!("Robot {id}");
    let curve = chart_svg(&learning_chart(&trials))?;
    let body = html! {
        h1 { (title) }
        p {
            a href=(base) { "run " (robot.run_id) " · " (info.condition.name()) }
            " · " a href=(format!("{base}/gen/{}", robot.generation)) { "generation " (robot.generation) }
            " · slot " (robot.slot)
        }
        div style="display:flex;gap:1.5em;align-items:flex-start" {
            div { (thumb::body(&robot.body, 28)) }
            table {
                tr { th.l { "body" } td.l { code { (robot.body) } } }
                tr { th.l { "fitness" } td { (fit(robot.fitness)) } }
                tr { th.l { "before learning" } td { (fit_opt(robot.before)) } }
                tr { th.l { "seed" } td { (robot.seed) } }
                tr { th.l { "parent" } td {
                    @if let Some(p) = robot.parent_id { a href=(format!("/db/{d}/robot/{p}")) { (p) } }
                    @else { "none (generation 0)" }
                } }
                tr { th.l { "children" } td { (children.len()) } }
                tr { th.l { "trials" } td { (trials.len()) } }
            }
        }
        p { (thumb::key()) }
        h2 { "Replay" }
        @match chosen {
            Some(n) => {
                p.muted {
                    "Trial " (n) @if Some(n) == best { " (its best, the one its fitness is)" }
                    "; any other: the replay links in the trials table."
                }
                div #replay data-src=(format!("/db/{d}/robot/{id}/replay/{n}")) {
                    p.muted { "Re-simulating trial " (n) "… (needs JavaScript; or open "
                        a href=(format!("/db/{d}/robot/{id}/replay/{n}")) { "the replay alone" } ")" }
                }
            }
            None => p.muted { "No trial stored." },
        }
        h2 { "Ancestry back to generation 0" }
        div.chain {
            @for step in ancestry.iter().rev() {
                div class=(if step.robot_id == id { "card parent" } else { "card" }) {
                    a href=(format!("/db/{d}/robot/{}", step.robot_id)) { (thumb::body(&step.body, 10)) }
                    div { "gen " (step.generation) }
                    div { a href=(format!("/db/{d}/robot/{}", step.robot_id)) { (step.robot_id) } }
                    div { (fit(step.fitness)) }
                }
            }
        }
        h2 { "Children (" (children.len()) ")" }
        @if children.is_empty() { p.muted { "None stored." } }
        div.chain {
            @for c in &children {
                div.card {
                    a href=(format!("/db/{d}/robot/{}", c.id)) { (thumb::body(&c.body, 10)) }
                    div { a href=(format!("/db/{d}/robot/{}", c.id)) { (c.id) } }
                    div { (fit(c.fitness)) }
                }
            }
        }
        h2 { "Learning curve" }
        div.chart { (PreEscaped(curve)) }
        h2 { "Trials" }
        table {
            tr {
                th { "trial" } th.l { "kind" } th { "fitness" } th.l { "copies" }
                th { "fitness there" } th { "gain here" } th.l { "replay" }
            }
            @for t in &trials {
                tr id=(format!("trial-{}", t.idx)) {
                    td { (t.idx) @if Some(t.idx) == best { " ★" } }
                    td.l { (t.kind.as_str()) }
                    td { (fit(t.fitness)) }
                    td.l {
                        @if let Some(s) = t.source_trial_id {
                            @let parent = s >> crate::ids::TRIAL_BITS;
                            a href=(format!("/db/{d}/robot/{parent}#trial-{}", trial_index(s))) {
                                "robot " (parent) " trial " (trial_index(s))
                            }
                        } @else { "–" }
                    }
                    td { (fit_opt(t.source_fitness)) }
                    td { (fit_opt(t.source_fitness.map(|s| t.fitness - s))) }
                    td.l { a href=(format!("/db/{d}/robot/{id}?trial={}#replay", t.idx)) { "replay" } }
                }
            }
        }
    };
    Ok(layout::page(&title, body, false))
}

/// Fitness by trial index: every trial joined up, inherited trials marked on their own
/// line, and the best so far.
fn learning_chart(trials: &[TrialLine]) -> Chart {
    let point = |t: &TrialLine, y: f64| LinePoint {
        x: t.idx as f64,
        y,
        lo: y,
        hi: y,
    };
    let mut best = f64::NEG_INFINITY;
    let best_so_far: Vec<LinePoint> = trials
        .iter()
        .map(|t| {
            best = best.max(t.fitness);
            point(t, best)
        })
        .collect();
    let line = |label: &str, colour, dash, markers, points| ChartLine {
        label: label.into(),
        colour,
        dash,
        band: false,
        markers,
        points,
    };
    let mut lines = vec![
        line(
            "every trial",
            RGBColor(0, 0, 0),
            Dash::Solid,
            true,
            trials.iter().map(|t| point(t, t.fitness)).collect(),
        ),
        line(
            "best so far",
            RGBColor(0, 60, 255),
            Dash::Dashed,
            false,
            best_so_far,
        ),
    ];
    let inherited: Vec<LinePoint> = trials
        .iter()
        .filter(|t| t.kind == TrialKind::Inherited)
        .map(|t| point(t, t.fitness))
        .collect();
    if !inherited.is_empty() {
        lines.push(line(
            "inherited trials",
            RGBColor(200, 30, 30),
            Dash::Dotted,
            true,
            inherited,
        ));
    }
    Chart {
        notes: vec![
            "Fitness of each trial of the lifetime (voxel lengths towards the goal).".into(),
            "Red: trials that copy a parent's trial (Lamarckian inheritance).".into(),
        ],
        x_label: "Trial".into(),
        y_label: "Fitness (voxel lengths)".into(),
        x_numbers: true,
        panels: vec![Panel {
            title: "Learning curve".into(),
            lines,
        }],
        columns: 1,
    }
}
