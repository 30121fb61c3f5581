//! Storage (schema 2): an inherited trial stores its genome once (NULL in `trial_rows`, the
//! bytes named by `genome_of`), the `trials` view reads exactly what schema 1 stored, hand
//! edits through the view keep every other trial's genome, and a schema-1 database (as
//! lamarck before schema 2 wrote it) still reads, merges, resumes and upgrades to the same rows.

use sqlx::Row;
use sqlx::sqlite::SqliteConnectOptions;
use std::path::{Path, PathBuf};

use crate::common;
use common::*;

/// The dump without its first line (the list of applied schema migrations).
fn rows(db: &Path) -> String {
    let d = dump(db);
    d.split_once('\n').unwrap().1.to_string()
}

/// The tiny scenario run into `name` (schema 2, as this build writes it).
fn tiny(dir: &Path, name: &str) -> PathBuf {
    let db = dir.join(name);
    run_ok(&["run", TINY, "--db", s(&db), "--threads", "2"]);
    db
}

#[test]
fn inherited_trials_store_their_genome_once_and_read_back_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let db = tiny(dir.path(), "t.db");
    let inherited = one(&db, "SELECT count(*) FROM trials WHERE kind = 'inherited'");
    assert!(inherited > 0, "tiny has Lamarckian runs");
    // Every inherited trial shares its source's genome (the engine copies it exactly) ...
    assert_eq!(
        one(
            &db,
            "SELECT count(*) FROM trial_rows WHERE genome IS NULL AND genome_of IS NOT NULL"
        ),
        inherited
    );
    // ... and the view gives it that genome: the source's, resolved, bit for bit.
    assert_eq!(
        one(
            &db,
            "SELECT count(*) FROM trials t JOIN trials s ON s.id = t.source_trial_id \
             WHERE t.kind = 'inherited' AND t.genome IS s.genome AND t.genome IS NOT NULL"
        ),
        inherited
    );
    // Chains (a copy of a copy) are resolved by one lookup: the holder stores the bytes.
    assert!(
        one(
            &db,
            "SELECT count(*) FROM trial_rows t JOIN trial_rows s ON s.id = t.source_trial_id \
             WHERE t.genome IS NULL AND s.genome IS NULL"
        ) > 0,
        "tiny has inherited trials of inherited trials"
    );
    assert_eq!(
        one(
            &db,
            "SELECT count(*) FROM trial_rows t JOIN trial_rows g ON g.id = t.genome_of \
             WHERE g.genome IS NULL"
        ),
        0
    );
    // Nothing else is shared: every other trial stores its own genome.
    assert_eq!(
        one(
            &db,
            "SELECT count(*) FROM trial_rows WHERE kind <> 'inherited' AND genome IS NULL"
        ),
        0
    );
    // A merge copies the stored rows as they are: the same sharing, the same content.
    let merged = dir.path().join("merged.db");
    run_ok(&["merge", s(&merged), s(&db)]);
    assert_eq!(
        one(
            &merged,
            "SELECT count(*) FROM trial_rows WHERE genome IS NULL"
        ),
        inherited
    );
    assert_eq!(rows(&merged), rows(&db));
    // Replays re-simulate from the resolved genome and reproduce the stored fitness.
    let (robot, trial) = rt().block_on(async {
        let pool = read_only_pool(&db).await;
        let r = sqlx::query(
            "SELECT robot_id, idx FROM trial_rows WHERE genome IS NULL \
             AND robot_id IN (SELECT r.id FROM robots r JOIN runs ru ON ru.id = r.run_id \
                              WHERE ru.condition LIKE 'bo-%') ORDER BY id LIMIT 1",
        )
        .fetch_one(&pool)
        .await
        .unwrap();
        pool.close().await;
        (r.get::<i64, _>(0), r.get::<i64, _>(1))
    });
    let gif = dir.path().join("r.gif");
    let t = run_ok(&[
        "replay",
        "--db",
        s(&db),
        "--robot",
        &robot.to_string(),
        "--trial",
        &trial.to_string(),
        "--out",
        s(&gif),
    ]);
    assert!(!t.contains("differs"), "{t}");
}

/// The genomes (as the view reads them) of the trials whose `trial_rows.genome_of` is `holder`,
/// by id.
fn sharers(db: &Path, holder: i64) -> Vec<(i64, Vec<u8>)> {
    rt().block_on(async {
        let pool = read_only_pool(db).await;
        let v = sqlx::query_as(sqlx::AssertSqlSafe(format!(
            "SELECT id, genome FROM trials WHERE id IN \
             (SELECT id FROM trial_rows WHERE genome_of = {holder}) ORDER BY id"
        )))
        .fetch_all(&pool)
        .await
        .unwrap();
        pool.close().await;
        v
    })
}

