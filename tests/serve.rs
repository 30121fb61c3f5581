//! `lamarck serve` against a database of the tiny scenario (its 4 runs: both learners, both
//! inheritances, rugged and bidirectional): every route's status and key content, the bad
//! inputs, the SQL page's locks, and reads while a run writes. Most requests go through the
//! router in-process; the CLI tests start the binary and speak HTTP to it on loopback.

use crate::common;

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode};
use common::{TINY, lamarck, s};
use lamarck::ids::{TRIAL_BITS, split_robot_id, trial_index};
use lamarck::store::Store;
use sqlx::Row;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};
use tower::ServiceExt;

/// The tiny scenario's database, made once per test process.
fn fixture() -> &'static Path {
    static DB: OnceLock<PathBuf> = OnceLock::new();
    DB.get_or_init(|| {
        let dir =
            Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("serve-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let db = dir.join("tiny.db");
        common::run_ok(&["run", TINY, "--db", s(&db), "--threads", "2"]);
        db
    })
}

async fn app() -> Router {
    lamarck::serve::app(&[fixture().to_path_buf()])
        .await
        .unwrap()
}

/// GETs `uri` as a browser on this machine would (`Host: 127.0.0.1:8080`) with `headers`
/// added; returns the status, the headers and the body.
async fn get_with(
    app: &Router,
    uri: &str,
    headers: &[(&str, &str)],
) -> (StatusCode, axum::http::HeaderMap, Vec<u8>) {
    let mut req = Request::get(uri).header("host", "127.0.0.1:8080");
    for (k, v) in headers {
        req = req.header(*k, *v);
    }
    let res = app
        .clone()
        .oneshot(req.body(Body::empty()).unwrap())
        .await
        .unwrap();
    let status = res.status();
    let head = res.headers().clone();
    let bytes = axum::body::to_bytes(res.into_body(), 64 << 20)
        .await
        .unwrap();
    (status, head, bytes.to_vec())
}

/// GETs `uri`; returns the status and the body.
async fn get(app: &Router, uri: &str) -> (StatusCode, String) {
    let (status, _, body) = get_with(app, uri, &[]).await;
    (status, String::from_utf8(body).unwrap())
}

/// GETs `uri`, which must answer 200; returns the body.
async fn ok(app: &Router, uri: &str) -> String {
    let (status, body) = get(app, uri).await;
    assert_eq!(status, StatusCode::OK, "{uri}: {body}");
    body
}

/// GETs `uri`, which must answer `status` with every needle in the page.
async fn refused(app: &Router, uri: &str, status: StatusCode, needles: &[&str]) {
    let (got, body) = get(app, uri).await;
    assert_eq!(got, status, "{uri}: {body}");
    for n in needles {
        assert!(body.contains(n), "{uri}: expected {n:?} in {body}");
    }
}

/// Runs a query on the fixture (read-only).
async fn query(sql: &str) -> Vec<sqlx::sqlite::SqliteRow> {
    let pool = common::read_only_pool(fixture()).await;
    let rows = sqlx::query(sqlx::AssertSqlSafe(sql.to_string()))
        .fetch_all(&pool)
        .await
        .unwrap();
    pool.close().await;
    rows
}

/// The element of `page` around byte `at`: from the last `start` at or before it through the
/// first `end` after it, for checks that must not match a neighbour's card or row.
fn enclosing<'a>(page: &'a str, at: usize, start: &str, end: &str) -> &'a str {
    let from = if page[at..].starts_with(start) {
        at
    } else {
        page[..at].rfind(start).expect("no enclosing element")
    };
    let to = page[at..].find(end).expect("the element is not closed") + at + end.len();
    &page[from..to]
}

/// `&` as maud escapes it in attributes and text.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
}

#[tokio::test]
async fn the_study_page_lists_every_run_by_environment_and_draws_the_reports_figures() {
    let app = app().await;
    let page = ok(&app, "/").await;
    for condition in [
        "bo-lamarckian-rugged-c10",
        "bo-darwinian-bidirectional",
        "rl-lamarckian-bidirectional-sensor",
        "rl-darwinian-rugged-c20",
    ] {
        assert!(page.contains(condition), "{condition} missing");
    }
    for run in 1..=4 {
        assert!(
            page.contains(&format!("href=\"/db/0/run/{run}\"")),
            "run {run}"
        );
    }
    assert!(page.contains("Rugged terrain, 10 % change per generation"));
    assert!(page.contains("Bidirectional, with direction sensor"));
    assert!(page.contains("3 / 3"), "generations done / planned");
    // Each environment's compare view (4): one chart with fitness and, for a Lamarckian
    // condition, before-learning fitness on the same axes.
    assert_eq!(page.matches("<svg").count(), 4, "{page}");
    assert!(page.contains("BO-Lamarckian (1 run)"), "{page}");
    assert!(
        page.contains("BO-Lamarckian before learning (1 run)"),
        "{page}"
    );
    assert!(!page.contains("1 runs") && !page.contains("1 pages"));
    assert!(page.contains("data-live=\"0\""), "nothing is running");
    assert!(page.contains("href=\"/compare/rugged-c10\""));
}

#[tokio::test]
async fn the_run_page_shows_each_generations_statistics_environment_and_link() {
    let app = app().await;
    let rows = query(
        "SELECT generation, mean_fitness, goal FROM generations WHERE run_id = 2 ORDER BY generation",
    )
    .await;
    let page = ok(&app, "/db/0/run/2").await;
    assert!(page.contains("bo-darwinian-bidirectional"));
    for r in &rows {
        let g: i64 = r.get(0);
        let mean: f64 = r.get(1);
        assert!(
            page.contains(&format!("href=\"/db/0/run/2/gen/{g}\"")),
            "gen {g}"
        );
        assert!(
            page.contains(&format!("{mean:.3}")),
            "mean {mean} of gen {g}"
        );
    }
    // Bidirectional: the goal flips every generation, and both directions are shown.
    assert!(
        page.contains("<td class=\"l\">right</td>") && page.contains("<td class=\"l\">left</td>")
    );
    assert!(page.contains("Population fitness"), "the chart");
}

#[tokio::test]
async fn the_generation_page_sorts_robots_by_fitness_and_marks_what_selection_picked() {
    let app = app().await;
    let page = ok(&app, "/db/0/run/1/gen/0").await;
    let robots = query(
        "SELECT id, fitness, (SELECT count(*) FROM robots c WHERE c.parent_id = r.id) \
         FROM robots r WHERE run_id = 1 AND generation = 0 ORDER BY fitness DESC, slot",
    )
    .await;
    assert_eq!(robots.len(), 4);
    let mut last = 0;
    for (rank, r) in robots.iter().enumerate() {
        let id: i64 = r.get(0);
        let fitness: f64 = r.get(1);
        let children: i64 = r.get(2);
        let at = page
            .find(&format!("robot {id}</a>"))
            .unwrap_or_else(|| panic!("robot {id} missing"));
        assert!(at > last, "robot {id} is out of fitness order");
        last = at;
        // Each figure in this robot's own card, not anywhere on the page.
        // A card's last line is its children count: "children N</div></div>" closes it.
        let card = enclosing(&page, at, "<div class=\"card", "</div></div>");
        assert!(card.contains(&format!("#{} · ", rank + 1)), "{card}");
        assert!(card.contains(&format!("fitness {fitness:.3}")), "{card}");
        assert!(card.contains(&format!("children {children}<")), "{card}");
        assert_eq!(
            card.starts_with("<div class=\"card parent\""),
            children > 0,
            "{card}"
        );
    }
    let parents: i64 =
        query("SELECT count(DISTINCT parent_id) FROM robots WHERE run_id = 1 AND generation = 1")
            .await[0]
            .get(0);
    assert!(parents > 0);
    assert_eq!(
        page.matches("class=\"card parent\"").count() as i64,
        parents
    );
    assert!(page.contains(&format!(
        "{parents} of 4 robots became parents of the 4 robots"
    )));
    // A later generation links each robot's parent.
    let page = ok(&app, "/db/0/run/1/gen/2").await;
    for r in query("SELECT parent_id FROM robots WHERE run_id = 1 AND generation = 2").await {
        let p: i64 = r.get(0);
        assert!(
            page.contains(&format!("href=\"/db/0/robot/{p}\"")),
            "parent {p}"
        );
    }
}

