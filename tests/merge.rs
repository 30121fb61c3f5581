//! `lamarck merge` through the binary: the databases of a job array's tasks merge into the
//! database a single process would have written (content and row ids), merging is
//! idempotent, and every refusal or failure names the files and runs and leaves OUT as it was.

use sqlx::Row;
use std::path::{Path, PathBuf};

use crate::common;
use common::*;

/// Every row id, table by table: they are derived, so they must survive a merge unchanged.
fn ids(db: &Path) -> Vec<Vec<i64>> {
    rt().block_on(async {
        let pool = read_only_pool(db).await;
        let mut out = Vec::new();
        for q in [
            "SELECT id FROM runs ORDER BY id",
            "SELECT id FROM robots ORDER BY id",
            "SELECT id FROM trials ORDER BY id",
            "SELECT coalesce(parent_id, -1) FROM robots ORDER BY id",
            "SELECT coalesce(source_trial_id, -1) FROM trials ORDER BY id",
        ] {
            let rows = sqlx::query(q).fetch_all(&pool).await.unwrap();
            out.push(rows.iter().map(|r| r.get::<i64, _>(0)).collect());
        }
        pool.close().await;
        out
    })
}

/// Task `i` of `scenario` into `dir/run-i.db`, as a job-array task would write it.
fn task_db(dir: &Path, scenario: &str, i: usize) -> PathBuf {
    let db = dir.join(format!("run-{i}.db"));
    run_ok(&[
        "run",
        scenario,
        "--task-index",
        &i.to_string(),
        "--db",
        s(&db),
        "--threads",
        "1",
    ]);
    db
}

fn whole_db(dir: &Path, scenario: &str) -> PathBuf {
    let db = dir.join("whole.db");
    run_ok(&["run", scenario, "--db", s(&db), "--threads", "2"]);
    db
}

/// Names in `dir` starting with '.' (temporary merge files that must not be left behind).
fn hidden_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

#[test]
fn task_databases_merge_into_the_single_process_database() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tasks: Vec<PathBuf> = (0..4).map(|i| task_db(d, TINY, i)).collect();
    let whole = whole_db(d, TINY);
    // Running a finished task again changes nothing and says so.
    let before = dump(&tasks[0]);
    let again = run_ok(&["run", TINY, "--task-index", "0", "--db", s(&tasks[0])]);
    assert!(again.contains("nothing to do"), "{again}");
    assert!(dump(&tasks[0]) == before);
    let inputs_before = file_hashes(d, "run-");
    assert_eq!(inputs_before.len(), 4, "{inputs_before:?}");
    let out = d.join("all.db");
    let mut args = vec!["merge", s(&out)];
    args.extend(tasks.iter().map(|p| s(p)));
    // The same input twice is an identical duplicate: copied once.
    args.push(s(&tasks[0]));
    let t = expect(
        &args,
        0,
        &[
            "merged 4 run(s), 48 robots",
            "(new file)",
            "skipped",
            "run-0.db",
        ],
    );
    assert!(!t.contains("UNFINISHED"), "{t}");
    assert!(dump(&out) == dump(&whole), "merged content differs");
    assert_eq!(ids(&out), ids(&whole), "row ids changed in the merge");
    assert!(hidden_files(d).is_empty(), "left {:?}", hidden_files(d));

    // status and export work on the result, and export what the single database exports.
    let status = run_ok(&["status", "--db", s(&out)]);
    assert_eq!(status.matches("finished").count(), 4, "{status}");
    // Before a merge, status reads the task databases together, each under its path.
    let mut status_args = vec!["status", "--db"];
    status_args.extend(tasks.iter().map(|p| s(p)));
    let each = run_ok(&status_args);
    assert_eq!(each.matches("finished").count(), 4, "{each}");
    assert!(
        tasks
            .iter()
            .all(|t| each.contains(&format!("# {}", t.display()))),
        "{each}"
    );
    status_args.push("--json");
    let json: serde_json::Value = serde_json::from_str(&run_ok(&status_args)).unwrap();
    assert_eq!(json.as_array().map(Vec::len), Some(4), "{json:#}");
    let csv = |db: &Path| run_ok(&["export", "--db", s(db)]);
    assert_eq!(csv(&out), csv(&whole));

    // Merging again is a no-op that does not even touch OUT.
    let before = std::fs::read(&out).unwrap();
    let again = expect(&args[..6], 0, &["nothing to merge", "not changed"]);
    assert_eq!(again.matches("identically").count(), 4, "{again}");
    assert_eq!(std::fs::read(&out).unwrap(), before);

    // Adding to an existing OUT: two runs first, the other two later, same result.
    let part = d.join("part.db");
    run_ok(&["merge", s(&part), s(&tasks[2]), s(&tasks[0])]);
    expect(
        &["merge", s(&part), s(&tasks[1]), s(&tasks[3]), s(&tasks[0])],
        0,
        &["merged 2 run(s)"],
    );
    assert!(dump(&part) == dump(&whole));
    assert_eq!(ids(&part), ids(&whole));
    // Six merges later the inputs are byte for byte what the tasks wrote. (Reading them in
    // WAL mode leaves an empty -wal and a -shm index beside them, as `status` does: SQLite's
    // read-only connections cannot remove those; the database files are what is compared.)
    assert_eq!(
        file_hashes(d, "run-"),
        inputs_before,
        "merge changed an input"
    );
}

