//! `/db/{d}/robot/{id}`: one robot: body, fitness, before-learning fitness, seed; its ancestry
//! back to generation 0; its children; every trial (an inherited one links the parent's trial
//! it copies, with the fitness there and the gain here); the learning curve; a replay of its
//! best trial (or the one asked for with `?trial=N`) with pause and a step slider, also as a
//! GIF; and a trial's genome as the JSON `lamarck evaluate --genome` reads
//! (`/db/{d}/robot/{id}/genome.json?trial=N`). `/robot?id=ID` finds a robot by id.

use super::error::PageError;
use super::layout::{self, fit, fit_opt};
use super::replay::best_index;
use super::request::{Params, Segments, parse, robot_id};
use super::state::AppState;
use super::table::{self, Answer, Ask, DataTable, Value, disposition};
use super::thumb;
use crate::episode::EpisodeSpec;
use crate::ids::{split_robot_id, trial_index, trial_robot};
use crate::learn::TrialKind;
use crate::report::chart::{Chart, ChartLine, Dash, LinePoint, Panel, chart_svg};
use crate::scenario::LearnerKind;
use crate::store::{LineageStep, RobotView, TrialView};
use crate::terrain::Terrain;
use axum::extract::State;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Redirect, Response};
use maud::{PreEscaped, html};
use plotters::style::RGBColor;
use std::sync::Arc;

/// The robot, or a 404 naming what its id says it would be.
async fn stored_robot(db: &super::state::Db, id: i64) -> Result<RobotView, PageError> {
    db.store.robot(id).await?.ok_or_else(|| {
        let (run, g, slot) = split_robot_id(id).expect("checked by robot_id");
        PageError::not_found(format!(
            "{} has no robot {id} (run {run}, generation {g}, slot {slot})",
            db.path.display()
        ))
    })
}

/// The trial index asked for with `trial=` (an index the robot has), or its best.
fn chosen_trial(q: &Params, id: i64, trials: &[TrialView]) -> Result<Option<u32>, PageError> {
    match q.get("trial") {
        None => Ok(best_index(trials)),
        Some(raw) => {
            let n: u32 = parse("trial", raw, "a trial index (trials.idx)")?;
            if !trials.iter().any(|t| t.idx == n) {
                return Err(PageError::not_found(format!(
                    "robot {id} has trials 0 to {}, not {n}",
                    trials.len().saturating_sub(1)
                )));
            }
            Ok(Some(n))
        }
    }
}

/// `GET /robot?id=ID[&db=D]`: the header's robot box. Redirects to the robot's page in the
/// database that has it; lists them when several do (run ids repeat across databases).
pub async fn find(State(state): State<Arc<AppState>>, q: Params) -> Result<Response, PageError> {
    let raw = q.get("id").unwrap_or_default();
    let id = robot_id(raw)?;
    let dbs: Vec<&super::state::Db> = match q.get("db") {
        Some(d) => vec![state.db(d)?],
        None => state.dbs.iter().collect(),
    };
    let mut found = Vec::new();
    for db in dbs {
        if db.store.robot(id).await?.is_some() {
            found.push(db);
        }
    }
    match found.as_slice() {
        [] => {
            let (run, g, slot) = split_robot_id(id).expect("checked by robot_id");
            Err(PageError::not_found(format!(
                "no database of this server has robot {id} (run {run}, generation {g}, slot {slot})"
            )))
        }
        [db] => Ok(Redirect::to(&format!("/db/{}/robot/{id}", db.index)).into_response()),
        several => {
            let body = html! {
                h1 { "Robot " (id) }
                p { "Several databases have a robot " (id) " (run ids repeat across databases):" }
                ul {
                    @for db in several {
                        li { a href=(format!("/db/{}/robot/{id}", db.index)) { (db.index) " = " (db.path.display()) } }
                    }
                }
            };
            Ok(layout::page(&format!("Robot {id}"), body, false).into_response())
        }
    }
}

