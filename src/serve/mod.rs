//! `lamarck serve`: a read-only web server over one or more lineage databases, to watch a
//! study while `lamarck run` writes it, compare its conditions and walk its lineage in the
//! browser.
//!
//! Pages (server-rendered HTML with inline SVG; a little plain JavaScript refreshes live pages,
//! loads replays and drives their controls; nothing is fetched from the internet):
//! - `/`: the study ([`study`]): every run grouped by environment and condition, with what it
//!   is doing (running only while a process holds its database's writer lock) and its pace,
//!   then each environment's compare view.
//! - `/compare/{env}`: one environment's conditions overlaid, raw or smoothed, with per-run
//!   lines, before-learning fitness and `lamarck compare`'s table ([`compare`]).
//! - `/db/{d}/run/{run}`: one run ([`run`]): per-generation statistics and environments.
//! - `/db/{d}/run/{run}/gen/{g}`: one generation ([`generation`]): the population as body
//!   thumbnails sorted by fitness, and what selection picked.
//! - `/db/{d}/robot/{id}`: one robot ([`robot`]): ancestry, children, trials, learning curve
//!   and a replay of a trial ([`replay`]), rendered on demand, checked and cached; its genome
//!   as JSON and the replay as GIF.
//! - `/sql?db=D&q=SELECT…`: one SELECT against one database ([`sql`]), with limits.
//!
//! Every table downloads as CSV or JSON and every figure as SVG through its page's own URL
//! ([`table`]). `{d}` is the database's position in `--db` (0-based). Every database is opened
//! through the store's read-only open (SQLite's read-only mode: a WAL reader never takes the
//! writer's lock; immutable in a directory this process cannot write), and every row is read
//! through the store's read model, so the server is safe beside a running `lamarck run` and
//! cannot change a file. Requests pass the [`http`] gate (a page for every request hyper
//! would refuse with an empty answer) and the [`guard`] (strict `Host`, no cross-site
//! requests). Bad input gets a 4xx page that says what was wrong ([`error::PageError`]).
//!
//! Built on axum (the tokio ecosystem the rest of lamarck runs on, with typed routing and
//! extractors) over hyper, and maud (HTML templates checked at compile time, escaping by
//! default, no template files to ship).

mod cache;
mod compare;
mod error;
mod generation;
mod guard;
mod http;
mod layout;
mod lockdown;
mod replay;
mod request;
mod robot;
mod run;
mod sql;
mod state;
mod study;
mod table;
mod thumb;

pub use cache::ReplayCache;
pub use error::{PageError, ServeError};
pub use sql::{EXAMPLES as SQL_EXAMPLES, encode as percent_encode};
pub use state::AppState;

use crate::shutdown::Shutdown;
use axum::Router;
use axum::routing::get;
use std::net::SocketAddr;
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

/// Opens every database read-only and builds the router, guarded as on loopback; what the
/// tests drive without a socket.
pub async fn app(dbs: &[PathBuf]) -> Result<Router, ServeError> {
    let state = AppState::open(dbs).await?;
    Ok(router(Arc::new(state)))
}

/// The routes over an opened state, guarded as on loopback ([`guard::guard`]).
pub fn router(state: Arc<AppState>) -> Router {
    guarded(state, guard::Listening { loopback: true })
}

/// The routes over an opened state, with the guard for where the server listens.
fn guarded(state: Arc<AppState>, at: guard::Listening) -> Router {
    // What costs seconds of CPU answers only this server's own pages and direct requests.
    let costly = Router::new()
        .route("/sql", get(sql::page))
        .route("/db/{d}/robot/{id}/replay/{trial}", get(replay::fragment))
        .route_layer(axum::middleware::from_fn(guard::same_origin_only));
    Router::new()
        .route("/", get(study::page))
        .route("/compare/{env}", get(compare::page))
        .route("/robot", get(robot::find))
        .route("/db/{d}/run/{run}", get(run::page))
        .route("/db/{d}/run/{run}/gen/{g}", get(generation::page))
        .route("/db/{d}/robot/{id}", get(robot::page))
        .route("/db/{d}/robot/{id}/genome.json", get(robot::genome))
        .route("/app.js", get(layout::script))
        .merge(costly)
        .fallback(error::not_found)
        .method_not_allowed_fallback(error::method_not_allowed)
        .with_state(state)
        .layer(axum::middleware::from_fn_with_state(at, guard::guard))
}

/// The address of a `--bind` value: `IP:PORT`, `[IPv6]:PORT`, or a name (`localhost`) that
/// resolves.
async fn bind_address(bind: &str) -> Result<SocketAddr, ServeError> {
    let bad = |why: &str| ServeError::BadBind {
        bind: bind.to_string(),
        why: why.to_string(),
    };
    if let Ok(a) = bind.parse::<SocketAddr>() {
        return Ok(a);
    }
    let Some((host, port)) = bind.rsplit_once(':') else {
        return Err(bad("it has no :PORT"));
    };
    if port.parse::<u16>().is_err() {
        return Err(bad(&format!("{port:?} is not a port number (0-65535)")));
    }
    if host.eq_ignore_ascii_case("localhost") {
        return Ok(SocketAddr::from((
            [127, 0, 0, 1],
            port.parse().expect("checked"),
        )));
    }
    match tokio::net::lookup_host(bind).await {
        Ok(mut addrs) => addrs
            .next()
            .ok_or_else(|| bad(&format!("{host} resolves to no address"))),
        Err(e) => Err(bad(&format!("{host} does not resolve ({e})"))),
    }
}

/// `lamarck serve`: opens the databases, listens on `cfg.bind` and serves until `shutdown` is
/// requested (the command line requests it on Ctrl-C or SIGTERM). `say` receives the lines to
/// show the user: the address, and a warning when the address is reachable from other machines.
pub async fn serve(
    cfg: ServeConfig,
    shutdown: Shutdown,
    say: impl Fn(&str),
) -> Result<(), ServeError> {
    let addr = bind_address(&cfg.bind).await?;
    lockdown::limit_sqlite_heap();
    let state = Arc::new(AppState::open(&cfg.dbs).await?);
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|cause| ServeError::Bind { addr, cause })?;
    let addr = listener.local_addr().map_err(ServeError::Serve)?;
    let loopback = addr.ip().is_loopback();
    if !loopback {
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
    let app = guarded(state, guard::Listening { loopback });
    http::serve(listener, app, shutdown.requested()).await;
    Ok(())
}