#[tokio::test]
async fn the_robot_page_lists_its_ancestors_children_and_trials() {
    let app = app().await;
    let (run, g) = (1, 2);
    let id: i64 = query(&format!(
        "SELECT id FROM robots WHERE run_id = {run} AND generation = {g} ORDER BY fitness DESC LIMIT 1"
    ))
    .await[0]
        .get(0);
    let store = Store::open_read_only(fixture()).await.unwrap();
    let lineage = store.lineage(id).await.unwrap();
    store.close().await;
    assert_eq!(lineage.len(), 3, "generations 2, 1 and 0");
    let page = ok(&app, &format!("/db/0/robot/{id}")).await;
    for step in &lineage {
        assert!(
            page.contains(&format!("href=\"/db/0/robot/{}\"", step.robot_id)),
            "ancestor {} missing",
            step.robot_id
        );
    }
    // Ancestors run from generation 0 to the robot.
    let chain = page.split("Ancestry back to generation 0").nth(1).unwrap();
    let first = chain
        .find(&format!(">{}</a>", lineage[2].robot_id))
        .unwrap();
    let second = chain
        .find(&format!(">{}</a>", lineage[1].robot_id))
        .unwrap();
    assert!(first < second);
    let trials: Vec<(i64, f64)> = query(&format!(
        "SELECT idx, fitness FROM trials WHERE robot_id = {id} ORDER BY idx"
    ))
    .await
    .iter()
    .map(|r| (r.get(0), r.get(1)))
    .collect();
    assert_eq!(trials.len(), 10, "tiny: 10 BO trials");
    for (idx, f) in &trials {
        let at = page
            .find(&format!("<tr id=\"trial-{idx}\""))
            .unwrap_or_else(|| panic!("trial {idx} missing"));
        let row = enclosing(&page, at, "<tr", "</tr>");
        assert!(row.contains(&format!("{f:.3}")), "trial {idx}: {row}");
    }
    assert!(
        page.contains(&format!("data-src=\"/db/0/robot/{id}/replay/")),
        "replay slot"
    );
    assert!(page.contains("Learning curve"));
    // A generation-0 robot has no parent but lists its children.
    let parent = lineage[1].robot_id;
    let page = ok(&app, &format!("/db/0/robot/{}", lineage[2].robot_id)).await;
    assert!(page.contains("none (generation 0)"));
    assert!(
        page.contains(&format!("href=\"/db/0/robot/{parent}\"")),
        "child {parent}"
    );
}

#[tokio::test]
async fn an_inherited_trial_links_the_parents_trial_it_copies_with_the_fitness_there_and_the_gain()
{
    let app = app().await;
    let rows = query(
        "SELECT t.robot_id, t.idx, t.source_trial_id, t.fitness, s.fitness FROM trials t \
         JOIN trials s ON s.id = t.source_trial_id WHERE t.kind = 'inherited' LIMIT 3",
    )
    .await;
    assert!(!rows.is_empty(), "tiny's Lamarckian runs inherit trials");
    for r in &rows {
        let (robot, idx, source): (i64, i64, i64) = (r.get(0), r.get(1), r.get(2));
        let (here, there): (f64, f64) = (r.get(3), r.get(4));
        let parent = source >> TRIAL_BITS;
        let page = ok(&app, &format!("/db/0/robot/{robot}")).await;
        let row = page
            .split(&format!("id=\"trial-{idx}\""))
            .nth(1)
            .unwrap()
            .split("</tr>")
            .next()
            .unwrap();
        let link = format!(
            "href=\"/db/0/robot/{parent}#trial-{}\"",
            trial_index(source)
        );
        assert!(row.contains(&link), "trial {idx} of {robot}: {row}");
        assert!(row.contains("inherited"));
        assert!(row.contains(&format!("{there:.3}")), "fitness there: {row}");
        assert!(row.contains(&format!("{:.3}", here - there)), "gain: {row}");
        // The linked trial exists on the parent's page.
        let parent_page = ok(&app, &format!("/db/0/robot/{parent}")).await;
        assert!(parent_page.contains(&format!("id=\"trial-{}\"", trial_index(source))));
    }
}

#[tokio::test]
async fn replays_reproduce_the_stored_fitness_and_are_cached() {
    let app = app().await;
    let (id, fitness): (i64, f64) = {
        let r =
            &query("SELECT id, fitness FROM robots WHERE run_id = 1 AND generation = 1 LIMIT 1")
                .await[0];
        (r.get(0), r.get(1))
    };
    let frag = ok(&app, &format!("/db/0/robot/{id}/replay/best")).await;
    assert!(frag.contains("<svg"), "{frag}");
    assert!(frag.contains("Exact:"), "{frag}");
    assert!(
        frag.contains(&format!("{fitness:?}")),
        "the robot's fitness is its best trial's"
    );
    // An RL learning episode (trial 1 of 3) replays exactly too.
    let rl: i64 =
        query("SELECT id FROM robots WHERE run_id = 3 AND generation = 1 LIMIT 1").await[0].get(0);
    let frag = ok(&app, &format!("/db/0/robot/{rl}/replay/1")).await;
    assert!(
        frag.contains("Exact:") && frag.contains("RL learning episode 1"),
        "{frag}"
    );
    // The same state serves it again from the cache.
    let state = std::sync::Arc::new(
        lamarck::serve::AppState::open(&[fixture().to_path_buf()])
            .await
            .unwrap(),
    );
    let router = lamarck::serve::router(state.clone());
    assert!(!state.replays.is_cached(&(0, id, 0)));
    let first = ok(&router, &format!("/db/0/robot/{id}/replay/0")).await;
    assert!(state.replays.is_cached(&(0, id, 0)));
    let again = ok(&router, &format!("/db/0/robot/{id}/replay/0")).await;
    assert_eq!(first, again);
}

#[tokio::test]
async fn bad_ids_and_unknown_paths_get_a_4xx_page_that_says_what_was_wrong() {
    let app = app().await;
    use StatusCode as S;
    refused(&app, "/db/0/run/99", S::NOT_FOUND, &["has no run 99"]).await;
    refused(
        &app,
        "/db/0/run/abc",
        S::BAD_REQUEST,
        &["run id &quot;abc&quot; is not valid"],
    )
    .await;
    refused(
        &app,
        "/db/0/run/-3",
        S::BAD_REQUEST,
        &["run ids are positive"],
    )
    .await;
    refused(
        &app,
        "/db/0/run/1/gen/7",
        S::NOT_FOUND,
        &["run 1 has no generation 7", "0 to 2"],
    )
    .await;
    refused(
        &app,
        "/db/0/run/1/gen/x",
        S::BAD_REQUEST,
        &["generation &quot;x&quot;"],
    )
    .await;
    refused(
        &app,
        "/db/0/run/1/gen/0?page=2",
        S::NOT_FOUND,
        &["page 2 does not exist"],
    )
    .await;
    refused(
        &app,
        "/db/0/run/1?page=zero",
        S::BAD_REQUEST,
        &["page &quot;zero&quot;"],
    )
    .await;
    let missing = lamarck::ids::robot_id(1, 2, 99);
    refused(
        &app,
        &format!("/db/0/robot/{missing}"),
        S::NOT_FOUND,
        &[&format!("has no robot {missing}"), "slot 99"],
    )
    .await;
    refused(
        &app,
        "/db/0/robot/12x",
        S::BAD_REQUEST,
        &["robot id &quot;12x&quot;"],
    )
    .await;
    refused(
        &app,
        "/db/0/robot/5",
        S::BAD_REQUEST,
        &["robot id 5 is not valid"],
    )
    .await;
    let id = lamarck::ids::robot_id(1, 0, 0);
    assert!(split_robot_id(id).is_some());
    refused(
        &app,
        &format!("/db/0/robot/{id}?trial=10"),
        S::NOT_FOUND,
        &["trials 0 to 9, not 10"],
    )
    .await;
    refused(
        &app,
        &format!("/db/0/robot/{id}?trial=best"),
        S::BAD_REQUEST,
        &["trial &quot;best&quot;"],
    )
    .await;
    refused(
        &app,
        &format!("/db/0/robot/{id}/replay/10"),
        S::NOT_FOUND,
        &["not 10"],
    )
    .await;
    refused(
        &app,
        &format!("/db/0/robot/{id}/replay/-1"),
        S::BAD_REQUEST,
        &["trial"],
    )
    .await;
    refused(
        &app,
        "/db/1/run/1",
        S::NOT_FOUND,
        &["there is no database 1", "0 = tiny.db"],
    )
    .await;
    refused(
        &app,
        "/db/one/run/1",
        S::BAD_REQUEST,
        &["database &quot;one&quot;"],
    )
    .await;
    refused(
        &app,
        "/nothing/here",
        S::NOT_FOUND,
        &["there is no page at /nothing/here"],
    )
    .await;
    refused(&app, "/db/0", S::NOT_FOUND, &["there is no page at /db/0"]).await;
    // Segments and query values that do not decode to UTF-8 get this server's page too.
    refused(
        &app,
        "/db/0/run/%FF",
        S::BAD_REQUEST,
        &[
            "the path /db/0/run/%FF is not valid",
            "is not UTF-8 text",
            "lamarck",
        ],
    )
    .await;
    refused(
        &app,
        "/db/0/run/1?page=%FF",
        S::BAD_REQUEST,
        &["page &quot;", "is not valid"],
    )
    .await;
}

