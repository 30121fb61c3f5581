//! A real browser on `lamarck serve`: headless Chromium (Debian's `chromium` package) loads
//! every page of a tiny-scenario database, and each must log no JavaScript error (console
//! messages are on stderr with `--enable-logging=stderr`), draw a screenshot that is not one
//! colour, and, on the robot page, have run the script that loads the replay into the page.
//!
//! Ignored by a plain `cargo test` (it needs Chromium): `.ci/browser-test.sh` installs
//! Chromium if missing and runs `cargo test --release --test browser -- --ignored`.
//! `LAMARCK_CHROMIUM` names another browser binary.

mod common;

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
    let out = Command::new("timeout")
        .arg("60")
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
        "/db/0/run/1".into(),
        "/db/0/run/2".into(),
        "/db/0/run/1/gen/1".into(),
        format!("/db/0/robot/{robot}"),
        format!("/db/0/robot/{}?trial=1", robot_id(3, 1, 0)),
        "/sql?db=0&q=SELECT%20id%2C%20condition%20FROM%20runs".into(),
        "/db/0/run/99".into(),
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
    // The robot page's script loads the replay, with its exactness check, into the page.
    let (dom, log) = browse(
        &profile,
        &format!("http://{addr}/db/0/robot/{robot}"),
        &["--dump-dom".to_string()],
    );
    assert!(!log.contains(":CONSOLE"), "{log}");
    if !(dom.contains("Exact: trial") && dom.contains("<animate")) {
        failures.push(format!(
            "the replay was not loaded into the robot page: {dom}"
        ));
    }
    drop(server);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
