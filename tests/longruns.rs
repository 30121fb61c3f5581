//! Long runs: one writer per database.

use crate::common;
use common::*;
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

fn spawn(args: &[&str]) -> Child {
    lamarck()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Sends `sig` (`-STOP`, `-CONT`) to a child that is still running.
fn send(child: &Child, sig: &str) {
    assert!(signal(child.id(), sig), "kill {sig} {}", child.id());
}

/// Waits until the writer has stored at least one robot (so it is past opening and writing).
fn wait_for_a_robot(db: &Path, first: &mut Child) {
    let t0 = Instant::now();
    loop {
        assert!(
            first.try_wait().unwrap().is_none(),
            "the first run ended before a second could overlap it"
        );
        let out = run(&["status", "--db", s(db)]);
        if out.status.success() && String::from_utf8_lossy(&out.stdout).lines().count() > 1 {
            return;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no run row appeared"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_second_writer_is_refused_at_once_and_the_first_finishes_as_if_alone() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = longer_tiny(d, 8);
    let reference = d.join("reference.db");
    run_ok(&["run", s(&sc), "--db", s(&reference), "--threads", "2"]);

    let db = d.join("c.db");
    let mut first = spawn(&["run", s(&sc), "--db", s(&db), "--threads", "2"]);
    wait_for_a_robot(&db, &mut first);
    // Frozen while the others try (it keeps its lock), so it cannot finish first on a fast
    // or idle machine, which would let a second writer in.
    send(&first, "-STOP");
    // Both writing commands are refused, naming the database, the holder and what to do.
    let pid = format!("pid {}", first.id());
    for args in [
        vec!["run", s(&sc), "--db", s(&db), "--threads", "2"],
        vec!["resume", "--db", s(&db), "--threads", "2"],
    ] {
        let t = expect(
            &args,
            2,
            &[
                s(&db),
                "another lamarck process",
                &pid,
                "lamarck resume --db",
            ],
        );
        assert!(!t.contains("panicked"), "{t}");
    }
    // Readers do not need the lock.
    run_ok(&["status", "--db", s(&db)]);
    send(&first, "-CONT");
    let out = first.wait_with_output().unwrap();
    assert!(out.status.success(), "the first run: {}", text(&out));
    assert!(
        dump(&db) == dump(&reference),
        "the first run's database differs"
    );
}

#[test]
fn a_run_killed_by_sigkill_resumes_at_once_without_a_stale_lock() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = longer_tiny(d, 6);
    let reference = d.join("reference.db");
    run_ok(&["run", s(&sc), "--db", s(&reference), "--threads", "2"]);

    let db = d.join("k.db");
    let mut first = spawn(&["run", s(&sc), "--db", s(&db), "--threads", "2"]);
    wait_for_a_robot(&db, &mut first);
    first.kill().unwrap(); // SIGKILL
    let status = first.wait().unwrap();
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&status),
        Some(9)
    );
    assert!(
        lamarck::store::lock_path(&db).exists(),
        "the lock file stays"
    );
    run_ok(&["resume", "--db", s(&db), "--threads", "2"]);
    assert!(
        dump(&db) == dump(&reference),
        "the resumed database differs"
    );
}

/// `status`'s lines for runs in progress with at least one finished generation, as
/// (generations column, pace, time left): the two columns before `world`.
fn timed_running(db: &Path) -> Vec<(String, String, String)> {
    let out = run(&["status", "--db", s(db)]);
    if !out.status.success() {
        return Vec::new();
    }
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .skip(1)
        .filter_map(|l| {
            let c: Vec<&str> = l.split_whitespace().collect();
            let n = c.len();
            let done: u32 = c.get(4)?.split('/').next()?.parse().ok()?;
            (c[3] == "running" && done >= 1)
                .then(|| (c[4].to_string(), c[n - 3].to_string(), c[n - 2].to_string()))
        })
        .collect()
}