/// (name, hash of the bytes) of every `.db` file in `dir` whose name starts with `prefix`.
fn file_hashes(dir: &Path, prefix: &str) -> Vec<(String, u64)> {
    let mut out: Vec<(String, u64)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            name.starts_with(prefix) && name.ends_with(".db")
        })
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            let mut h = std::collections::hash_map::DefaultHasher::new();
            std::hash::Hash::hash(&bytes, &mut h);
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::hash::Hasher::finish(&h),
            )
        })
        .collect();
    out.sort();
    out
}

/// A scenario of 12 tasks that run in about a tenth of a second each.
fn micro(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(TINY)
        .unwrap()
        .replace("name = \"tiny\"", "name = \"micro\"")
        .replace("repetitions = 1", "repetitions = 3")
        .replace("population = 4", "population = 2")
        .replace("generations = 3", "generations = 2")
        .replace("steps = 40", "steps = 20");
    let p = dir.join("micro.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn more_inputs_than_sqlite_can_attach_merge_in_one_piece() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = micro(d);
    let tasks: Vec<PathBuf> = (0..12).map(|i| task_db(d, s(&sc), i)).collect();
    assert!(tasks.len() > lamarck::store::merge::CHUNK + 2);
    let whole = whole_db(d, s(&sc));

    // A new OUT, built in chunks under a temporary name.
    let out = d.join("all.db");
    let mut args = vec!["merge", s(&out)];
    args.extend(tasks.iter().map(|p| s(p)));
    expect(&args, 0, &["merged 12 run(s)"]);
    assert!(dump(&out) == dump(&whole));
    assert_eq!(ids(&out), ids(&whole));

    // An existing OUT and more new inputs than one transaction can attach: staged.
    let grown = d.join("grown.db");
    run_ok(&["merge", s(&grown), s(&tasks[5])]);
    let mut args = vec!["merge", s(&grown)];
    args.extend(tasks.iter().map(|p| s(p)));
    expect(&args, 0, &["merged 11 run(s)", "identically"]);
    assert!(dump(&grown) == dump(&whole));
    assert_eq!(ids(&grown), ids(&whole));
    assert!(hidden_files(d).is_empty(), "left {:?}", hidden_files(d));
}

#[test]
fn refusals_name_the_files_and_runs_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run0 = task_db(d, TINY, 0);
    let run3 = task_db(d, TINY, 3);

    // Another scenario (same tasks, another name): refused before OUT exists.
    let other_dir = d.join("other");
    std::fs::create_dir(&other_dir).unwrap();
    let other_toml = other_dir.join("other.toml");
    std::fs::write(
        &other_toml,
        std::fs::read_to_string(TINY)
            .unwrap()
            .replace("name = \"tiny\"", "name = \"other\""),
    )
    .unwrap();
    let other = task_db(&other_dir, s(&other_toml), 1);
    let out = d.join("out.db");
    expect(
        &["merge", s(&out), s(&run0), s(&other)],
        2,
        &[
            "different scenarios",
            "run-0.db",
            "other/run-1.db",
            "'other'",
            "'tiny'",
        ],
    );
    assert!(!out.exists(), "a refused merge created OUT");

    // An unfinished copy of run 1 (as a killed task leaves it) conflicts with the finished one.
    let cut = d.join("cut.db");
    std::fs::copy(&run0, &cut).unwrap();
    sql_without_foreign_keys(
        &cut,
        &[
            "DELETE FROM trials WHERE robot_id IN (SELECT id FROM robots WHERE generation = 2)",
            "DELETE FROM robots WHERE generation = 2",
            "UPDATE generations SET mean_fitness = NULL, best_fitness = NULL, \
             mean_before_fitness = NULL WHERE generation = 2",
            "UPDATE runs SET status = 'interrupted'",
        ],
    );
    expect(
        &["merge", s(&out), s(&run0), s(&cut)],
        2,
        &[
            "run 1 (bo-lamarckian-rugged-c10 repetition 0)",
            "run-0.db (finished, 3/3 generations, 12 robots)",
            "cut.db (interrupted, 2/3 generations, 8 robots)",
        ],
    );
    assert!(!out.exists());

    // The same conflict against an existing OUT leaves OUT byte for byte as it was.
    run_ok(&["merge", s(&out), s(&cut), s(&run3)]);
    let before = std::fs::read(&out).unwrap();
    expect(
        &["merge", s(&out), s(&run0)],
        2,
        &[
            "refusing",
            "run 1",
            "out.db (interrupted",
            "run-0.db (finished",
        ],
    );
    expect(
        &["merge", s(&out), s(&out)],
        2,
        &["both the output and an input"],
    );
    expect(
        &["merge", s(&d.join("no/such/dir/x.db")), s(&run0)],
        2,
        &["directory", "does not exist"],
    );
    expect(
        &["merge", s(&out), s(&d.join("missing.db"))],
        2,
        &["missing.db", "no such database"],
    );
    assert_eq!(std::fs::read(&out).unwrap(), before);
    assert!(hidden_files(d).is_empty(), "left {:?}", hidden_files(d));
}

