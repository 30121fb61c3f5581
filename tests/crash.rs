//! Crash safety through the `lamarck` binary: SIGTERM and SIGKILL at random moments, a disk
//! that fills up mid-run, and damaged database files. After every interruption the run resumes
//! to exactly the database an uninterrupted run writes (canonical dump and row ids); damage is
//! reported clearly and never panics.

use rand::RngExt;
use sqlx::Row;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use crate::common;
use common::*;

/// Read-only queries, each giving one column of integers or texts joined by ','.
fn query(db: &Path, qs: &[&str]) -> Vec<String> {
    rt().block_on(async {
        let pool = read_only_pool(db).await;
        let mut out = Vec::new();
        for q in qs {
            let rows = sqlx::query(sqlx::AssertSqlSafe(q.to_string()))
                .fetch_all(&pool)
                .await
                .unwrap();
            let vals: Vec<String> = rows
                .iter()
                .map(|r| {
                    r.try_get::<i64, _>(0)
                        .map(|v| v.to_string())
                        .or_else(|_| r.try_get::<String, _>(0))
                        .unwrap()
                })
                .collect();
            out.push(vals.join(","));
        }
        pool.close().await;
        out
    })
}

/// Every row id and link: derived, so identical for identical runs.
fn ids(db: &Path) -> Vec<String> {
    query(
        db,
        &[
            "SELECT id FROM runs ORDER BY id",
            "SELECT id FROM robots ORDER BY id",
            "SELECT id FROM trials ORDER BY id",
            "SELECT coalesce(parent_id, -1) FROM robots ORDER BY id",
            "SELECT coalesce(source_trial_id, -1) FROM trials ORDER BY id",
        ],
    )
}

fn integrity(db: &Path) -> String {
    query(db, &["PRAGMA integrity_check"]).remove(0)
}

/// Whether every run of the scenario is stored and finished.
fn finished(db: &Path, runs: usize) -> bool {
    if !db.exists() {
        return false;
    }
    let out = run(&["status", "--db", s(db)]);
    let t = String::from_utf8_lossy(&out.stdout);
    out.status.success()
        && t.lines().skip(1).count() == runs
        && t.lines().skip(1).all(|l| l.contains("finished"))
}

fn has_schema(db: &Path) -> bool {
    run(&["status", "--db", s(db)]).status.success()
}

fn killed_by(status: &ExitStatus) -> Option<i32> {
    std::os::unix::process::ExitStatusExt::signal(status)
}

#[test]
fn sigterm_and_sigkill_at_20_random_moments_then_resume_give_the_uninterrupted_database() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = longer_tiny(d, 5);
    let reference = d.join("reference.db");
    let t0 = Instant::now();
    run_ok(&["run", s(&sc), "--db", s(&reference), "--threads", "2"]);
    let t_ref = t0.elapsed();
    let want_dump = dump(&reference);
    let want_ids = ids(&reference);

    // Moments are drawn as fractions of the uninterrupted run's time, short enough that 20
    // attempts together cannot finish the run on a machine as fast as the reference was; if
    // a faster moment lets a run finish anyway, it is checked and a new run begins.
    let mut rng = lamarck::seed::rng(20_261_213);
    let mut db = d.join("crashed-0.db");
    let (mut terms, mut term_130, mut kills, mut completed) = (0, 0, 0, 0);
    let mut stored = Vec::new();
    for moment in 0..20 {
        let sigkill = rng.random_bool(0.5);
        let wait = t_ref.mul_f64(rng.random_range(0.05..0.25)) + Duration::from_millis(30);
        // `resume` needs a run row; a kill right after the schema was created leaves none.
        let has_runs = db.exists() && {
            let st = run(&["status", "--db", s(&db)]);
            st.status.success() && String::from_utf8_lossy(&st.stdout).lines().count() > 1
        };
        let args: Vec<&str> = if has_runs && moment % 2 == 1 {
            vec!["resume", "--db", s(&db), "--threads", "2"]
        } else {
            vec!["run", s(&sc), "--db", s(&db), "--threads", "2"]
        };
        let child = lamarck()
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(wait);
        // The process may have exited just before: that moment is fine too.
        signal(child.id(), if sigkill { "-KILL" } else { "-TERM" });
        let out = child.wait_with_output().unwrap();
        let t = text(&out);
        assert!(!t.contains("panicked"), "moment {moment}: {t}");
        if sigkill {
            kills += 1;
        } else {
            terms += 1;
            match (out.status.code(), killed_by(&out.status)) {
                (Some(130), _) => {
                    term_130 += 1;
                    assert!(
                        t.contains(&format!("lamarck resume --db {}", s(&db))),
                        "moment {moment}: exit 130 without the resume command: {t}"
                    );
                }
                // Finished just before the signal.
                (Some(0), _) => {}
                // Before the handler is installed (startup) the default action kills it.
                (None, Some(15)) => {}
                other => panic!("moment {moment}: SIGTERM gave {other:?}: {t}"),
            }
        }
        stored.push(if db.exists() && has_schema(&db) {
            query(&db, &["SELECT count(*) FROM robots"]).remove(0)
        } else {
            "-".into()
        });
        if finished(&db, 4) {
            assert!(
                dump(&db) == want_dump,
                "run finished between moments differs"
            );
            completed += 1;
            db = d.join(format!("crashed-{moment}.db.next"));
        }
    }
    // `run` rather than `resume`: a kill before every run row was created leaves runs that
    // only the scenario (not the database) knows about.
    run_ok(&["run", s(&sc), "--db", s(&db), "--threads", "2"]);
    eprintln!(
        "20 moments: {kills} SIGKILL, {terms} SIGTERM ({term_130} exited 130), {completed} runs \
         finished between moments; reference run {:.2} s; robots stored after each: {}",
        t_ref.as_secs_f64(),
        stored.join(" ")
    );
    assert!(
        term_130 >= 1,
        "no SIGTERM reached a running engine (moments too early?)"
    );
    assert!(dump(&db) == want_dump, "the resumed database differs");
    assert_eq!(ids(&db), want_ids, "row ids differ");
    assert_eq!(integrity(&db), "ok");
}

