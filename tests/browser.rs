//! A real browser on `lamarck serve`: headless Chromium (Debian's `chromium` package) loads
//! every page of a tiny-scenario database (the compare view, raw and smoothed with every
//! run's line, included) and the figures and replay GIF it offers as downloads, and each must
//! log no console message (they are on stderr with `--enable-logging=stderr`) and draw a
//! screenshot that is not one colour; on the robot page the script must have loaded the
//! replay and wired its controls (a `#frame=N` address pauses it on frame N). The CSV and
//! JSON downloads, which a browser saves rather than shows, are fetched over HTTP and parsed.
//!
//! Ignored by a plain `cargo test` (it needs Chromium): `.ci/browser-test.sh` installs
//! Chromium if missing and runs `cargo test --release --test integration browser:: -- --ignored`.
//! `LAMARCK_CHROMIUM` names another browser binary.

use crate::common;

use common::{TINY, lamarck, s};
use lamarck::ids::robot_id;
use std::collections::HashSet;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn chromium() -> String {
    std::env::var("LAMARCK_CHROMIUM").unwrap_or_else(|_| "chromium".into())
}

/// Runs headless Chromium on `url` with a fresh profile; returns its stderr.
fn browse(profile: &Path, url: &str, action: &[String]) -> (String, String) {
    let _ = std::fs::remove_dir_all(profile);
    // A watchdog against a hung browser, not a speed check: a passing page takes seconds, and
    // a loaded CI machine must not turn a slow launch into a failure.
    let out = Command::new("timeout")
        .arg("300")
        .arg(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1280,1600",
            // Lets the page's script finish its fetches (the replay) before the capture.
            "--virtual-time-budget=15000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(action)
        .arg(url)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "cannot start {} ({e}); install Debian's chromium",
                chromium()
            )
        });
    assert!(
        out.status.success(),
        "chromium failed on {url}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Distinct colours in a PNG (counting stops at 50).
fn colours(png: &Path) -> usize {
    let decoder = png::Decoder::new(std::fs::File::open(png).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    let mut seen = HashSet::new();
    for p in buf[..info.buffer_size()].chunks(px) {
        seen.insert(p.to_vec());
        if seen.len() >= 50 {
            break;
        }
    }
    seen.len()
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

/// `lamarck serve` on `db` at a free loopback port; returns it and `host:port`.
fn serve(db: &Path) -> (Server, String) {
    let mut child = lamarck()
        .args(["serve", "--db", s(db), "--bind", "127.0.0.1:0"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let err = child.stderr.take().unwrap();
    let server = Server(child);
    let mut err = BufReader::new(err);
    let mut line = String::new();
    loop {
        line.clear();
        if err.read_line(&mut line).unwrap() == 0 {
            panic!("lamarck serve stopped before printing its address");
        }
        if let Some(rest) = line.split("http://").nth(1) {
            let addr = rest.split('/').next().unwrap().to_string();
            return (server, addr);
        }
    }
}

/// One GET over loopback; returns the answer's head and body.
fn http_get(addr: &str, path: &str) -> (String, String) {
    use std::io::{Read, Write};
    let mut c = std::net::TcpStream::connect(addr).unwrap();
    write!(
        c,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut out = String::new();
    c.read_to_string(&mut out).unwrap();
    match out.split_once("\r\n\r\n") {
        Some((h, b)) => (h.to_string(), b.to_string()),
        None => (out, String::new()),
    }
}

#[test]
#[ignore = "needs Debian's chromium; .ci/browser-test.sh installs it and runs this"]
fn every_page_loads_in_headless_chromium_without_javascript_errors_and_is_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("tiny.db");
    common::run_ok(&["run", TINY, "--db", s(&db), "--threads", "2"]);
    let (server, addr) = serve(&db);
    // Run 1 is tiny's bo-lamarckian condition: a generation-2 robot has ancestors and
    // inherited trials.
    let robot = robot_id(1, 2, 0);
    let pages = [
        "/".to_string(),
        "/compare/rugged-c10".into(),
        "/compare/bidirectional-sensor?lines=smoothed&runs=1&last=2".into(),
        "/db/0/run/1".into(),
        "/db/0/run/2".into(),
        "/db/0/run/1/gen/1".into(),
        "/db/0/run/1/gen/2".into(),
        format!("/db/0/robot/{robot}"),
        format!("/db/0/robot/{}?trial=1", robot_id(3, 1, 0)),
        "/sql?db=0&q=SELECT%20id%2C%20condition%20FROM%20runs".into(),
        "/db/0/run/99".into(),
        // Downloads a browser shows: figures as SVG, a replay as GIF.
        "/?figure=compare-rugged-c10".into(),
        "/db/0/run/1?figure=fitness".into(),
        format!("/db/0/robot/{robot}?figure=learning"),
        format!("/db/0/robot/{robot}/replay/best.gif"),
    ];
    let profile: PathBuf = dir.path().join("profile");
    let mut failures = Vec::new();
    for (i, page) in pages.iter().enumerate() {
        let url = format!("http://{addr}{page}");
        let png = dir.path().join(format!("page{i}.png"));
        let (_, log) = browse(&profile, &url, &[format!("--screenshot={}", png.display())]);
        let console: Vec<&str> = log.lines().filter(|l| l.contains(":CONSOLE")).collect();
        if !console.is_empty() {
            failures.push(format!("{page}: console messages: {console:?}"));
        }
        let n = colours(&png);
        if n < 5 {
            failures.push(format!("{page}: the screenshot has only {n} colour(s)"));
        }
    }
    // The robot page's script loads the replay, with its exactness check, into the page, and
    // wires its controls: the address's frame pauses it there.
    let (dom, log) = browse(
        &profile,
        &format!("http://{addr}/db/0/robot/{robot}#frame=3"),
        &["--dump-dom".to_string()],
    );
    assert!(!log.contains(":CONSOLE"), "{log}");
    if !(dom.contains("Exact: trial") && dom.contains("<animate")) {
        failures.push(format!(
            "the replay was not loaded into the robot page: {dom}"
        ));
    }
    let controls = dom
        .split("class=\"replay-controls\"")
        .nth(1)
        .and_then(|c| c.split("</div>").next())
        .unwrap_or_default();
    if !(controls.contains("data-ready=\"1\"")
        && controls.contains("data-paused=\"1\"")
        && controls.contains("data-frame=\"3\"")
        && controls.contains("frame 4 of ")
        && !controls.contains(" hidden"))
    {
        failures.push(format!("the replay's controls were not wired: {controls}"));
    }
    // The downloads a browser saves: CSV and JSON of a page's tables, a genome. Each holds
    // exactly what tiny stored: 4 runs, 3 generations of run 1, 10 trials of the robot, its
    // genome's 321 genes (run 1 has no sensor), CSV lines counting the header.
    let records = |kind: &str, body: &str| -> Option<usize> {
        match kind {
            "application/json" => {
                let v = serde_json::from_str::<serde_json::Value>(body).ok()?;
                v.as_array().or_else(|| v["rows"].as_array()).map(Vec::len)
            }
            _ => Some(body.lines().count()),
        }
    };
    for (path, kind, want) in [
        ("/?format=csv&table=runs".to_string(), "text/csv", 1 + 4),
        ("/db/0/run/1?format=json".into(), "application/json", 3),
        (
            format!("/db/0/robot/{robot}?format=csv&table=trials"),
            "text/csv",
            1 + 10,
        ),
        (
            format!("/db/0/robot/{robot}/genome.json"),
            "application/json",
            lamarck::brain::param_count(lamarck::brain::INPUTS),
        ),
        (
            "/sql?db=0&q=SELECT%20id%20FROM%20runs&format=csv".into(),
            "text/csv",
            1 + 4,
        ),
    ] {
        let (head, body) = http_get(&addr, &path);
        let ok = head.starts_with("HTTP/1.1 200")
            && head
                .to_ascii_lowercase()
                .contains(&format!("content-type: {kind}"))
            && head
                .to_ascii_lowercase()
                .contains("content-disposition: attachment")
            && records(kind, &body) == Some(want);
        if !ok {
            failures.push(format!(
                "download {path} (want {want} records): {head}\n{body}"
            ));
        }
    }
    drop(server);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