/// The genomes of the given trials, by id, as the view reads them.
fn genomes(db: &Path, ids: &[i64]) -> Vec<(i64, Vec<u8>)> {
    let list: Vec<String> = ids.iter().map(i64::to_string).collect();
    rt().block_on(async {
        let pool = read_only_pool(db).await;
        let v = sqlx::query_as(sqlx::AssertSqlSafe(format!(
            "SELECT id, genome FROM trials WHERE id IN ({}) ORDER BY id",
            list.join(",")
        )))
        .fetch_all(&pool)
        .await
        .unwrap();
        pool.close().await;
        v
    })
}

#[test]
fn hand_edits_through_the_view_keep_every_other_trials_genome() {
    let dir = tempfile::tempdir().unwrap();
    let db = tiny(dir.path(), "t.db");
    let copy = dir.path().join("copy.db");
    std::fs::copy(&db, &copy).unwrap();
    let holder = one(
        &db,
        "SELECT genome_of FROM trial_rows WHERE genome_of IS NOT NULL ORDER BY id LIMIT 1",
    );
    let shared = sharers(&db, holder);
    assert!(!shared.is_empty());
    let ids: Vec<i64> = shared.iter().map(|(id, _)| *id).collect();

    // A new genome for the holder: its sharers keep the one they had, now stored as their own.
    sql(
        &db,
        &[&format!(
            "UPDATE trials SET genome = zeroblob(length(genome)) WHERE id = {holder}"
        )],
    );
    assert!(sharers(&db, holder).is_empty());
    assert_eq!(genomes(&db, &ids), shared);
    assert!(genomes(&db, &[holder])[0].1.iter().all(|&b| b == 0));

    // Other columns change without unsharing anything; deleting the holder keeps the sharers'
    // genomes (foreign keys off: the sharers' sources name it, as in schema 1).
    sql(
        &copy,
        &[&format!(
            "UPDATE trials SET fitness = fitness + 1 WHERE id = {holder}"
        )],
    );
    assert_eq!(sharers(&copy, holder), shared);
    rt().block_on(async {
        use sqlx::{ConnectOptions, Connection};
        let mut c = SqliteConnectOptions::new()
            .filename(&copy)
            .foreign_keys(false)
            .connect()
            .await
            .unwrap();
        sqlx::query(sqlx::AssertSqlSafe(format!(
            "DELETE FROM trials WHERE id = {holder}"
        )))
        .execute(&mut c)
        .await
        .unwrap();
        c.close().await.unwrap();
    });
    assert!(genomes(&copy, &[holder]).is_empty());
    assert_eq!(genomes(&copy, &ids), shared);

    // An insert through the view stores the genome it is given.
    sql(
        &copy,
        &[&format!(
            "INSERT INTO trials (id, robot_id, idx, kind, source_trial_id, genome, fitness) \
             VALUES ({holder}, {}, {}, 'suggested', NULL, x'000000000000f03f', 1.5)",
            holder >> 14,
            holder & 16383
        )],
    );
    assert_eq!(
        genomes(&copy, &[holder]),
        vec![(holder, vec![0, 0, 0, 0, 0, 0, 0xf0, 0x3f])]
    );
}

