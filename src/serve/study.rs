//! `/`: the study: every run of every database, grouped by environment and condition, with
//! what each is doing ([`Activity`]: running only while a process holds its database's
//! writer lock) and, while it runs, its pace and time left from its own stored generation
//! timings; then each environment's compare view ([`super::compare`]) with its defaults. The
//! page refreshes itself while a run is running, and stops once none is.

use super::compare::{self, View};
use super::error::PageError;
use super::layout::{self, fit};
use super::request::Params;
use super::run::pace_text;
use super::sql::encode;
use super::state::AppState;
use super::table::{self, Answer, Ask, DataTable, Value};
use crate::report::study::{condition_label, environment_title};
use crate::scenario::Condition;
use crate::store::{Activity, RunPace};
use axum::extract::State;
use axum::response::Response;
use maud::{Markup, html};
use std::collections::BTreeMap;
use std::sync::Arc;

/// One row of the runs table.
struct RunLine {
    db: usize,
    db_name: String,
    run_id: i64,
    condition: Condition,
    repetition: u32,
    activity: Activity,
    advice: Option<String>,
    done: u32,
    planned: u32,
    robots: u64,
    population: usize,
    best: Option<f64>,
    best_robot: Option<i64>,
    pace: Option<RunPace>,
}

impl RunLine {
    /// Robots stored in the generation being run.
    fn in_generation(&self) -> u64 {
        self.robots
            .saturating_sub(u64::from(self.done) * self.population as u64)
    }

    fn seconds_left(&self) -> Option<f64> {
        self.pace
            .filter(|_| self.activity.is_running())
            .map(|p| p.seconds_left(self.done, self.planned, self.robots))
    }
}

/// `GET /` (and its downloads: `format=csv|json` with `table=runs`, `series-ENV` or
/// `comparisons-ENV`; `figure=compare-ENV`).
pub async fn page(State(state): State<Arc<AppState>>, q: Params) -> Result<Response, PageError> {
    let ask = Ask::of(&q)?;
    let mut lines: Vec<RunLine> = Vec::new();
    for db in &state.dbs {
        let runs = db.store.runs().await?;
        let status = db.store.status().await?;
        let paces = db.store.run_paces().await?;
        for run in &runs {
            let info = state.run_info(db, run)?;
            let Some(st) = status.iter().find(|s| s.run_id == run.id) else {
                continue; // created between the two reads; the next refresh shows it
            };
            lines.push(RunLine {
                db: db.index,
                db_name: db.name(),
                run_id: run.id,
                condition: info.condition.clone(),
                repetition: run.run.repetition,
                activity: st.activity,
                advice: st.activity.advice(&db.path),
                done: st.generations_done,
                planned: st.generations_planned,
                robots: st.robots,
                population: info.scenario.evolution.population,
                best: st.best_fitness,
                best_robot: st.best_robot,
                pace: paces.get(&run.id).copied(),
            });
        }
    }
    let (curves, notes) = compare::curves(&state).await?;
    let live = lines.iter().any(|l| l.activity.is_running());
    let mut tables = vec![runs_table(&lines)];
    let mut figures = Vec::new();
    let mut sections = Vec::new();
    for (env, example) in compare::environments(&curves) {
        let view = View::default_of(&compare::conditions_of(&curves, &env));
        let s = compare::section(&curves, &env, &example, &view)?;
        tables.push(s.series.clone().renamed(&format!("series-{env}")));
        tables.push(s.table.clone().renamed(&format!("comparisons-{env}")));
        figures.push((format!("compare-{env}"), s.svg.clone()));
        sections.push((env, view, s));
    }
    let stopped = lines
        .iter()
        .filter(|l| matches!(l.activity, Activity::Stopped | Activity::Interrupted))
        .count();
    let body = html! {
        h1 { "Study" }
        p.muted {
            (layout::count(lines.len(), "run", "runs")) " in "
            (layout::count(state.dbs.len(), "database", "databases")) ": "
            @for (i, db) in state.dbs.iter().enumerate() {
                @if i > 0 { ", " }
                (db.index) " = " (db.path.display())
            }
            @if live { " · refreshing every 5 s while a run is running" }
            " · " (table::links("/", "runs"))
        }
        @if stopped > 0 {
            p.error {
                (layout::count(stopped, "run is", "runs are")) " stopped before finishing; "
                code { "lamarck resume --db FILE" } " continues them (the status column says which)."
            }
        }
        @for n in &notes { p.error { (n) } }
        (runs_table_html(&lines))
        h2 { "Compare conditions" }
        @if sections.is_empty() {
            p.muted { "No run has a finished generation yet." }
        }
        @for (env, view, s) in &sections {
            h3 {
                (s.title) " · "
                a href=(format!("/compare/{}", encode(env))) { "choose conditions, raw or smoothed, every run's line, last generations →" }
            }
            (compare::render(s, view, "/", &format!("-{env}")))
        }
    };
    Answer {
        title: "Study".into(),
        body,
        live,
        tables,
        figures,
        stem: "study".into(),
    }
    .respond(&ask)
}

/// The runs as data.
fn runs_table(lines: &[RunLine]) -> DataTable {
    let mut t = DataTable::new(
        "runs",
        &[
            "database",
            "run_id",
            "condition",
            "repetition",
            "status",
            "generations_done",
            "generations_planned",
            "robots",
            "best_fitness",
            "best_robot",
            "seconds_per_generation",
            "seconds_left",
        ],
    );
    for l in lines {
        t.push(vec![
            Value::Int(l.db as i64),
            Value::Int(l.run_id),
            Value::text(l.condition.name()),
            Value::Int(i64::from(l.repetition)),
            Value::text(l.activity.as_str()),
            Value::Int(i64::from(l.done)),
            Value::Int(i64::from(l.planned)),
            Value::Int(l.robots as i64),
            Value::real(l.best),
            Value::int(l.best_robot),
            Value::real(
                l.pace
                    .filter(|_| l.activity.is_running())
                    .map(|p| p.seconds_per_generation),
            ),
            Value::real(l.seconds_left()),
        ]);
    }
    t
}

/// The runs grouped by environment (in the report's order) and condition.
fn runs_table_html(lines: &[RunLine]) -> Markup {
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
                        th { "this generation" } th.l { "pace" }
                    }
                    @for l in runs {
                        tr class=(if l.activity.is_running() { "running" } else { "" }) {
                            td.l { a href=(format!("/db/{}/run/{}", l.db, l.run_id)) { "run " (l.run_id) } }
                            td.l { (l.db_name) }
                            td { (l.repetition) }
                            td.l {
                                (l.activity.as_str())
                                @if let Some(a) = &l.advice { br; span.muted { (a) } }
                            }
                            td { (l.done) " / " (l.planned) }
                            td {
                                @match (l.best, l.best_robot) {
                                    (Some(b), Some(id)) => a href=(format!("/db/{}/robot/{id}", l.db)) { (fit(b)) },
                                    (Some(b), None) => (fit(b)),
                                    (None, _) => "–",
                                }
                            }
                            td {
                                @if l.activity.is_running() && l.population > 0 {
                                    (l.in_generation()) " / " (l.population) " robots"
                                } @else { "–" }
                            }
                            td.l {
                                @if l.activity.is_running() {
                                    (pace_text(l.pace.as_ref(), l.done, l.planned, l.robots))
                                } @else { "–" }
                            }
                        }
                    }
                }
            }
        }
    }
}
