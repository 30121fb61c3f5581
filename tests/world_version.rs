//! The world version stored with a database's runs (issue: changing the world changes every
//! stored result): a new database gets this build's version; a database of another version is
//! read by every reading command, refused by `resume`, `run` and `merge`, `replay` and `audit` say the
//! trial was made by another world instead of reporting a mismatch.

use crate::common;
use common::*;
use std::path::Path;

fn user_version(db: &Path) -> i64 {
    rt().block_on(async {
        use sqlx::Row;
        let pool = sqlx::SqlitePool::connect(&format!("sqlite:{}", db.display()))
            .await
            .unwrap();
        let v: i64 = sqlx::query("PRAGMA user_version")
            .fetch_one(&pool)
            .await
            .unwrap()
            .get(0);
        pool.close().await;
        v
    })
}

/// What a database written before world versions were stored looks like.
fn make_version_1(db: &Path) {
    stamp(db, 0);
}

/// Stamps `db` as written by world version `v` (0: before versions were stored).
fn stamp(db: &Path, v: u32) {
    rt().block_on(async {
        let pool = sqlx::SqlitePool::connect(&format!("sqlite:{}", db.display()))
            .await
            .unwrap();
        sqlx::query(sqlx::AssertSqlSafe(format!("PRAGMA user_version = {v}")))
            .execute(&pool)
            .await
            .unwrap();
        pool.close().await;
    });
}

#[test]
fn another_world_is_read_but_never_continued_or_replayed() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = micro(dir.path());
    let (old, new) = (dir.path().join("old.db"), dir.path().join("new.db"));
    run_ok(&["run", s(&scenario), "--db", s(&old), "--task-index", "0"]);
    run_ok(&["run", s(&scenario), "--db", s(&new), "--task-index", "1"]);
    assert_eq!(
        user_version(&new),
        i64::from(lamarck::world::WORLD_VERSION),
        "a new database records this build's world version"
    );
    make_version_1(&old);
    let before = std::fs::read(&old).unwrap();

    let status = stdout_ok(&["status", "--db", s(&old)]);
    let lines: Vec<&str> = status.lines().collect();
    assert!(lines[0].ends_with("world"), "{status}");
    assert!(lines[1..].iter().all(|l| l.ends_with(" 1")), "{status}");
    stdout_ok(&["export", "--db", s(&old)]);
    expect(
        &["resume", "--db", s(&old)],
        2,
        &["world version 1", "new database"],
    );
    expect(
        &["run", s(&scenario), "--db", s(&old)],
        2,
        &["world version 1"],
    );
    let robot = lamarck::ids::robot_id(1, 1, 0).to_string();
    expect(
        &[
            "replay",
            "--db",
            s(&old),
            "--robot",
            &robot,
            "--out",
            s(&dir.path().join("r.svg")),
        ],
        2,
        &["simulated by world version 1", "cannot be reproduced"],
    );
    assert_eq!(
        std::fs::read(&old).unwrap(),
        before,
        "refusals write nothing"
    );
    // World version 4 changed friction, so the audit no longer re-simulates world 3's (or 2's)
    // trials as its own: it refuses them, naming the version.
    let three = dir.path().join("three.db");
    std::fs::copy(&new, &three).unwrap();
    stamp(&three, 3);
    expect(
        &["audit", "--db", s(&three)],
        2,
        &["world version 3", "cannot be reproduced"],
    );

    let merged = dir.path().join("merged.db");
    expect(
        &["merge", s(&merged), s(&old), s(&new)],
        2,
        &["different world versions"],
    );
    // One world merges, and the merged file keeps its version.
    let one = dir.path().join("one.db");
    run_ok(&["merge", s(&one), s(&new)]);
    assert_eq!(user_version(&one), i64::from(lamarck::world::WORLD_VERSION));
}
