//! Replays in the robot page: a stored trial re-simulated on demand with `lamarck replay`'s
//! exactness check ([`crate::report::replay::record`]), drawn as the same animated SVG (with
//! pause and a step slider, wired by the page script), and cached by (database, robot,
//! trial); or drawn as `lamarck replay --out x.gif` draws it (`/replay/N.gif`, not cached: a
//! download).
//!
//! A replay costs one episode (BO) or up to a whole RL lifetime, far more than a page, so the
//! robot page loads it separately (`/db/{d}/robot/{id}/replay/{trial}`, an HTML fragment).
//! Simulations run in `spawn_blocking` behind a semaphore of half the cores, so a burst of
//! replay requests queues instead of starving the pages; requests for a replay being
//! rendered wait for that one rendering rather than starting another.

use super::error::PageError;
use super::layout::fit;
use super::request::{Segments, parse, robot_id};
use super::state::AppState;
use super::table::disposition;
use crate::report::ReportError;
use crate::report::render::{svg_text, write_gif};
use crate::report::replay::{Recorded, TrialChoice, load_trial, record};
use crate::store::TrialView;
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use maud::{PreEscaped, html};
use std::path::PathBuf;
use std::sync::Arc;

/// Pixel size of a replay.
const SIZE: (u32, u32) = (720, 360);

/// `GET /db/{d}/robot/{id}/replay/{trial}`: `trial` is an index or `best`, with `.gif` for
/// the GIF.
pub async fn fragment(
    State(state): State<Arc<AppState>>,
    Segments((d, id, trial)): Segments<(String, String, String)>,
) -> Result<Response, PageError> {
    let db = state.db(&d)?;
    let id = robot_id(&id)?;
    if db.store.robot(id).await?.is_none() {
        return Err(PageError::not_found(format!(
            "{} has no robot {id}",
            db.path.display()
        )));
    }
    let trials = db.store.trial_views(id).await?;
    let (raw, gif) = match trial.strip_suffix(".gif") {
        Some(t) => (t, true),
        None => (trial.as_str(), false),
    };
    let idx = match raw {
        "best" => best_index(&trials)
            .ok_or_else(|| PageError::not_found(format!("robot {id} has no trials stored")))?,
        raw => {
            let n: u32 = parse(
                "trial",
                raw,
                "a trial index (trials.idx) or best, optionally with .gif",
            )?;
            if !trials.iter().any(|t| t.idx == n) {
                return Err(PageError::not_found(format!(
                    "robot {id} has trials 0 to {}, not {n}",
                    trials.len().saturating_sub(1)
                )));
            }
            n
        }
    };
    let path = db.path.clone();
    if gif {
        let bytes = state.replays.gif(render_gif(path, id, idx)).await?;
        let mut res = ([(header::CONTENT_TYPE, "image/gif")], bytes).into_response();
        disposition(&mut res, "inline", &format!("robot-{id}-trial-{idx}.gif"));
        return Ok(res);
    }
    let html = state
        .replays
        .get((db.index, id, idx), render(path, id, idx))
        .await;
    Ok(html! { (PreEscaped(html.as_str())) }.into_response())
}

/// The best trial's index, chosen as the learners choose it (the earliest among equals).
pub fn best_index(trials: &[TrialView]) -> Option<u32> {
    let mut best: Option<&TrialView> = None;
    for t in trials {
        if best.is_none_or(|b| t.fitness > b.fitness) {
            best = Some(t);
        }
    }
    best.map(|t| t.idx)
}

/// Re-simulates a trial (with the exactness check) and encodes it as `lamarck replay`'s GIF.
async fn render_gif(db: PathBuf, robot: i64, idx: u32) -> Result<Vec<u8>, PageError> {
    let t = load_trial(&db, robot, TrialChoice::Index(idx)).await?;
    let every = t.life.spec.control_every;
    tokio::task::spawn_blocking(move || {
        let r = record(&t, every, SIZE)?;
        // The GIF encoder writes a file; a private temporary one, read back and removed.
        let dir = std::env::temp_dir().join(format!(
            "lamarck-serve-{}-{robot}-{idx}-{}",
            std::process::id(),
            GIFS.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).map_err(ReportError::io(&dir))?;
        let file = dir.join("replay.gif");
        let written = write_gif(&r.scene, &file)
            .and_then(|()| std::fs::read(&file).map_err(ReportError::io(&file)));
        let _ = std::fs::remove_dir_all(&dir);
        written
    })
    .await
    .map_err(|e| PageError::internal(format!("the replay task failed: {e}")))?
    .map_err(PageError::from)
}

/// Numbers the temporary GIF folders of this process.
static GIFS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Re-simulates and draws one trial; failures (a mismatch included) become the fragment's
/// message, since they are the answer to "does this replay reproduce the database". `Err`
/// for a failure to read the database (locked, damaged, gone), which the cache must not
/// keep: it may pass, where a mismatch or another world's trial is the answer for good.
async fn render(db: PathBuf, robot: i64, idx: u32) -> Result<String, String> {
    let result: Result<(Recorded, f64, String), ReportError> = async {
        let t = load_trial(&db, robot, TrialChoice::Index(idx)).await?;
        let stored = t.trial().trial.fitness;
        let kind = t.trial().trial.kind.as_str().to_string();
        let every = t.life.spec.control_every;
        tokio::task::spawn_blocking(move || record(&t, every, SIZE))
            .await
            .map_err(|e| ReportError::Data(format!("the replay task failed: {e}")))?
            .map(|r| (r, stored, kind))
    }
    .await;
    let keep = match &result {
        Ok(_) => true,
        Err(e) => matches!(
            e,
            ReportError::Mismatch { .. } | ReportError::OtherWorld { .. }
        ),
    };
    let m = match result {
        Ok((r, stored, kind)) => html! {
            div.replay {
                div.replay-controls hidden {
                    button type="button" { "Pause" } " "
                    input type="range" min="0" max="0" value="0" step="1" aria-label="frame";
                    " " output { "frame 1" }
                }
                (PreEscaped(svg_text(&r.scene)))
                p.ok {
                    "Exact: trial " (idx) " (" (kind) ") re-simulated to fitness " (format!("{:?}", r.fitness))
                    ", bit for bit the stored " (format!("{stored:?}")) "."
                }
                p.muted { "Re-simulated: " (r.method) " · " (r.scene.frames.len()) " frames · fitness " (fit(r.fitness)) }
            }
        },
        Err(e) => html! {
            div.replay {
                p.error { "Replay of trial " (idx) " failed: " (e.to_string()) }
            }
        },
    };
    if keep {
        Ok(m.into_string())
    } else {
        Err(m.into_string())
    }
}