/// `GET /db/{d}/robot/{id}?trial=N` (and `format=csv|json` with `table=trials|ancestry|
/// children`, `figure=learning`).
pub async fn page(
    State(state): State<Arc<AppState>>,
    Segments((d, id)): Segments<(String, String)>,
    q: Params,
) -> Result<Response, PageError> {
    let ask = Ask::of(&q)?;
    let db = state.db(&d)?;
    let id = robot_id(&id)?;
    let robot = stored_robot(db, id).await?;
    let run = db.store.run(robot.run_id).await?.ok_or_else(|| {
        PageError::internal(format!(
            "robot {id} names run {}, which is absent",
            robot.run_id
        ))
    })?;
    let info = state.run_info(db, &run)?;
    let trials = db.store.trial_views(id).await?;
    let best = best_index(&trials);
    let chosen = chosen_trial(&q, id, &trials)?;
    let ancestry = db.store.lineage(id).await?;
    let chain = ancestry
        .iter()
        .map(|s| db.store.decode_body(s.robot_id, &s.body))
        .collect::<Result<Vec<_>, _>>()?;
    let children = db.store.children(id).await?;
    let generation = db.store.generation(robot.run_id, robot.generation).await?;
    let d = db.index;
    let base = format!("/db/{d}/run/{}", robot.run_id);
    let here = format!("/db/{d}/robot/{id}");
    let title = format!("Robot {id}");
    let curve = chart_svg(&learning_chart(&trials))?;
    let evaluate = generation.as_ref().and_then(|g| {
        let spec = info.scenario.episode_spec(&info.condition, g.goal);
        let terrain = db.store.terrain(g).ok()?;
        Some(evaluate_command(
            &robot,
            &spec,
            &terrain,
            info.condition.learner,
        ))
    });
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
                tr { th.l { "body" } td.l { code { (robot.body_text) } } }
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
                    "; any other: the replay links in the trials table. "
                    a href=(format!("{here}/replay/{n}.gif")) download { "GIF" }
                    " · "
                    a href=(format!("{here}/genome.json?trial={n}")) download { "genome (JSON)" }
                }
                div #replay data-src=(format!("{here}/replay/{n}")) {
                    p.muted { "Re-simulating trial " (n) "… (needs JavaScript; or open "
                        a href=(format!("{here}/replay/{n}")) { "the replay alone" } ")" }
                }
                @if let Some(cmd) = &evaluate {
                    p.muted { "To score this genome yourself: " code { (cmd.line(n)) } " " (cmd.note) }
                }
            }
            None => p.muted { "No trial stored." },
        }
        h2 { "Ancestry back to generation 0 " (table::links(&here, "ancestry")) }
        div.chain {
            @for (step, body) in ancestry.iter().zip(&chain).rev() {
                div class=(if step.robot_id == id { "card parent" } else { "card" }) {
                    a href=(format!("/db/{d}/robot/{}", step.robot_id)) { (thumb::body(body, 10)) }
                    div { "gen " (step.generation) }
                    div { a href=(format!("/db/{d}/robot/{}", step.robot_id)) { (step.robot_id) } }
                    div { (fit(step.fitness)) }
                }
            }
        }
        h2 { "Children (" (children.len()) ") " (table::links(&here, "children")) }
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
        h2 { "Learning curve " (table::figure_link(&here, "learning")) }
        div.chart { (PreEscaped(&curve)) }
        h2 { "Trials " (table::links(&here, "trials")) }
        table {
            tr {
                th { "trial" } th.l { "kind" } th { "fitness" } th.l { "copies" }
                th { "fitness there" } th { "gain here" } th.l { "replay" } th.l { "genome" }
            }
            @for t in &trials {
                tr id=(format!("trial-{}", t.idx)) {
                    td { (t.idx) @if Some(t.idx) == best { " ★" } }
                    td.l { (t.kind.as_str()) }
                    td { (fit(t.fitness)) }
                    td.l {
                        @if let Some(s) = t.source_trial_id {
                            @let parent = trial_robot(s);
                            a href=(format!("/db/{d}/robot/{parent}#trial-{}", trial_index(s))) {
                                "robot " (parent) " trial " (trial_index(s))
                            }
                        } @else { "–" }
                    }
                    td { (fit_opt(t.source_fitness)) }
                    td { (fit_opt(t.source_fitness.map(|s| t.fitness - s))) }
                    td.l { a href=(format!("{here}?trial={}#replay", t.idx)) { "replay" } }
                    td.l { a href=(format!("{here}/genome.json?trial={}", t.idx)) download { "JSON" } }
                }
            }
        }
    };
    Answer {
        title,
        body,
        live: false,
        tables: vec![
            trials_table(&trials),
            ancestry_table(&ancestry),
            super::generation::robots_table(&children).renamed("children"),
        ],
        figures: vec![("learning".into(), curve)],
        stem: format!("db{d}-robot{id}"),
    }
    .respond(&ask)
}

/// How a trial's genome is evaluated with `lamarck evaluate`, and whether that gives the
/// stored fitness.
struct Evaluate {
    /// The command up to `--genome`.
    head: String,
    /// The robot (for the genome file's name).
    robot: i64,
    /// Whether it reproduces the stored fitness, and why not when it does not.
    note: &'static str,
}