/// A size-limited tmpfs, unmounted on drop.
struct SmallDisk {
    dir: PathBuf,
}

impl SmallDisk {
    /// A disk for `test`, or `None` where one cannot be mounted: then the test fails in CI
    /// and elsewhere skips, saying so on the terminal ([`cannot_set_up`]).
    fn for_test(test: &str, dir: PathBuf, size: &str) -> Option<SmallDisk> {
        let disk = if is_root() {
            SmallDisk::mount(dir, size)
        } else {
            Err("mounting a size-limited tmpfs needs root".into())
        };
        disk.map_err(|why| cannot_set_up(test, &why)).ok()
    }

    fn mount(dir: PathBuf, size: &str) -> Result<SmallDisk, String> {
        std::fs::create_dir_all(&dir).unwrap();
        let out = Command::new("mount")
            .args([
                "-t",
                "tmpfs",
                "-o",
                &format!("size={size}"),
                "tmpfs",
                s(&dir),
            ])
            .output()
            .map_err(|e| format!("cannot run mount: {e}"))?;
        if !out.status.success() {
            return Err(format!(
                "mount -t tmpfs failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
        Ok(SmallDisk { dir })
    }

    fn resize(&self, size: &str) {
        let st = Command::new("mount")
            .args(["-o", &format!("remount,size={size}"), s(&self.dir)])
            .status()
            .unwrap();
        assert!(st.success(), "remounting {} failed", self.dir.display());
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.dir).status();
    }
}

#[test]
fn a_full_disk_stops_the_run_clearly_and_it_resumes_to_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let Some(disk) = SmallDisk::for_test(
        "a_full_disk_stops_the_run_clearly_and_it_resumes_to_the_same_result",
        d.join("small"),
        "2m",
    ) else {
        return;
    };
    let reference = d.join("reference.db");
    run_ok(&["run", TINY, "--db", s(&reference)]);
    // 90 % of the finished database's size: every page of it passes through the write-ahead
    // log at least once before any checkpoint (SQLite's first comes at 1 000 pages, 16 MB), so
    // however the robots are batched into commits (which depends on the machine's load) the
    // run cannot fit, while the schema and the first rows still do.
    let disk_kb = std::fs::metadata(&reference).unwrap().len() * 9 / 10 / 1024;
    disk.resize(&format!("{disk_kb}k"));

    let db = disk.dir.join("full.db");
    let out = run(&["run", TINY, "--db", s(&db)]);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(t.contains(s(&db)) && t.contains("disk is full"), "{t}");
    assert!(!t.contains("panicked"), "{t}");
    // What was stored is intact and readable; nothing is finished.
    assert!(!finished(&db, 4));
    let status = run_ok(&["status", "--db", s(&db)]);
    assert!(status.lines().count() > 1, "runs were stored: {status}");

    // A copy moved to a bigger disk resumes there...
    let moved = d.join("moved.db");
    std::fs::copy(&db, &moved).unwrap();
    let wal = PathBuf::from(format!("{}-wal", s(&db)));
    if wal.exists() {
        std::fs::copy(&wal, format!("{}-wal", s(&moved))).unwrap();
    }
    run_ok(&["resume", "--db", s(&moved)]);
    // ... and so does the original once the disk has room.
    disk.resize("64m");
    run_ok(&["resume", "--db", s(&db)]);
    let want = dump(&reference);
    for db in [&db, &moved] {
        assert!(
            dump(db) == want,
            "{} differs from the reference",
            db.display()
        );
        assert_eq!(ids(db), ids(&reference));
        assert_eq!(integrity(db), "ok");
    }

    // A merge that runs out of space leaves nothing behind: OUT is built under a temporary
    // name and only renamed into place when complete.
    let tiny_disk = SmallDisk::mount(d.join("tiny"), "512k").expect("mounted once already");
    let out = tiny_disk.dir.join("merged.db");
    let m = run(&["merge", s(&out), s(&reference)]);
    let t = text(&m);
    assert_eq!(m.status.code(), Some(1), "{t}");
    assert!(
        t.contains("disk is full") && t.contains("merged.db was not created"),
        "{t}"
    );
    let left: Vec<_> = std::fs::read_dir(&tiny_disk.dir).unwrap().collect();
    assert!(left.is_empty(), "a failed merge left {left:?}");
}

fn expect_damage_reported(args: &[&str], db: &Path) {
    let out = run(args);
    let t = text(&out);
    assert!(!t.contains("panicked"), "lamarck {args:?}: {t}");
    assert_eq!(out.status.code(), Some(2), "lamarck {args:?}: {t}");
    assert!(
        t.contains(s(db)) && t.contains("corrupted"),
        "lamarck {args:?}: {t}"
    );
}

#[test]
fn damaged_database_files_get_clear_errors_and_are_left_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = d.join("good.db");
    run_ok(&["run", TINY, "--db", s(&good)]);
    let bytes = std::fs::read(&good).unwrap();
    let page = 4096;
    let pages = bytes.len() / page;
    assert!(pages > 20, "the database has {pages} pages");

