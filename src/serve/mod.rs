//! `lamarck serve`: a read-only web server over one or more lineage databases, to watch a
//! study while `lamarck run` writes it and to walk its lineage in the browser.
//!
//! Pages (server-rendered HTML with inline SVG; a little plain JavaScript refreshes live pages
//! and loads replays; nothing is fetched from the internet):
//! - `/`: the study ([`study`]): every run grouped by environment and condition, with the
//!   report's fitness and before-learning figures.
//! - `/db/{d}/run/{run}`: one run ([`run`]): per-generation statistics and environments.
//! - `/db/{d}/run/{run}/gen/{g}`: one generation ([`generation`]): the population as body
//!   thumbnails sorted by fitness, and what selection picked.
//! - `/db/{d}/robot/{id}`: one robot ([`robot`]): ancestry, children, trials, learning curve
//!   and a replay of a trial ([`replay`]), rendered on demand, checked and cached.
//! - `/sql?db=D&q=SELECT…`: one SELECT against one database ([`sql`]), with limits.
//!
//! `{d}` is the database's position in `--db` (0-based). Every database is opened read-only
//! (SQLite's read-only mode: a WAL reader never takes the writer's lock), so the server is
//! safe beside a running `lamarck run` and cannot change a file. Bad input (an unknown or
//! malformed id, a statement that is not one SELECT, an unknown path) gets a 4xx page that
//! says what was wrong ([`error::PageError`]).
//!
//! Built on axum (the tokio ecosystem the rest of lamarck runs on, with typed routing and
//! extractors) and maud (HTML templates checked at compile time, escaping by default, no
//! template files to ship).

pub mod error;
pub mod generation;
pub mod layout;
pub mod queries;
pub mod replay;
pub mod robot;
pub mod run;
pub mod sql;
pub mod state;
pub mod study;
pub mod thumb;

pub use error::{PageError, ServeError};
pub use state::AppState;

use axum::Router;
use axum::routing::get;
use std::path::PathBuf;
use std::sync::Arc;

/// Options of `lamarck serve`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ServeConfig {
    /// The lineage databases, in `--db` order (their index is `{d}` in the URLs).
    pub dbs: Vec<PathBuf>,
    /// `HOST:PORT` to listen on (port 0 picks a free one).
    pub bind: String,
}

/// The default `--bind`: loopback only, so nobody else on the network can read the study.
pub const DEFAULT_BIND: &str = "127.0.0.1:8080";

/// Opens every database read-only and builds the router; what [`serve`] listens with, and
/// what the tests drive without a socket.
pub async fn app(dbs: &[PathBuf]) -> Result<Router, ServeError> {
    let state = AppState::open(dbs).await?;
    Ok(router(Arc::new(state)))
}

/// The routes over an opened state.
pub fn router(state: Arc<AppState>) -> Router {
    Router::new()
        .route("/", get(study::page))
        .route("/db/{d}/run/{run}", get(run::page))
        .route("/db/{d}/run/{run}/gen/{g}", get(generation::page))
        .route("/db/{d}/robot/{id}", get(robot::page))
        .route("/db/{d}/robot/{id}/replay/{trial}", get(replay::fragment))
        .route("/sql", get(sql::page))
        .route("/app.js", get(layout::script))
        .fallback(error::not_found)
        .with_state(state)
}

/// `lamarck serve`: opens the databases, listens on `cfg.bind` and serves until Ctrl-C or
/// SIGTERM. `say` receives the lines to show the user: the address, and a warning when the
/// address is reachable from other machines.
pub async fn serve(cfg: ServeConfig, say: impl Fn(&str)) -> Result<(), ServeError> {
    let app = app(&cfg.dbs).await?;
    let listener = tokio::net::TcpListener::bind(&cfg.bind)
        .await
        .map_err(|cause| ServeError::Bind {
            bind: cfg.bind.clone(),
            cause,
        })?;
    let addr = listener.local_addr().map_err(ServeError::Serve)?;
    if !addr.ip().is_loopback() {
        say(&format!(
            "warning: listening on {addr}, not a loopback address: the lineage data is \
             readable by anyone who can reach this machine on port {}",
            addr.port()
        ));
    }
    say(&format!(
        "serving {} database(s) on http://{addr}/ (read-only; Ctrl-C stops)",
        cfg.dbs.len()
    ));
    let app = if addr.ip().is_loopback() {
        app.layer(axum::middleware::from_fn(loopback_host_only))
    } else {
        app
    };
    axum::serve(listener, app)
        .with_graceful_shutdown(shutdown())
        .await
        .map_err(ServeError::Serve)
}

/// On a loopback address, answers only requests whose `Host` is a loopback name or address:
/// a web page from elsewhere cannot read the study through a DNS name re-pointed at
/// 127.0.0.1 (DNS rebinding), since its requests carry that name as their `Host`.
async fn loopback_host_only(
    req: axum::extract::Request,
    next: axum::middleware::Next,
) -> axum::response::Response {
    use axum::response::IntoResponse;
    let host = req
        .headers()
        .get(axum::http::header::HOST)
        .and_then(|h| h.to_str().ok())
        .unwrap_or("");
    if is_loopback_host(host) {
        next.run(req).await
    } else {
        PageError {
            status: axum::http::StatusCode::FORBIDDEN,
            message: format!(
                "this server listens on loopback and answers only to localhost, 127.0.0.1 or                  [::1], not to Host {host:?} (a guard against DNS rebinding)"
            ),
        }
        .into_response()
    }
}

/// Whether a `Host` header value (with or without a port) names this machine's loopback.
pub fn is_loopback_host(host: &str) -> bool {
    let name = if let Some(rest) = host.strip_prefix('[') {
        rest.split(']').next().unwrap_or("")
    } else {
        host.rsplit_once(':').map_or(host, |(h, _)| h)
    };
    name.eq_ignore_ascii_case("localhost")
        || name
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// Resolves on Ctrl-C or SIGTERM.
async fn shutdown() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}

#[cfg(test)]
mod tests {
    use super::is_loopback_host;

    #[test]
    fn only_loopback_hosts_pass_the_rebinding_guard() {
        for ok in [
            "127.0.0.1:8080",
            "localhost:8080",
            "LOCALHOST",
            "[::1]:8080",
            "127.1.2.3",
        ] {
            assert!(is_loopback_host(ok), "{ok}");
        }
        for bad in [
            "evil.example",
            "evil.example:8080",
            "192.168.1.5:8080",
            "",
            "[::2]:80",
        ] {
            assert!(!is_loopback_host(bad), "{bad}");
        }
    }
}