impl Evaluate {
    fn line(&self, trial: u32) -> String {
        format!("{} --genome {}", self.head, genome_file(self.robot, trial))
    }
}

/// The genome download's file name.
fn genome_file(robot: i64, trial: u32) -> String {
    format!("robot-{robot}-trial-{trial}.json")
}

/// The `lamarck evaluate` line of the robot's body in its generation's episode.
fn evaluate_command(
    robot: &RobotView,
    spec: &EpisodeSpec,
    terrain: &Terrain,
    learner: LearnerKind,
) -> Evaluate {
    let cli = EpisodeSpec {
        steps: spec.steps,
        goal: spec.goal,
        sensor: spec.sensor,
        ..EpisodeSpec::default()
    };
    let mut head = format!(
        "lamarck evaluate --body {} --goal {} --steps {}",
        robot.body_text,
        thumb::goal_name(spec.goal),
        spec.steps
    );
    if spec.sensor {
        head.push_str(" --sensor");
    }
    let note = if learner == LearnerKind::Rl {
        "(an RL trial learns during its episode, so this scores the genome without that learning)"
    } else if !matches!(terrain, Terrain::Flat) {
        "(this generation's rugged profile is its own, not one that --terrain rugged --seed draws, so the fitness differs)"
    } else if cli != *spec {
        "(this scenario changes episode settings `evaluate` does not take, so the fitness may differ)"
    } else {
        "gives the stored fitness."
    };
    Evaluate {
        head,
        robot: robot.id,
        note,
    }
}

/// `GET /db/{d}/robot/{id}/genome.json?trial=N`: the genome trial N (default: the best)
/// evaluated, as the JSON array `lamarck evaluate --genome FILE` reads (full precision).
pub async fn genome(
    State(state): State<Arc<AppState>>,
    Segments((d, id)): Segments<(String, String)>,
    q: Params,
) -> Result<Response, PageError> {
    let db = state.db(&d)?;
    let id = robot_id(&id)?;
    stored_robot(db, id).await?;
    let trials = db.store.trial_views(id).await?;
    let n = chosen_trial(&q, id, &trials)?
        .ok_or_else(|| PageError::not_found(format!("robot {id} has no trials stored")))?;
    let genome = db
        .store
        .trial_genome(id, n)
        .await?
        .ok_or_else(|| PageError::not_found(format!("robot {id} has no trial {n}")))?;
    let text = serde_json::to_string(&genome)
        .map_err(|e| PageError::internal(format!("the genome is not JSON: {e}")))?;
    let mut res = (
        StatusCode::OK,
        [(header::CONTENT_TYPE, "application/json")],
        format!("{text}\n"),
    )
        .into_response();
    disposition(&mut res, "attachment", &genome_file(id, n));
    Ok(res)
}

fn trials_table(trials: &[TrialView]) -> DataTable {
    let mut t = DataTable::new(
        "trials",
        &[
            "trial",
            "kind",
            "fitness",
            "source_trial_id",
            "source_robot",
            "source_fitness",
            "gain",
        ],
    );
    for x in trials {
        t.push(vec![
            Value::Int(i64::from(x.idx)),
            Value::text(x.kind.as_str()),
            Value::Real(x.fitness),
            Value::int(x.source_trial_id),
            Value::int(x.source_trial_id.map(trial_robot)),
            Value::real(x.source_fitness),
            Value::real(x.source_fitness.map(|s| x.fitness - s)),
        ]);
    }
    t
}

fn ancestry_table(steps: &[LineageStep]) -> DataTable {
    let mut t = DataTable::new(
        "ancestry",
        &[
            "depth",
            "robot",
            "generation",
            "slot",
            "body",
            "fitness",
            "before_fitness",
            "inherited_trials",
            "inherited_improved",
        ],
    );
    for (depth, s) in steps.iter().enumerate() {
        t.push(vec![
            Value::Int(depth as i64),
            Value::Int(s.robot_id),
            Value::Int(i64::from(s.generation)),
            Value::Int(i64::from(s.slot)),
            Value::text(&s.body),
            Value::Real(s.fitness),
            Value::real(s.before_fitness),
            Value::Int(i64::from(s.inherited_trials)),
            Value::Int(i64::from(s.inherited_improved)),
        ]);
    }
    t
}

/// Fitness by trial index: every trial joined up, inherited trials marked on their own
/// line, and the best so far.
fn learning_chart(trials: &[TrialView]) -> Chart {
    let point = |t: &TrialView, y: f64| LinePoint {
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