/// A schema-1 copy of `db` (the tables and rows of a database that lamarck wrote before
/// schema 2: every genome stored in the `trials` table), built from migration 0001's text and
/// the rows `db`'s `trials` view reads. `cut` drops the last generation's robots (an
/// unfinished run, as a killed task leaves it).
fn schema_1_copy(db: &Path, out: &Path, cut: Option<u32>) {
    let ddl = include_str!("../migrations/0001_lineage.sql");
    rt().block_on(async {
        use sqlx::{ConnectOptions, Connection};
        let mut c = SqliteConnectOptions::new()
            .filename(out)
            .create_if_missing(true)
            .page_size(16384)
            .journal_mode(sqlx::sqlite::SqliteJournalMode::Wal)
            .connect()
            .await
            .unwrap();
        sqlx::raw_sql(sqlx::AssertSqlSafe(ddl))
            .execute(&mut c)
            .await
            .unwrap();
        let from = db.display().to_string();
        let cut = cut.map(i64::from).unwrap_or(i64::MAX);
        for q in [
            format!("ATTACH DATABASE '{from}' AS src"),
            "CREATE TABLE _sqlx_migrations AS SELECT * FROM src._sqlx_migrations WHERE version = 1"
                .to_string(),
            "INSERT INTO runs SELECT * FROM src.runs".to_string(),
            format!(
                "INSERT INTO generations SELECT run_id, generation, environment_json, goal, sensor, \
                 CASE WHEN generation < {cut} THEN mean_fitness END, \
                 CASE WHEN generation < {cut} THEN best_fitness END, \
                 CASE WHEN generation < {cut} THEN mean_before_fitness END \
                 FROM src.generations"
            ),
            format!("INSERT INTO robots SELECT * FROM src.robots WHERE generation < {cut} ORDER BY id"),
            format!(
                "INSERT INTO trials SELECT t.* FROM src.trials t JOIN src.robots r ON r.id = t.robot_id \
                 WHERE r.generation < {cut} ORDER BY t.id"
            ),
            format!(
                "UPDATE runs SET status = CASE WHEN {cut} < generations THEN 'interrupted' ELSE status END"
            ),
            "PRAGMA user_version = 2".to_string(),
        ] {
            sqlx::query(sqlx::AssertSqlSafe(q.clone()))
                .execute(&mut c)
                .await
                .unwrap_or_else(|e| panic!("{q}: {e}"));
        }
        let wv: i64 = sqlx::query_scalar("PRAGMA src.user_version")
            .fetch_one(&mut c)
            .await
            .unwrap();
        sqlx::query(sqlx::AssertSqlSafe(format!("PRAGMA user_version = {wv}")))
            .execute(&mut c)
            .await
            .unwrap();
        sqlx::query("DETACH DATABASE src")
            .execute(&mut c)
            .await
            .unwrap();
        c.close().await.unwrap();
    });
}

#[test]
fn a_schema_1_database_reads_merges_resumes_and_upgrades_to_the_same_rows() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let reference = tiny(d, "reference.db");

    // Finished, schema 1: every reader reads it as it is, without writing to it.
    let old = d.join("old.db");
    schema_1_copy(&reference, &old, None);
    assert_eq!(
        one(
            &old,
            "SELECT count(*) FROM sqlite_master WHERE name = 'trial_rows'"
        ),
        0
    );
    assert!(dump(&old).starts_with("schema migrations 1\n"));
    assert_eq!(rows(&old), rows(&reference), "the schema-1 copy differs");
    let bytes = std::fs::read(&old).unwrap();
    for args in [
        vec!["status", "--db", s(&old)],
        vec!["export", "--db", s(&old), "--format", "csv"],
        vec!["lineage", "--db", s(&old), "--robot", "268451841"],
    ] {
        let ours = stdout_ok(&args);
        let mut theirs = args.clone();
        theirs[2] = s(&reference);
        assert_eq!(
            ours.replace(s(&old), "DB"),
            stdout_ok(&theirs).replace(s(&reference), "DB"),
            "{args:?}"
        );
    }
    run_ok(&["report", "--db", s(&old), "--out", s(&d.join("report"))]);
    assert!(
        std::fs::read(&old).unwrap() == bytes,
        "a reader wrote to it"
    );

    // Merged with a schema-2 database's runs, its rows are copied exactly.
    let out = d.join("merged.db");
    run_ok(&["merge", s(&out), s(&old)]);
    assert_eq!(rows(&out), rows(&reference));

    // Unfinished, schema 1: resume upgrades it and finishes it as an uninterrupted run did.
    let cut = d.join("cut.db");
    schema_1_copy(&reference, &cut, Some(2));
    assert!(rows(&cut) != rows(&reference));
    run_ok(&["resume", "--db", s(&cut), "--threads", "2"]);
    assert!(dump(&cut).starts_with("schema migrations 1,2,3\n"));
    assert_eq!(
        rows(&cut),
        rows(&reference),
        "the resumed schema-1 run differs"
    );
    // Old rows kept their genomes; the ones written after the upgrade share them.
    assert_eq!(
        one(
            &cut,
            "SELECT count(*) FROM trial_rows t JOIN robots r ON r.id = t.robot_id \
             WHERE r.generation < 2 AND t.genome IS NULL"
        ),
        0
    );
    assert_eq!(
        one(
            &cut,
            "SELECT count(*) FROM trial_rows t JOIN robots r ON r.id = t.robot_id \
             WHERE r.generation = 2 AND t.genome IS NULL"
        ),
        one(
            &cut,
            "SELECT count(*) FROM trials t JOIN robots r ON r.id = t.robot_id \
             WHERE r.generation = 2 AND t.kind = 'inherited'"
        )
    );
}