#[test]
fn status_shows_a_running_runs_pace_and_time_left_and_the_results_stay_identical() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = longer_tiny(d, 8);
    let reference = d.join("reference.db");
    run_ok(&["run", s(&sc), "--db", s(&reference), "--threads", "2"]);
    // Finished runs show no pace.
    let finished = stdout_ok(&["status", "--db", s(&reference)]);
    assert!(
        finished.lines().skip(1).all(|l| {
            let c: Vec<&str> = l.split_whitespace().collect();
            c.len() > 3 && c[c.len() - 3..c.len() - 1] == ["-", "-"]
        }),
        "{finished}"
    );

    let db = d.join("p.db");
    let mut first = spawn(&["run", s(&sc), "--db", s(&db), "--threads", "2"]);
    let t0 = Instant::now();
    // Stop the run once some run has a finished (so timed) generation and is still going.
    let timed = loop {
        let timed = timed_running(&db);
        if !timed.is_empty() {
            break timed;
        }
        assert!(first.try_wait().unwrap().is_none(), "the run ended first");
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no generation finished"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    for (gens, pace, left) in &timed {
        assert_ne!(pace, "-", "a run at {gens} has a pace");
        assert_ne!(left, "-", "and a time left");
    }
    // Frozen (SIGSTOP: it keeps its writer lock, so its runs stay running), the pace status
    // --json gives each running run is recomputed from the stored timings: the mean over the
    // last RunPace::WINDOW timed generations of seconds x population / robots computed.
    send(&first, "-STOP");
    let json: serde_json::Value =
        serde_json::from_str(&stdout_ok(&["status", "--db", s(&db), "--json"])).unwrap();
    let timings = rt().block_on(async {
        let pool = read_only_pool(&db).await;
        let rows: Vec<(i64, f64, i64, i64)> = sqlx::query_as(
            "SELECT run_id, seconds, robots, population FROM generation_timings \
             ORDER BY run_id, generation",
        )
        .fetch_all(&pool)
        .await
        .unwrap();
        pool.close().await;
        rows
    });
    let mut checked = 0;
    for r in json["runs"].as_array().unwrap() {
        if r["status"] != "running" || r["seconds_per_generation"].is_null() {
            continue;
        }
        let id = r["run_id"].as_i64().unwrap();
        let mine: Vec<f64> = timings
            .iter()
            .filter(|t| t.0 == id && t.2 > 0)
            .map(|t| t.1 * t.3 as f64 / t.2 as f64)
            .collect();
        let recent = &mine[mine.len().saturating_sub(lamarck::store::RunPace::WINDOW)..];
        let want = recent.iter().rev().sum::<f64>() / recent.len() as f64;
        let got = r["seconds_per_generation"].as_f64().unwrap();
        assert!(
            (got - want).abs() <= 1e-12 * want.abs().max(1.0),
            "run {id}: status says {got} s per generation, its timings {want}"
        );
        checked += 1;
    }
    assert!(checked >= timed.len(), "{json}");
    first.kill().unwrap();
    first.wait().unwrap();
    // Killed, its runs are no longer running (no process holds the writer lock): stopped,
    // without a pace, and status says how to continue them.
    assert!(
        timed_running(&db).is_empty(),
        "a killed run shows as running"
    );
    let out = run(&["status", "--db", s(&db)]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.lines().skip(1).any(|l| l.contains(" stopped ")),
        "{table}"
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("lamarck resume --db"),
        "{out:?}"
    );
    // The timings are not results: the resumed database equals the uninterrupted one.
    run_ok(&["resume", "--db", s(&db), "--threads", "2"]);
    assert!(
        dump(&db) == dump(&reference),
        "the resumed database differs"
    );
}

/// A database's page size, read through a read-only connection.
fn page_size(db: &Path) -> i64 {
    one(db, "PRAGMA page_size")
}

#[test]
fn new_databases_get_16_kb_pages_and_old_4_kb_ones_still_open_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let new = d.join("new.db");
    run_ok(&["run", TINY, "--db", s(&new), "--threads", "2"]);
    assert_eq!(page_size(&new), i64::from(lamarck::store::PAGE_SIZE));
    assert_eq!(lamarck::store::PAGE_SIZE, 16384);

    // An old database: the same rows, rewritten with 4 KB pages, as earlier versions made.
    let old = d.join("old.db");
    std::fs::copy(&new, &old).unwrap();
    rt().block_on(async {
        use sqlx::{ConnectOptions, Connection};
        let mut c = sqlx::sqlite::SqliteConnectOptions::new()
            .filename(&old)
            .connect()
            .await
            .unwrap();
        for q in [
            "PRAGMA journal_mode = DELETE",
            "PRAGMA page_size = 4096",
            "VACUUM",
            "PRAGMA journal_mode = WAL",
        ] {
            sqlx::query(q).execute(&mut c).await.unwrap();
        }
        c.close().await.unwrap();
    });
    assert_eq!(page_size(&old), 4096);
    // Opened for writing (run finds everything finished) and read: it keeps its pages and rows.
    let t = run_ok(&["run", TINY, "--db", s(&old), "--threads", "2"]);
    assert!(t.contains("nothing to do"), "{t}");
    run_ok(&["status", "--db", s(&old)]);
    assert_eq!(page_size(&old), 4096);
    assert!(dump(&old) == dump(&new), "the 4 KB copy's rows differ");
}