#[test]
fn an_unfinished_run_is_merged_and_reported_as_unfinished() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run1 = task_db(d, TINY, 1);
    let cut = d.join("cut.db");
    std::fs::copy(task_db(d, TINY, 2), &cut).unwrap();
    sql_without_foreign_keys(
        &cut,
        &[
            "DELETE FROM trials WHERE robot_id IN (SELECT id FROM robots WHERE generation = 2)",
            "DELETE FROM robots WHERE generation = 2",
            "UPDATE generations SET mean_fitness = NULL WHERE generation = 2",
            "UPDATE runs SET status = 'running'",
        ],
    );
    let out = d.join("out.db");
    expect(
        &["merge", s(&out), s(&run1), s(&cut)],
        0,
        &[
            "(UNFINISHED)",
            "1 merged run(s) are unfinished (run 3)",
            "--task-index",
        ],
    );
    let status = run_ok(&["status", "--db", s(&out)]);
    assert!(
        status
            .lines()
            // Stored as running, but no process writes it: stopped (resume continues it).
            .any(|l| l.contains("rl-lamarckian") && l.contains("stopped") && l.contains("2/3")),
        "{status}"
    );
}

#[test]
fn a_failure_while_writing_leaves_out_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tasks: Vec<PathBuf> = (0..4).map(|i| task_db(d, TINY, i)).collect();
    // Run 4's trials moved off their derived ids: found only once copying has begun (the
    // trial count check), after runs 1 to 3 were already inserted in the transaction.
    let bad = d.join("bad.db");
    std::fs::copy(&tasks[3], &bad).unwrap();
    sql_without_foreign_keys(
        &bad,
        &["UPDATE trials SET id = id + (1 << 50) WHERE idx = 1"],
    );
    let out = d.join("out.db");
    let args = |extra: &[&Path]| {
        let mut v = vec![
            "merge".to_string(),
            s(&out).to_string(),
            s(&tasks[0]).to_string(),
        ];
        v.extend(extra.iter().map(|p| s(p).to_string()));
        v
    };
    let new = args(&[&tasks[1], &tasks[2], &bad]);
    let new: Vec<&str> = new.iter().map(String::as_str).collect();
    expect(
        &new,
        1,
        &["bad.db", "run 4", "derived ids", "out.db was not created"],
    );
    assert!(!out.exists(), "a failed merge left a new OUT behind");

    run_ok(&["merge", s(&out), s(&tasks[0])]);
    let before = std::fs::read(&out).unwrap();
    let before_dump = dump(&out);
    let grow = args(&[&tasks[1], &tasks[2], &bad]);
    let grow: Vec<&str> = grow.iter().map(String::as_str).collect();
    expect(&grow, 1, &["bad.db", "run 4", "out.db was left as it was"]);
    assert!(dump(&out) == before_dump, "OUT was half-merged");
    let status = run_ok(&["status", "--db", s(&out)]);
    assert_eq!(status.lines().count(), 2, "only run 1: {status}");
    // The content is the same; SQLite may have rewritten the header's change counter only if
    // it committed, which it must not have.
    assert_eq!(std::fs::read(&out).unwrap(), before);
    assert!(hidden_files(d).is_empty(), "left {:?}", hidden_files(d));
}