    // A page in the middle overwritten with garbage.
    let garbled = d.join("garbled.db");
    let mut g = bytes.clone();
    let mut rng = lamarck::seed::rng(7);
    let at = pages / 2 * page;
    for b in &mut g[at..at + page] {
        *b = rng.random();
    }
    std::fs::write(&garbled, &g).unwrap();
    // Half the file cut off.
    let cut = d.join("cut.db");
    std::fs::write(&cut, &bytes[..pages / 2 * page]).unwrap();

    for db in [&garbled, &cut] {
        let before = std::fs::read(db).unwrap();
        expect_damage_reported(&["resume", "--db", s(db)], db);
        expect_damage_reported(&["run", TINY, "--db", s(db)], db);
        // status reads only what it shows and makes no integrity scan: it either reports the
        // damage or shows the four runs correctly, and never panics.
        let out = run(&["status", "--db", s(db)]);
        let t = text(&out);
        assert!(!t.contains("panicked"), "{t}");
        match out.status.code() {
            Some(0) => assert_eq!(t.matches("finished").count(), 4, "{t}"),
            Some(2) => assert!(t.contains("corrupted"), "{t}"),
            other => panic!("status on {}: exit {other:?}: {t}", db.display()),
        }
        // status --check scans the whole file and always finds the damage.
        expect_damage_reported(&["status", "--check", "--db", s(db)], db);
        assert_eq!(
            std::fs::read(db).unwrap(),
            before,
            "{} was modified",
            db.display()
        );
    }
    // The cut file fails even for status: its schema pages are gone.
    expect_damage_reported(&["status", "--db", s(&cut)], &cut);
    // The good file passes the scan.
    let out = run_ok(&["status", "--check", "--db", s(&good)]);
    assert!(out.contains("integrity: ok"), "{out}");
}

#[test]
fn a_disk_full_before_the_first_write_is_a_runtime_failure_and_the_run_starts_later() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 40 KB: too small even for the schema and the 32 KB -shm index of WAL mode.
    let Some(disk) = SmallDisk::for_test(
        "a_disk_full_before_the_first_write_is_a_runtime_failure_and_the_run_starts_later",
        d.join("small"),
        "40k",
    ) else {
        return;
    };
    let db = disk.dir.join("new.db");
    let out = run(&["run", TINY, "--db", s(&db)]);
    let t = text(&out);
    // Exit 1 (a runtime failure to retry), not 2 (the user's input is wrong).
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(t.contains(s(&db)) && t.contains("disk is full"), "{t}");
    assert!(!t.contains("panicked"), "{t}");
    // With room, the same command starts the run in what was left and finishes it.
    disk.resize("64m");
    run_ok(&["run", TINY, "--db", s(&db)]);
    let reference = d.join("reference.db");
    run_ok(&["run", TINY, "--db", s(&reference)]);
    assert!(dump(&db) == dump(&reference), "the late run differs");
    assert_eq!(integrity(&db), "ok");
}