#[tokio::test]
async fn the_sql_page_runs_one_select_with_limits_and_refuses_everything_else() {
    let app = app().await;
    let enc = |q: &str| {
        q.bytes()
            .map(|b| {
                if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
                    (b as char).to_string()
                } else {
                    format!("%{b:02X}")
                }
            })
            .collect::<String>()
    };
    let page = ok(&app, "/sql").await;
    assert!(page.contains("Examples"));
    // Every example query runs.
    for (_, q) in lamarck::serve::SQL_EXAMPLES {
        let p = ok(&app, &format!("/sql?db=0&q={}", enc(q))).await;
        assert!(
            p.contains(" rows in ") || p.contains(" row in "),
            "{q}: {p}"
        );
        assert!(
            page.contains(&esc(&format!("q={}", enc(q)))),
            "example link for {q}"
        );
    }
    let p = ok(
        &app,
        &format!("/sql?q={}", enc("SELECT count(*) AS n FROM robots")),
    )
    .await;
    assert!(p.contains(">n</th>") && p.contains(">48</td>"), "{p}");
    let p = ok(
        &app,
        &format!("/sql?q={}", enc("SELECT id FROM runs WHERE id > 100")),
    )
    .await;
    assert!(
        p.contains("0 rows") && p.contains(">id</th>"),
        "columns of an empty result: {p}"
    );
    let many = "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c LIMIT 5000) SELECT x FROM c";
    let p = ok(&app, &format!("/sql?q={}", enc(many))).await;
    assert!(p.contains("1000 rows (the first 1000; more exist)"), "{p}");
    use StatusCode as S;
    for (q, why) in [
        ("DELETE FROM robots", "starts with &quot;DELETE&quot;"),
        ("SELECT 1; DELETE FROM robots", "only one statement"),
        (
            "ATTACH DATABASE '/etc/hostname' AS h",
            "starts with &quot;ATTACH&quot;",
        ),
        ("PRAGMA query_only = 0", "starts with &quot;PRAGMA&quot;"),
        ("SELECT load_extension('/tmp/x.so')", "not allowed here"),
        (
            "WITH x AS (SELECT 1) DELETE FROM robots",
            "not allowed here",
        ),
        ("SELECT nope FROM robots", "no such column"),
    ] {
        refused(&app, &format!("/sql?q={}", enc(q)), S::BAD_REQUEST, &[why]).await;
    }
    refused(
        &app,
        "/sql?db=3&q=SELECT%201",
        S::NOT_FOUND,
        &["no database 3"],
    )
    .await;
    refused(
        &app,
        "/sql?db=x&q=SELECT%201",
        S::BAD_REQUEST,
        &["db &quot;x&quot;"],
    )
    .await;
    // The page says the time limit stopped it: that, not a clock here, is what shows the
    // query was interrupted (a hung query would hang the test instead).
    let forever =
        "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) SELECT count(*) FROM c";
    refused(
        &app,
        &format!("/sql?q={}", enc(forever)),
        S::BAD_REQUEST,
        &["ran longer than 3 s and was stopped"],
    )
    .await;
    // The connection is still usable after the interrupt.
    ok(&app, &format!("/sql?q={}", enc("SELECT 1"))).await;
}

#[tokio::test]
async fn serving_never_writes_to_the_database() {
    let db = fixture();
    let before = std::fs::read(db).unwrap();
    let app = app().await;
    for uri in [
        "/",
        "/db/0/run/1",
        "/db/0/run/1/gen/1",
        "/sql?q=DELETE%20FROM%20robots",
        "/sql?q=SELECT%201",
    ] {
        let _ = get(&app, uri).await;
    }
    let id = lamarck::ids::robot_id(1, 1, 0);
    ok(&app, &format!("/db/0/robot/{id}")).await;
    assert_eq!(std::fs::read(db).unwrap(), before, "the file changed");
}

