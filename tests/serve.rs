//! `lamarck serve` against a database of the tiny scenario (its 4 runs: both learners, both
//! inheritances, rugged and bidirectional): every route's status and key content, the bad
//! inputs, the SQL page's locks, and reads while a run writes. Most requests go through the
//! router in-process; the CLI tests start the binary and speak HTTP to it on loopback.

mod common;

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

/// GETs `uri`; returns the status and the body.
async fn get(app: &Router, uri: &str) -> (StatusCode, String) {
    let res = app
        .clone()
        .oneshot(Request::get(uri).body(Body::empty()).unwrap())
        .await
        .unwrap();
    let status = res.status();
    let bytes = axum::body::to_bytes(res.into_body(), 64 << 20)
        .await
        .unwrap();
    (status, String::from_utf8(bytes.to_vec()).unwrap())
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
    // The report's figures: one fitness chart per environment (4) and a before-learning one
    // per environment with a Lamarckian condition (2).
    assert_eq!(page.matches("<svg").count(), 6, "{page}");
    assert!(page.contains("BO-Lamarckian (1 runs)"));
    assert!(page.contains("data-live=\"0\""), "nothing is running");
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
    for r in &robots {
        let id: i64 = r.get(0);
        let children: i64 = r.get(2);
        let at = page
            .find(&format!("robot {id}</a>"))
            .unwrap_or_else(|| panic!("robot {id} missing"));
        assert!(at > last, "robot {id} is out of fitness order");
        last = at;
        assert!(page.contains(&format!("children {children}")));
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
        assert!(page.contains(&format!("id=\"trial-{idx}\"")));
        assert!(page.contains(&format!("{f:.3}")));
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
        &["the path /db/0/run/%FF is not valid", "lamarck"],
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
    for (_, q) in lamarck::serve::sql::EXAMPLES {
        let p = ok(&app, &format!("/sql?db=0&q={}", enc(q))).await;
        assert!(p.contains("row(s)"), "{q}: {p}");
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
        p.contains("0 row(s)") && p.contains(">id</th>"),
        "columns of an empty result: {p}"
    );
    let many = "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c LIMIT 5000) SELECT x FROM c";
    let p = ok(&app, &format!("/sql?q={}", enc(many))).await;
    assert!(
        p.contains("1000 row(s) (the first 1000; more exist)"),
        "{p}"
    );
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
    let start = Instant::now();
    let forever =
        "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) SELECT count(*) FROM c";
    refused(
        &app,
        &format!("/sql?q={}", enc(forever)),
        S::BAD_REQUEST,
        &["ran longer than 3 s and was stopped"],
    )
    .await;
    assert!(
        start.elapsed() < Duration::from_secs(30),
        "the runaway query was stopped"
    );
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
    let mut run = lamarck()
        .args(["run", TINY, "--db", s(&db), "--threads", "1"])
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