/// A `lamarck serve` process, stopped (killed and waited for) when dropped, so a failing
/// test leaves no server behind.
struct Server(std::process::Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `lamarck serve` with `args`; returns it, the address it printed and its lines.
fn start_server(args: &[&str]) -> (Server, String, Vec<String>) {
    let mut child = lamarck()
        .arg("serve")
        .args(args)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = Vec::new();
    let err = child.stderr.take().unwrap();
    let server = Server(child);
    let mut err = BufReader::new(err);
    loop {
        let mut line = String::new();
        if err.read_line(&mut line).unwrap() == 0 {
            panic!("lamarck serve stopped: {lines:?}");
        }
        lines.push(line.trim().to_string());
        if let Some(rest) = line.split("http://").nth(1) {
            let addr = rest.split('/').next().unwrap().to_string();
            return (server, addr, lines);
        }
    }
}

/// One HTTP/1.1 GET over a fresh connection; returns the status code and body.
fn http_get(addr: &str, path: &str) -> (u16, String) {
    http_get_host(addr, addr, path)
}

/// [`http_get`] with the given `Host` header.
fn http_get_host(addr: &str, host: &str, path: &str) -> (u16, String) {
    let mut c = std::net::TcpStream::connect(addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(
        c,
        "GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut out = String::new();
    c.read_to_string(&mut out).unwrap();
    let code = out.split_whitespace().nth(1).unwrap().parse().unwrap();
    (code, out)
}

#[test]
fn the_binary_serves_on_loopback_and_warns_when_bound_elsewhere() {
    let db = fixture();
    let (server, addr, lines) = start_server(&["--db", s(db), "--bind", "127.0.0.1:0"]);
    assert!(addr.starts_with("127.0.0.1:"), "{addr}");
    assert!(!lines.iter().any(|l| l.contains("warning")), "{lines:?}");
    let (code, body) = http_get(&addr, "/");
    assert_eq!(code, 200, "{body}");
    assert!(body.contains("bo-lamarckian-rugged-c10"));
    let (code, _) = http_get(&addr, "/app.js");
    assert_eq!(code, 200);
    let (code, body) = http_get(&addr, "/db/0/run/42");
    assert_eq!(code, 404);
    assert!(body.contains("has no run 42"));
    // On loopback, a request naming another host (DNS rebinding) is refused.
    let (code, body) = http_get_host(&addr, "evil.example", "/");
    assert_eq!(code, 403, "{body}");
    assert!(body.contains("DNS rebinding"));
    assert_eq!(http_get_host(&addr, "localhost", "/").0, 200);
    drop(server);

    let (server, addr, lines) = start_server(&["--db", s(db), "--bind", "0.0.0.0:0"]);
    assert!(
        lines
            .iter()
            .any(|l| l.contains("warning") && l.contains("readable by anyone")),
        "{lines:?}"
    );
    let port = addr.rsplit(':').next().unwrap();
    let (code, _) = http_get(&format!("127.0.0.1:{port}"), "/");
    assert_eq!(code, 200);
    drop(server);
}

#[test]
fn the_binary_refuses_bad_databases_and_addresses_with_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("absent.db");
    common::expect(&["serve", "--db", s(&missing)], 2, &["absent.db"]);
    assert!(!missing.exists(), "serve created the file");
    let text = dir.path().join("notes.txt");
    std::fs::write(&text, "not a database").unwrap();
    common::expect(&["serve", "--db", s(&text)], 2, &["notes.txt"]);
    let db = fixture();
    common::expect(
        &["serve", "--db", s(db), "--db", s(db)],
        2,
        &["given twice"],
    );
    common::expect(
        &["serve", "--db", s(db), "--bind", "nowhere"],
        2,
        &["--bind nowhere"],
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pages_read_while_a_run_writes_without_an_error_on_either_side() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("live.db");
    // 8 generations rather than tiny's 3: the overlap this test needs (a page that sees the run
    // running, two rounds of requests) is then generations of work, whatever the load.
    let sc = common::longer_tiny(dir.path(), 8);
    let mut run = lamarck()
        .args(["run", s(&sc), "--db", s(&db), "--threads", "1"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the schema and the first run row.
    let t0 = Instant::now();
    let app = loop {
        if let Ok(store) = Store::open_read_only(&db).await {
            let has_run = store.runs().await.is_ok_and(|r| !r.is_empty());
            store.close().await;
            if has_run {
                break lamarck::serve::app(std::slice::from_ref(&db))
                    .await
                    .unwrap();
            }
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the run never started"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let mut requests = 0;
    let mut saw_running = false;
    loop {
        let done = run.try_wait().unwrap().is_some();
        let study = ok(&app, "/").await;
        saw_running |= study.contains("data-live=\"1\"");
        for uri in ["/db/0/run/1", "/sql?q=SELECT%20count(*)%20FROM%20trials"] {
            ok(&app, uri).await;
        }
        let pool = common::read_only_pool(&db).await;
        let last: Option<(i64, i64)> =
            sqlx::query("SELECT id, generation FROM robots ORDER BY id DESC LIMIT 1")
                .fetch_optional(&pool)
                .await
                .unwrap()
                .map(|r| (r.get(0), r.get(1)));
        pool.close().await;
        if let Some((id, g)) = last {
            let run_id = id >> 28;
            ok(&app, &format!("/db/0/run/{run_id}/gen/{g}")).await;
            ok(&app, &format!("/db/0/robot/{id}")).await;
        }
        requests += 5;
        if done {
            break;
        }
    }
    let status = run.wait().unwrap();
    let mut err = String::new();
    run.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert!(status.success(), "the run failed beside the server: {err}");
    assert!(
        requests >= 10,
        "only {requests} requests overlapped the run"
    );
    assert!(saw_running, "no page saw the run running");
    let study = ok(&app, "/").await;
    assert_eq!(study.matches(">finished</td>").count(), 4, "{study}");
    assert!(study.contains("data-live=\"0\""));
}

/// Percent-encodes a query value.
fn enc(q: &str) -> String {
    lamarck::serve::percent_encode(q)
}

/// One request over a fresh connection, written as given; returns the status code and the
/// whole answer.
fn http_raw(addr: &str, request: &[u8]) -> (u16, String) {
    let mut c = std::net::TcpStream::connect(addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    c.write_all(request).unwrap();
    let mut out = Vec::new();
    let _ = c.read_to_end(&mut out);
    let out = String::from_utf8_lossy(&out).into_owned();
    let code = out
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or_else(|| panic!("no status line in {out:?}"));
    (code, out)
}

/// The server process's resident memory now and at its peak, in MB (Linux).
fn rss_mb(pid: u32) -> (f64, f64) {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let kb = |key: &str| -> f64 {
        status
            .lines()
            .find(|l| l.starts_with(key))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or_else(|| panic!("no {key} in {status}"))
    };
    (kb("VmRSS:") / 1024.0, kb("VmHWM:") / 1024.0)
}

#[test]
fn queries_that_would_exhaust_memory_are_refused_by_a_size_limit_and_the_server_stays_small() {
    let (server, addr, _) = start_server(&["--db", s(fixture()), "--bind", "127.0.0.1:0"]);
    let pid = server.0.id();
    // Each query must be refused by a size limit, not by the 3 s time limit: the page says
    // which limit stopped it, so that is asserted rather than a clock (speed is measured in
    // docs/serve.md, never asserted).
    let timed_out = |body: &str| body.contains("ran longer than 3 s");
    let ask = |q: &str| http_get(&addr, &format!("/sql?q={}", enc(q)));
    // The three: each was a 200 after 6-20 s at 2-3 GB.
    for q in [
        "SELECT zeroblob(1000000000)",
        "SELECT length(hex(randomblob(400000000)))",
    ] {
        let (code, body) = ask(q);
        assert_eq!(code, 400, "{q}: {body}");
        assert!(body.contains("longer than 4 MB"), "{q}: {body}");
        assert!(!timed_out(&body), "{q}: {body}");
    }
    let three: Vec<_> = (0..3)
        .map(|_| {
            let addr = addr.clone();
            std::thread::spawn(move || {
                http_get(
                    &addr,
                    &format!("/sql?q={}", enc("SELECT zeroblob(500000000)")),
                )
            })
        })
        .collect();
    for t in three {
        let (code, body) = t.join().unwrap();
        assert_eq!(code, 400, "{body}");
        assert!(body.contains("longer than 4 MB"), "{body}");
        assert!(!timed_out(&body), "{body}");
    }
    // Many values under the length limit in one statement (constant expressions each keep
    // their own) add up: SQLite's heap limit stops it.
    let many: Vec<String> = (0..600)
        .map(|i| format!("length(hex(zeroblob({})))", 1_999_999 - i))
        .collect();
    let (code, body) = ask(&format!("SELECT {}", many.join("+")));
    assert_eq!(code, 400, "{body}");
    assert!(
        body.contains("more memory than the SQL page allows"),
        "{body}"
    );
    assert!(!timed_out(&body), "{body}");
    // A download of many short cells: each counts against the download's bytes (a probe's
    // 100 000 rows of 100 integer columns took 2.8 GB as JSON when only text counted).
    let cols: Vec<String> = (1..=100).map(|i| format!("x AS c{i}")).collect();
    let wide = format!(
        "WITH RECURSIVE t(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM t LIMIT 100000) \
         SELECT {} FROM t",
        cols.join(", ")
    );
    let (code, answer) = http_get(&addr, &format!("/sql?q={}&format=json", enc(&wide)));
    let (head, body) = answer.split_once("\r\n\r\n").unwrap();
    assert_eq!(code, 200, "{head}");
    assert!(
        head.to_ascii_lowercase().contains("x-lamarck-truncated"),
        "{head}"
    );
    let json: serde_json::Value = serde_json::from_str(body).unwrap();
    let rows = json["rows"].as_array().unwrap().len();
    assert!(json["truncated"] == true && rows < 100_000, "{rows} rows");
    // A LIKE pattern longer than the pattern limit is refused before it runs.
    let (code, body) = ask(&format!("SELECT 'a' LIKE '{}'", "a".repeat(201)));
    assert_eq!(code, 400, "{body}");
    assert!(body.contains("pattern too complex"), "{body}");
    let (now, peak) = rss_mb(pid);
    assert!(
        peak < 300.0,
        "the server's resident memory reached {peak:.0} MB"
    );
    assert!(now < 300.0, "{now:.0} MB");
    // And it still answers.
    let (code, _) = http_get(
        &addr,
        &format!("/sql?q={}", enc("SELECT count(*) FROM robots")),
    );
    assert_eq!(code, 200);
    drop(server);
}

#[tokio::test]
async fn blobs_are_shown_by_their_size_and_sql_results_download_as_csv_and_json() {
    let app = app().await;
    let q = enc(
        "SELECT id, run_id, generation, genome FROM robots WHERE genome IS NOT NULL ORDER BY id LIMIT 2",
    );
    let page = ok(&app, &format!("/sql?q={q}")).await;
    assert!(page.contains("BLOB, 2568 bytes"), "{page}");
    // Ids link to their pages.
    let first = lamarck::ids::robot_id(1, 0, 0);
    assert!(
        page.contains(&format!("href=\"/db/0/robot/{first}\"")),
        "{page}"
    );
    assert!(page.contains("href=\"/db/0/run/1\""));
    assert!(page.contains("href=\"/db/0/run/1/gen/0\""));
    let (status, head, csv) = get_with(&app, &format!("/sql?q={q}&format=csv"), &[]).await;
    assert_eq!(status, StatusCode::OK);
    assert!(
        head["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/csv")
    );
    assert!(
        head["content-disposition"]
            .to_str()
            .unwrap()
            .contains("attachment")
    );
    let csv = String::from_utf8(csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "id,run_id,generation,genome");
    assert_eq!(lines[1], format!("{first},1,0,\"BLOB, 2568 bytes\""));
    assert_eq!(lines.len(), 3);
    let (_, _, json) = get_with(&app, &format!("/sql?q={q}&format=json"), &[]).await;
    let j: serde_json::Value = serde_json::from_slice(&json).unwrap();
    assert_eq!(j["rows"][0]["id"], first);
    assert_eq!(j["rows"][0]["genome"]["blob_bytes"], 2568);
    assert_eq!(j["truncated"], false);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn at_most_two_sql_queries_run_at_once_and_a_third_is_refused_with_503() {
    // The turns are held here, as two running queries would hold them, so the test does not
    // depend on how long queries take on a loaded machine (it once raced two 3 s queries
    // against a third sent 600 ms later).
    let state = std::sync::Arc::new(
        lamarck::serve::AppState::open(&[fixture().to_path_buf()])
            .await
            .unwrap(),
    );
    let app = lamarck::serve::router(state.clone());
    let select = format!("/sql?q={}", enc("SELECT 1"));
    let one = state.sql_turns.clone().acquire_owned().await.unwrap();
    // One query running: a second still runs.
    ok(&app, &select).await;
    let two = state.sql_turns.clone().acquire_owned().await.unwrap();
    // Two running: a third waits for a turn, then is refused.
    let (code, body) = get(&app, &select).await;
    assert_eq!(code, StatusCode::SERVICE_UNAVAILABLE, "{body}");
    assert!(body.contains("2 SQL queries are running already"), "{body}");
    // Once they are done, a query runs again.
    drop((one, two));
    ok(&app, &select).await;
}

#[tokio::test]
async fn cross_site_requests_and_foreign_origins_get_403_and_costly_pages_only_answer_their_own() {
    let app = app().await;
    let robot = lamarck::ids::robot_id(1, 1, 0);
    let sql = format!("/sql?q={}", enc("SELECT 1"));
    let replay = format!("/db/0/robot/{robot}/replay/0");
    let code = |h: &[(&'static str, &'static str)], uri: String| {
        let app = app.clone();
        let h = h.to_vec();
        async move {
            let (status, head, body) = get_with(&app, &uri, &h).await;
            (status, head, String::from_utf8_lossy(&body).into_owned())
        }
    };
    for uri in [
        "/".to_string(),
        sql.clone(),
        replay.clone(),
        "/db/0/run/1".into(),
    ] {
        let (status, _, body) = code(&[("sec-fetch-site", "cross-site")], uri.clone()).await;
        assert_eq!(status, StatusCode::FORBIDDEN, "{uri}");
        assert!(body.contains("another site"), "{body}");
        let (status, head, body) = code(&[("origin", "http://evil.example")], uri.clone()).await;
        assert_eq!(status, StatusCode::FORBIDDEN, "{uri}");
        assert!(body.contains("evil.example"), "{body}");
        // A refusal is a page like any other, with the same headers.
        assert_eq!(head["x-frame-options"], "DENY");
        assert_eq!(head["cross-origin-resource-policy"], "same-origin");
        let (status, ..) = code(&[("origin", "null")], uri.clone()).await;
        assert_eq!(status, StatusCode::FORBIDDEN, "{uri}");
    }
    // Another page of this machine (same site, another port) may link the study, not run
    // queries or simulations.
    let (status, head, _) = code(&[("sec-fetch-site", "same-site")], "/".into()).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(head["x-frame-options"], "DENY");
    for uri in [sql.clone(), replay.clone(), format!("{replay}.gif")] {
        let (status, _, body) = code(&[("sec-fetch-site", "same-site")], uri.clone()).await;
        assert_eq!(status, StatusCode::FORBIDDEN, "{uri}");
        assert!(body.contains("only this server's own pages"), "{body}");
    }
    // This server's own pages, an address typed in, and curl (no header) are answered.
    for h in [
        &[
            ("sec-fetch-site", "same-origin"),
            ("origin", "http://127.0.0.1:8080"),
        ][..],
        &[("sec-fetch-site", "none")][..],
        &[][..],
    ] {
        let (status, _, body) = code(h, sql.clone()).await;
        assert_eq!(status, StatusCode::OK, "{h:?}: {body}");
    }
    let (status, ..) = code(&[("sec-fetch-site", "same-origin")], replay).await;
    assert_eq!(status, StatusCode::OK);
}

#[tokio::test]
async fn a_host_that_is_not_strictly_loopback_is_refused_with_a_page() {
    let app = app().await;
    let with_host = |host: &'static str| {
        let app = app.clone();
        async move {
            let res = app
                .oneshot(
                    Request::get("/")
                        .header("host", host)
                        .body(Body::empty())
                        .unwrap(),
                )
                .await
                .unwrap();
            let status = res.status();
            let body = axum::body::to_bytes(res.into_body(), 1 << 20)
                .await
                .unwrap();
            (status, String::from_utf8_lossy(&body).into_owned())
        }
    };
    let (status, body) = with_host("127.0.0.1:80@evil.com").await;
    assert_eq!(status, StatusCode::BAD_REQUEST, "{body}");
    assert!(body.contains("is not a host name or address"), "{body}");
    let (status, body) = with_host("evil.example:8080").await;
    assert_eq!(status, StatusCode::FORBIDDEN);
    assert!(body.contains("DNS rebinding"));
    assert_eq!(
        with_host("localhost:9000").await.0,
        StatusCode::OK,
        "a forwarded port"
    );
    assert_eq!(with_host("[::1]:8080").await.0, StatusCode::OK);
    // A second Host, or an absolute-form target naming another host than Host (RFC 9112
    // §3.2.2 gives the target's host precedence), would name a host the check never saw.
    let (status, _, body) = get_with(&app, "/", &[("host", "evil.example")]).await;
    let body = String::from_utf8_lossy(&body);
    assert_eq!(status, StatusCode::BAD_REQUEST, "{body}");
    assert!(body.contains("has 2 Host headers"), "{body}");
    let (status, _, body) = get_with(&app, "http://evil.example/", &[]).await;
    let body = String::from_utf8_lossy(&body);
    assert_eq!(status, StatusCode::BAD_REQUEST, "{body}");
    assert!(
        body.contains("evil.example") && body.contains("send the path alone"),
        "{body}"
    );
    let (status, ..) = get_with(&app, "http://127.0.0.1:8080/", &[]).await;
    assert_eq!(
        status,
        StatusCode::OK,
        "an absolute-form target naming Host itself"
    );
}

#[test]
fn requests_hyper_would_refuse_with_an_empty_body_get_a_page_and_a_busy_port_exits_1() {
    let (server, addr, _) = start_server(&["--db", s(fixture()), "--bind", "127.0.0.1:0"]);
    // A 100 KB query (the empty 414).
    let long = format!(
        "GET /sql?q={} HTTP/1.1\r\nHost: {addr}\r\n\r\n",
        enc(&format!("SELECT '{}'", "x".repeat(100_000)))
    );
    let (code, body) = http_raw(&addr, long.as_bytes());
    assert_eq!(code, 414, "{body}");
    assert!(
        body.contains("414 URI Too Long") && body.contains("longer than 65000 bytes"),
        "{body}"
    );
    // A query under the address limit but over the statement limit: the SQL page says so.
    let (code, body) = http_get(&addr, &format!("/sql?q={}", "x".repeat(30_000)));
    assert_eq!(code, 400);
    assert!(body.contains("at most 20000 are accepted"), "{body}");
    let headers: String = (0..150).map(|i| format!("x-h{i}: v\r\n")).collect();
    let (code, body) = http_raw(
        &addr,
        format!("GET / HTTP/1.1\r\nHost: {addr}\r\n{headers}\r\n").as_bytes(),
    );
    assert_eq!(code, 431, "{body}");
    assert!(body.contains("more than 100 headers"), "{body}");
    for (request, says) in [
        (
            format!("GET / HTTP/1.1\r\nHost: {addr}\r\nHost: evil.example\r\n\r\n"),
            "has 2 Host headers",
        ),
        (
            format!("GET http://evil.example/ HTTP/1.1\r\nHost: {addr}\r\n\r\n"),
            "send the path alone",
        ),
        // hyper's own answer to these was an empty 400.
        (
            format!("GET / HTTP/1.1\r\nHost: {addr}\r\nContent-Length: abc\r\n\r\n"),
            "is not a number of bytes",
        ),
    ] {
        let (code, body) = http_raw(&addr, request.as_bytes());
        assert_eq!(code, 400, "{request}: {body}");
        assert!(body.contains(says), "{body}");
    }
    let (code, body) = http_raw(&addr, b"GET / HTTP/1.1\r\nHost\x01: x\r\n\r\n");
    assert_eq!(code, 400, "{body}");
    assert!(body.contains("not HTTP/1.1 this server can read"), "{body}");
    let (code, body) = http_raw(
        &addr,
        format!("POST /sql HTTP/1.1\r\nHost: {addr}\r\nContent-Length: 0\r\n\r\n").as_bytes(),
    );
    assert_eq!(code, 405, "{body}");
    assert!(body.contains("read with GET"), "{body}");
    // The port is in use now: a second server on it is a runtime failure (1), naming it.
    let out = common::expect(
        &["serve", "--db", s(fixture()), "--bind", &addr],
        1,
        &[&addr],
    );
    assert!(out.contains("already in use"), "{out}");
    drop(server);
}

#[tokio::test]
async fn a_database_damaged_under_the_server_is_a_500_that_names_it_not_a_query_error() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("damaged.db");
    std::fs::copy(fixture(), &db).unwrap();
    let app = lamarck::serve::app(std::slice::from_ref(&db))
        .await
        .unwrap();
    // Damage its last pages (robot and trial data; opening checked a sound file).
    let mut bytes = std::fs::read(&db).unwrap();
    let page = 4096;
    let pages = bytes.len() / page;
    assert!(pages > 8, "fixture too small: {} bytes", bytes.len());
    for b in &mut bytes[(pages - 3) * page..] {
        *b = 0xa5;
    }
    std::fs::write(&db, &bytes).unwrap();
    let q = enc(
        "SELECT (SELECT sum(length(genome)) FROM robots), (SELECT sum(fitness) FROM trial_rows), \
         (SELECT count(*) FROM generations)",
    );
    let (status, _, body) = get_with(&app, &format!("/sql?q={q}"), &[]).await;
    let body = String::from_utf8_lossy(&body);
    assert_eq!(status, StatusCode::INTERNAL_SERVER_ERROR, "{body}");
    assert!(
        body.contains("damaged.db could not be read") && body.contains("status --check"),
        "{body}"
    );
    // A query's own error is still the query's: a 400.
    let (status, ..) = get_with(
        &app,
        &format!("/sql?q={}", enc("SELECT nope FROM runs")),
        &[],
    )
    .await;
    assert_eq!(status, StatusCode::BAD_REQUEST);
}

/// A copy of the fixture whose runs are stored as `running` (as a writer killed with
/// SIGKILL leaves them), in `dir`.
fn killed_copy(dir: &Path) -> PathBuf {
    let db = dir.join("killed.db");
    std::fs::copy(fixture(), &db).unwrap();
    common::rt().block_on(async {
        let pool = sqlx::SqlitePool::connect(&format!("sqlite://{}", db.display()))
            .await
            .unwrap();
        sqlx::query("UPDATE runs SET status = 'running' WHERE id IN (1, 3)")
            .execute(&pool)
            .await
            .unwrap();
        pool.close().await;
    });
    db
}

#[test]
fn a_run_whose_writer_is_gone_is_stopped_in_status_and_serve_and_running_only_under_the_lock() {
    let dir = tempfile::tempdir().unwrap();
    let db = killed_copy(dir.path());
    let out = common::run(&["status", "--db", s(&db)]);
    assert!(out.status.success());
    let table = String::from_utf8_lossy(&out.stdout);
    let notes = String::from_utf8_lossy(&out.stderr);
    let status_of = |table: &str, run: i64| -> String {
        table
            .lines()
            .skip(1)
            .map(|l| l.split_whitespace().collect::<Vec<_>>())
            .find(|c| c[0] == run.to_string())
            .map(|c| c[3].to_string())
            .unwrap()
    };
    assert_eq!(status_of(&table, 1), "stopped", "{table}");
    assert_eq!(status_of(&table, 2), "finished", "{table}");
    assert!(
        notes.contains(&format!(
            "lamarck resume --db {} continues it",
            db.display()
        )),
        "{notes}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&common::stdout_ok(&["status", "--db", s(&db), "--json"])).unwrap();
    let run1 = &json["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["run_id"] == 1)
        .unwrap();
    assert_eq!(run1["status"], "stopped");
    assert_eq!(run1["stored_status"], "running");
    assert!(run1["advice"].as_str().unwrap().contains("lamarck resume"));
    assert_eq!(json["writer_present"], false);
    common::rt().block_on(async {
        let app = lamarck::serve::app(std::slice::from_ref(&db))
            .await
            .unwrap();
        let page = ok(&app, "/").await;
        assert!(
            page.contains("data-live=\"0\""),
            "nothing runs: no refreshing"
        );
        assert!(page.contains(">stopped<"), "{page}");
        assert!(
            page.contains("2 runs are stopped before finishing"),
            "{page}"
        );
        let run = ok(&app, "/db/0/run/1").await;
        assert!(run.contains("This run is stopped") && run.contains("lamarck resume --db"));
        assert!(run.contains("data-live=\"0\""));
        // A process holding the writer lock (here a writer's open) makes them running.
        let writer = Store::open(&db).await.unwrap();
        let page = ok(&app, "/").await;
        assert!(
            page.contains("data-live=\"1\""),
            "a writer is present: refreshing"
        );
        assert!(page.contains("<td class=\"l\">running</td>"), "{page}");
        let json: serde_json::Value =
            serde_json::from_str(&common::stdout_ok(&["status", "--db", s(&db), "--json"]))
                .unwrap();
        assert_eq!(json["writer_present"], true);
        // The pace comes from the run's own stored generation timings.
        let run1 = json["runs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["run_id"] == 1)
            .unwrap();
        assert_eq!(run1["status"], "running");
        assert!(
            run1["seconds_per_generation"].as_f64().unwrap() > 0.0,
            "{run1}"
        );
        assert!(
            page.contains("per generation over its last 3 timed generations"),
            "{page}"
        );
        writer.close().await;
        let page = ok(&app, "/").await;
        assert!(page.contains("data-live=\"0\""), "the writer is gone again");
    });
}

#[tokio::test]
async fn a_finished_runs_last_generation_says_the_run_is_finished() {
    let app = app().await;
    let page = ok(&app, "/db/0/run/1/gen/2").await;
    assert!(page.contains("is the run's last"), "{page}");
    assert!(page.contains("the run is finished"), "{page}");
    assert!(!page.contains("is stored yet"), "{page}");
    assert!(
        !page.contains("generation 3 →"),
        "no link past the last generation"
    );
    refused(
        &app,
        "/db/0/run/1/gen/3",
        StatusCode::NOT_FOUND,
        &["plans generations 0 to 2, and is finished"],
    )
    .await;
}

#[test]
fn a_database_in_a_read_only_directory_is_served_through_the_immutable_open() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    std::fs::create_dir(&src).unwrap();
    std::fs::copy(fixture(), src.join("tiny.db")).unwrap();
    let mount = match common::ReadOnlyMount::new(&src, &dir.path().join("ro")) {
        Ok(m) => m,
        Err(why) => return common::cannot_set_up("read-only directory", &why),
    };
    let db = mount.path.join("tiny.db");
    common::rt().block_on(async {
        let app = lamarck::serve::app(std::slice::from_ref(&db))
            .await
            .unwrap();
        for uri in [
            "/",
            "/db/0/run/1",
            "/db/0/run/1/gen/1",
            "/compare/rugged-c10",
        ] {
            ok(&app, uri).await;
        }
        let id = lamarck::ids::robot_id(1, 1, 0);
        ok(&app, &format!("/db/0/robot/{id}")).await;
        let p = ok(
            &app,
            &format!("/sql?q={}", enc("SELECT count(*) AS n FROM robots")),
        )
        .await;
        assert!(p.contains(">48</td>"), "{p}");
    });
    assert!(!mount.path.join("tiny.db-shm").exists());
}

/// `lamarck report`'s CSV rows of environment `env`, without the header.
fn report_rows(dir: &Path, smoothing: &str, env: &str) -> Vec<String> {
    let out = dir.join(format!("report-{smoothing}"));
    common::run_ok(&[
        "report",
        "--db",
        s(fixture()),
        "--out",
        s(&out),
        "--smoothing",
        smoothing,
    ]);
    std::fs::read_to_string(out.join("report.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| l.starts_with(&format!("{env},")))
        .map(str::to_string)
        .collect()
}

#[tokio::test]
async fn the_compare_view_draws_raw_or_smoothed_lines_from_the_reports_numbers_with_compares_table()
{
    let app = app().await;
    let dir = tempfile::tempdir().unwrap();
    let env = "rugged-c10";
    let csv = |uri: String| {
        let app = app.clone();
        async move {
            let (status, _, body) = get_with(&app, &uri, &[]).await;
            assert_eq!(status, StatusCode::OK, "{uri}");
            String::from_utf8(body).unwrap()
        }
    };
    let series = |lines: &'static str| {
        csv(format!(
            "/compare/{env}?lines={lines}&format=csv&table=series"
        ))
    };
    // Smoothed: exactly lamarck report's numbers.
    let smoothed = series("smoothed").await;
    assert_eq!(
        smoothed.lines().next().unwrap(),
        lamarck::report::CSV_HEADER
    );
    assert_eq!(
        smoothed.lines().skip(1).collect::<Vec<_>>(),
        report_rows(dir.path(), "centred-2xw", env)
    );
    // Raw (the default): lamarck report --smoothing none, whose smoothed columns are the raw
    // ones and whose window is one generation.
    let raw = series("raw").await;
    let none = report_rows(dir.path(), "none", env);
    assert_eq!(raw.lines().skip(1).collect::<Vec<_>>(), none);
    for row in &none {
        let f: Vec<&str> = row.split(',').collect();
        assert_eq!(f[3], "1", "window: {row}");
        assert_eq!(&f[6..9], &f[9..12], "raw = smoothed: {row}");
    }
    assert_eq!(
        csv(format!("/compare/{env}?format=csv&table=series")).await,
        raw
    );
    // compare's table, as `lamarck compare --csv --last 2` prints it.
    let table = csv(format!(
        "/compare/{env}?last=2&format=csv&table=comparisons"
    ))
    .await;
    let cli = common::stdout_ok(&["compare", "--db", s(fixture()), "--last", "2", "--csv"]);
    let ours: Vec<&str> = cli
        .lines()
        .filter(|l| l.starts_with(&format!("{env},")))
        .collect();
    assert_eq!(
        table.lines().next().unwrap(),
        lamarck::report::compare::CSV_HEADER
    );
    assert_eq!(table.lines().skip(1).collect::<Vec<_>>(), ours);
    // The page: all conditions, before-learning on the same axes, per-run lines on demand.
    let page = ok(&app, &format!("/compare/{env}")).await;
    assert!(
        page.contains("BO-Lamarckian (1 run)")
            && page.contains("BO-Lamarckian before learning (1 run)")
    );
    assert!(!page.contains("each run"));
    assert!(page.contains("value=\"bo-lamarckian-rugged-c10\" checked"));
    assert!(page.contains("Mann-Whitney U"));
    let with_runs = ok(&app, &format!("/compare/{env}?runs=1")).await;
    assert!(
        with_runs.contains("BO-Lamarckian, each run"),
        "per-run lines"
    );
    let no_before = ok(&app, &format!("/compare/{env}?before=0&before=1")).await;
    assert!(
        no_before.contains("before learning (1 run)"),
        "the checkbox after the hidden 0"
    );
    let no_before = ok(&app, &format!("/compare/{env}?before=0")).await;
    assert!(!no_before.contains("before learning (1 run)"));
    let svg = csv(format!("/compare/{env}?figure=compare")).await;
    assert!(svg.starts_with("<svg"), "{svg}");
    refused(
        &app,
        &format!("/compare/{env}?c=rl-lamarckian-bidirectional-sensor"),
        StatusCode::BAD_REQUEST,
        &["is not one of this environment", "bo-lamarckian-rugged-c10"],
    )
    .await;
    refused(
        &app,
        "/compare/nowhere",
        StatusCode::NOT_FOUND,
        &[
            "no environment",
            "rugged-c10, rugged-c20, bidirectional, bidirectional-sensor",
        ],
    )
    .await;
    refused(
        &app,
        &format!("/compare/{env}?lines=wavy"),
        StatusCode::BAD_REQUEST,
        &["raw or smoothed"],
    )
    .await;
    refused(
        &app,
        &format!("/compare/{env}?last=0"),
        StatusCode::BAD_REQUEST,
        &["last 0"],
    )
    .await;
}

#[tokio::test]
async fn every_table_downloads_as_csv_and_json_and_every_figure_as_svg() {
    let app = app().await;
    let robot = lamarck::ids::robot_id(1, 2, 0);
    let csv_rows = |uri: String| {
        let app = app.clone();
        async move {
            let (status, head, body) = get_with(&app, &uri, &[]).await;
            assert_eq!(status, StatusCode::OK, "{uri}");
            assert!(
                head["content-type"]
                    .to_str()
                    .unwrap()
                    .starts_with("text/csv"),
                "{uri}"
            );
            let text = String::from_utf8(body).unwrap();
            text.lines().map(str::to_string).collect::<Vec<_>>()
        }
    };
    let runs = csv_rows("/?format=csv&table=runs".into()).await;
    assert!(runs[0].starts_with("database,run_id,condition"), "{runs:?}");
    assert_eq!(runs.len(), 5, "4 runs");
    let gens = csv_rows("/db/0/run/1?format=csv".into()).await;
    assert!(gens[0].starts_with("generation,terrain,goal"));
    assert_eq!(gens.len(), 4);
    let stored: Vec<(i64, f64)> = query(
        "SELECT generation, mean_fitness FROM generations WHERE run_id = 1 ORDER BY generation",
    )
    .await
    .iter()
    .map(|r| (r.get(0), r.get(1)))
    .collect();
    for ((g, mean), line) in stored.iter().zip(&gens[1..]) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[0], g.to_string());
        assert_eq!(
            f[4].parse::<f64>().unwrap().to_bits(),
            mean.to_bits(),
            "full precision"
        );
    }
    assert_eq!(
        csv_rows("/db/0/run/1/gen/0?format=csv".into()).await.len(),
        5
    );
    // A last-generation robot (the fixture has 3) has no children: the header alone.
    for (table, rows) in [("trials", 11), ("ancestry", 4), ("children", 1)] {
        let got = csv_rows(format!("/db/0/robot/{robot}?format=csv&table={table}")).await;
        assert_eq!(got.len(), rows, "{table}: {got:?}");
        if table == "children" {
            assert!(got[0].starts_with("rank,robot"), "{got:?}");
        }
    }
    // The parent with the most children in run 1: one line per stored child, each by its id.
    let parent: i64 = query(
        "SELECT parent_id FROM robots WHERE parent_id IS NOT NULL AND run_id = 1 \
         GROUP BY parent_id ORDER BY count(*) DESC, parent_id LIMIT 1",
    )
    .await[0]
        .get(0);
    let want: Vec<i64> = query(&format!(
        "SELECT id FROM robots WHERE parent_id = {parent} ORDER BY id"
    ))
    .await
    .iter()
    .map(|r| r.get(0))
    .collect();
    let got = csv_rows(format!("/db/0/robot/{parent}?format=csv&table=children")).await;
    let mut ids: Vec<i64> = got[1..]
        .iter()
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert!(!want.is_empty());
    ids.sort_unstable();
    assert_eq!(ids, want, "{got:?}");
    let (_, _, j) = get_with(
        &app,
        &format!("/db/0/robot/{robot}?format=json&table=trials"),
        &[],
    )
    .await;
    let j: serde_json::Value = serde_json::from_slice(&j).unwrap();
    assert_eq!(j["rows"].as_array().unwrap().len(), 10);
    for (uri, figure) in [
        ("/db/0/run/1", "fitness"),
        (&*format!("/db/0/robot/{robot}"), "learning"),
        ("/", "compare-rugged-c10"),
    ] {
        let (status, head, body) = get_with(&app, &format!("{uri}?figure={figure}"), &[]).await;
        assert_eq!(status, StatusCode::OK, "{uri} {figure}");
        assert_eq!(head["content-type"], "image/svg+xml");
        assert!(body.starts_with(b"<svg"), "{uri} {figure}");
    }
    refused(
        &app,
        "/db/0/run/1?format=xml",
        StatusCode::BAD_REQUEST,
        &["csv or json"],
    )
    .await;
    refused(
        &app,
        "/db/0/run/1?format=csv&table=nope",
        StatusCode::NOT_FOUND,
        &["its tables are: generations"],
    )
    .await;
    refused(
        &app,
        "/db/0/run/1?figure=nope",
        StatusCode::NOT_FOUND,
        &["its figures are: fitness"],
    )
    .await;
    // The page links them.
    let page = ok(&app, &format!("/db/0/robot/{robot}")).await;
    for link in [
        "format=csv&amp;table=trials",
        "format=json&amp;table=ancestry",
        "?figure=learning",
    ] {
        assert!(page.contains(link), "{link}");
    }
}

#[tokio::test]
async fn a_genome_downloads_as_json_that_lamarck_evaluate_scores_to_the_stored_fitness() {
    let app = app().await;
    // Run 2 is bo-darwinian-bidirectional: flat ground, where evaluate builds the same episode.
    let r = &query(
        "SELECT r.id, r.body, r.fitness, g.goal FROM robots r JOIN generations g \
         ON g.run_id = r.run_id AND g.generation = r.generation \
         WHERE r.run_id = 2 AND r.generation = 1 ORDER BY r.fitness DESC LIMIT 1",
    )
    .await[0];
    let (id, body, fitness, goal): (i64, String, f64, String) =
        (r.get(0), r.get(1), r.get(2), r.get(3));
    let (status, head, json) = get_with(&app, &format!("/db/0/robot/{id}/genome.json"), &[]).await;
    assert_eq!(status, StatusCode::OK);
    assert!(
        head["content-disposition"]
            .to_str()
            .unwrap()
            .contains(".json")
    );
    let genome: Vec<f64> = serde_json::from_slice(&json).unwrap();
    assert_eq!(genome.len(), 321);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("genome.json");
    std::fs::write(&file, &json).unwrap();
    let out = common::stdout_ok(&[
        "evaluate",
        "--body",
        &body,
        "--goal",
        &goal,
        "--steps",
        "40",
        "--genome",
        s(&file),
    ]);
    let scored: f64 = out.trim().parse().unwrap();
    assert_eq!(
        scored.to_bits(),
        fitness.to_bits(),
        "{scored} vs stored {fitness}"
    );
    let page = ok(&app, &format!("/db/0/robot/{id}")).await;
    assert!(page.contains(&format!(
        "lamarck evaluate --body {body} --goal {goal} --steps 40 --genome"
    )));
    assert!(page.contains("gives the stored fitness"), "{page}");
    refused(
        &app,
        &format!("/db/0/robot/{id}/genome.json?trial=99"),
        StatusCode::NOT_FOUND,
        &["not 99"],
    )
    .await;
}

#[tokio::test]
async fn replays_download_as_gif_and_carry_their_controls() {
    let app = app().await;
    let id = lamarck::ids::robot_id(1, 1, 0);
    let (status, head, gif) =
        get_with(&app, &format!("/db/0/robot/{id}/replay/best.gif"), &[]).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(head["content-type"], "image/gif");
    assert!(gif.starts_with(b"GIF89a"), "{:?}", &gif[..6.min(gif.len())]);
    let frag = ok(&app, &format!("/db/0/robot/{id}/replay/0")).await;
    assert!(frag.contains("class=\"replay-controls\" hidden"), "{frag}");
    assert!(frag.contains("type=\"range\""));
    refused(
        &app,
        &format!("/db/0/robot/{id}/replay/x.gif"),
        StatusCode::BAD_REQUEST,
        &["optionally with .gif"],
    )
    .await;
}

#[tokio::test]
async fn the_robot_box_finds_a_robot_and_best_fitness_links_the_best_robot() {
    let app = app().await;
    let id = lamarck::ids::robot_id(3, 1, 2);
    let res = app
        .clone()
        .oneshot(
            Request::get(format!("/robot?id={id}"))
                .header("host", "localhost")
                .body(Body::empty())
                .unwrap(),
        )
        .await
        .unwrap();
    assert_eq!(res.status(), StatusCode::SEE_OTHER);
    assert_eq!(res.headers()["location"], format!("/db/0/robot/{id}"));
    let missing = lamarck::ids::robot_id(9, 0, 0);
    refused(
        &app,
        &format!("/robot?id={missing}"),
        StatusCode::NOT_FOUND,
        &["no database of this server has robot"],
    )
    .await;
    refused(
        &app,
        "/robot?id=abc",
        StatusCode::BAD_REQUEST,
        &["robot id"],
    )
    .await;
    let page = ok(&app, "/").await;
    assert!(page.contains("action=\"/robot\""), "the header's box");
    for run in 1..=4 {
        let best: i64 = query(&format!(
            "SELECT id FROM robots WHERE run_id = {run} ORDER BY fitness DESC, id LIMIT 1"
        ))
        .await[0]
            .get(0);
        assert!(
            page.contains(&format!("href=\"/db/0/robot/{best}\"")),
            "run {run}'s best"
        );
        let run_page = ok(&app, &format!("/db/0/run/{run}")).await;
        let g0: i64 = query(&format!(
            "SELECT id FROM robots WHERE run_id = {run} AND generation = 0 ORDER BY fitness DESC, slot LIMIT 1"
        ))
        .await[0]
            .get(0);
        assert!(
            run_page.contains(&format!("href=\"/db/0/robot/{g0}\"")),
            "run {run} generation 0's best"
        );
    }
}
