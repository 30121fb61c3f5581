//! The lineage store against real SQLite files: round trips, atomicity, the open-time
//! errors, the CLI queries, the writer task and the canonical dump.

use lamarck::episode::Goal;
use lamarck::learn::TrialKind;
use lamarck::store::{
    GenStats, GenerationRow, GenerationStats, LineageStore, NewRobot, NewRun, NewTrial, RobotIds,
    RunState, Store, StoreError, StoreHandle, write_generation_stats_csv,
};
use std::path::{Path, PathBuf};

use crate::common;

const BODY: &str = "00300/01330/11111/01010/01010";

/// Deterministic, varied genes (not all round numbers, so bit-exactness means something).
fn genes(seed: u64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| ((seed * 7919 + i as u64) as f64 * 0.754_877_666_2).sin())
        .collect()
}

fn new_run(condition: &str, repetition: u32) -> NewRun {
    NewRun {
        scenario_name: "test".into(),
        scenario_hash: "ab12".into(),
        scenario_text: "name = \"test\"\n[evolution]\ngenerations = 3\n".into(),
        condition: condition.into(),
        condition_json: "{\"learner\":\"bo\"}".into(),
        repetition,
        seed: u64::MAX - 7, // above i64::MAX: exercises the bit-pattern storage
        generations: 3,
    }
}

fn generation(run_id: i64, generation: u32) -> GenerationRow {
    GenerationRow {
        run_id,
        generation,
        environment_json: format!("{{\"kind\":\"rugged\",\"steps\":[{generation},0,1]}}"),
        goal: if generation.is_multiple_of(2) {
            Goal::Right
        } else {
            Goal::Left
        },
        sensor: generation == 1,
        stats: None,
    }
}

fn robot(
    run_id: i64,
    generation: u32,
    slot: u32,
    parent_id: Option<i64>,
    fitness: f64,
) -> NewRobot {
    NewRobot {
        run_id,
        generation,
        slot,
        parent_id,
        body: BODY.into(),
        genome: Some(genes(u64::from(generation * 100 + slot), 5)),
        fitness,
        before_fitness: Some(fitness / 2.0),
        seed: 1000 + u64::from(slot),
    }
}

fn trial(
    idx: u32,
    kind: TrialKind,
    source: Option<i64>,
    genome: Vec<f64>,
    fitness: f64,
) -> NewTrial {
    NewTrial {
        idx,
        kind,
        source_trial_id: source,
        genome,
        fitness,
    }
}

fn own_trials(seed: u64, fitness: &[f64]) -> Vec<NewTrial> {
    fitness
        .iter()
        .enumerate()
        .map(|(i, &f)| {
            let kind = if i == 0 {
                TrialKind::Initial
            } else {
                TrialKind::Suggested
            };
            trial(i as u32, kind, None, genes(seed * 50 + i as u64, 5), f)
        })
        .collect()
}

fn db(dir: &tempfile::TempDir, name: &str) -> PathBuf {
    dir.path().join(name)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|g| g.to_bits()).collect()
}

#[tokio::test]
async fn a_run_with_two_generations_round_trips_bit_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(db(&dir, "lineage.db")).await.unwrap();
    let run = new_run("bo-lamarckian-rugged-c10", 4);
    let run_id = store.create_run(&run).await.unwrap();
    assert_eq!(store.last_generation(run_id).await.unwrap(), None);

    store
        .insert_generation(&generation(run_id, 0))
        .await
        .unwrap();
    let mut g0 = Vec::new();
    for slot in 0..2 {
        let mut r = robot(run_id, 0, slot, None, 3.0 + f64::from(slot));
        // Values that a decimal round trip could damage.
        r.genome = Some(vec![0.1, -0.0, 1.0 / 3.0, f64::MIN_POSITIVE, -1.0]);
        let trials = own_trials(u64::from(slot), &[1.5, 3.0 + f64::from(slot), 0.25]);
        let ids = store.insert_robot(&r, &trials).await.unwrap();
        assert_eq!(ids.1.len(), 3);
        g0.push((ids, r, trials));
    }
    let stats0 = GenerationStats {
        mean: 3.5,
        best: 4.0,
        mean_before: Some(1.75),
    };
    store.finish_generation(run_id, 0, &stats0).await.unwrap();

    // Generation 1: a Lamarckian offspring of slot 1, inheriting its trials 1 and 0.
    store
        .insert_generation(&generation(run_id, 1))
        .await
        .unwrap();
    let ((parent_id, parent_trials), _, parent_new_trials) = &g0[1];
    let mut child = robot(run_id, 1, 0, Some(*parent_id), 6.0);
    child.genome = None;
    let child_trials = vec![
        trial(
            0,
            TrialKind::Inherited,
            Some(parent_trials[1]),
            parent_new_trials[1].genome.clone(),
            4.5,
        ),
        trial(
            1,
            TrialKind::Inherited,
            Some(parent_trials[0]),
            parent_new_trials[0].genome.clone(),
            1.0,
        ),
        trial(2, TrialKind::Suggested, None, genes(77, 5), 6.0),
    ];
    let (child_id, child_trial_ids) = store.insert_robot(&child, &child_trials).await.unwrap();
    drop(store);

    // Read back through a fresh read-only store: what resume sees.
    let store = Store::open_read_only(db(&dir, "lineage.db")).await.unwrap();
    let runs = store.runs().await.unwrap();
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0].id, run_id);
    assert_eq!(runs[0].run, run);
    assert_eq!(runs[0].status, RunState::Running);
    assert!(!runs[0].created_at.is_empty());
    assert_eq!(store.run(run_id).await.unwrap().unwrap(), runs[0]);
    assert_eq!(store.run(run_id + 1).await.unwrap(), None);

    let gen0 = store.generation(run_id, 0).await.unwrap().unwrap();
    assert_eq!(gen0.stats, Some(stats0));
    assert!(gen0.is_finished());
    let last = store.last_generation(run_id).await.unwrap().unwrap();
    assert_eq!(last.generation, 1);
    assert!(!last.is_finished());
    assert_eq!(last, generation(run_id, 1));

    let stored0 = store.robots(run_id, 0).await.unwrap();
    assert_eq!(stored0.len(), 2);
    for (s, ((id, trial_ids), r, trials)) in stored0.iter().zip(&g0) {
        assert_eq!(s.robot.id, *id);
        assert_eq!(
            bits(s.robot.robot.genome.as_ref().unwrap()),
            bits(r.genome.as_ref().unwrap())
        );
        assert_eq!(&s.robot.robot, r);
        let got: Vec<&NewTrial> = s.trials.iter().map(|t| &t.trial).collect();
        assert_eq!(got, trials.iter().collect::<Vec<_>>());
        assert_eq!(
            s.trials.iter().map(|t| t.id).collect::<Vec<_>>(),
            *trial_ids
        );
        for (t, n) in s.trials.iter().zip(trials) {
            assert_eq!(bits(&t.trial.genome), bits(&n.genome));
        }
    }

    let stored1 = store.robots(run_id, 1).await.unwrap();
    assert_eq!(stored1.len(), 1);
    let c = &stored1[0];
    assert_eq!(c.robot.id, child_id);
    assert_eq!(c.robot.robot, child);
    assert_eq!(c.robot.robot.genome, None);
    assert_eq!(
        c.trials.iter().map(|t| t.id).collect::<Vec<_>>(),
        child_trial_ids
    );
    // Every inherited source resolves to the parent's trial with the same genome.
    let parent = &stored0[1];
    for t in c
        .trials
        .iter()
        .filter(|t| t.trial.kind == TrialKind::Inherited)
    {
        let src = parent
            .trials
            .iter()
            .find(|p| Some(p.id) == t.trial.source_trial_id)
            .expect("source is one of the parent's trials");
        assert_eq!(src.robot_id, parent.robot.id);
        assert_eq!(bits(&src.trial.genome), bits(&t.trial.genome));
    }
}

#[tokio::test]
async fn a_robot_is_stored_whole_or_not_at_all() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(db(&dir, "atomic.db")).await.unwrap();
    let run_id = store.create_run(&new_run("c", 0)).await.unwrap();
    store
        .insert_generation(&generation(run_id, 0))
        .await
        .unwrap();

    // The third trial repeats index 1: the UNIQUE(robot_id, idx) constraint fails after the
    // robot row and two trials were written inside the transaction.
    let mut trials = own_trials(1, &[1.0, 2.0, 3.0]);
    trials[2].idx = 1;
    let err = store
        .insert_robot(&robot(run_id, 0, 0, None, 3.0), &trials)
        .await
        .unwrap_err();
    assert!(matches!(err, StoreError::Constraint { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains("atomic.db") && msg.contains("slot 0") && msg.contains("trial 1"),
        "{msg}"
    );
    assert!(store.robots(run_id, 0).await.unwrap().is_empty());

    // An inherited trial without a source violates a CHECK: nothing stored either.
    let bad = vec![trial(0, TrialKind::Inherited, None, genes(1, 5), 1.0)];
    let err = store
        .insert_robot(&robot(run_id, 0, 1, None, 1.0), &bad)
        .await
        .unwrap_err();
    assert!(matches!(err, StoreError::Constraint { .. }), "{err}");
    assert!(store.robots(run_id, 0).await.unwrap().is_empty());

    // A batch is one transaction: a bad second robot keeps the first one out too.
    let batch = vec![
        (robot(run_id, 0, 2, None, 1.0), own_trials(2, &[1.0])),
        (robot(run_id, 0, 3, None, 1.0), trials.clone()),
    ];
    assert!(store.insert_robots(&batch).await.is_err());
    assert!(store.robots(run_id, 0).await.unwrap().is_empty());
    let dump = store.dump().await.unwrap();
    assert!(
        !dump.contains("\nrobot ") && !dump.contains("\ntrial "),
        "{dump}"
    );

    // And a valid robot afterwards is stored with all its trials.
    store
        .insert_robot(
            &robot(run_id, 0, 0, None, 3.0),
            &own_trials(1, &[1.0, 2.0, 3.0]),
        )
        .await
        .unwrap();
    let stored = store.robots(run_id, 0).await.unwrap();
    assert_eq!(stored.len(), 1);
    assert_eq!(stored[0].trials.len(), 3);
}

#[tokio::test]
async fn values_sqlite_would_alter_are_rejected_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(db(&dir, "nan.db")).await.unwrap();
    let run_id = store.create_run(&new_run("c", 0)).await.unwrap();
    store
        .insert_generation(&generation(run_id, 0))
        .await
        .unwrap();
    let trials = own_trials(1, &[1.0, f64::NAN]);
    let err = store
        .insert_robot(&robot(run_id, 0, 0, None, 1.0), &trials)
        .await
        .unwrap_err();
    assert!(matches!(err, StoreError::BadValue { .. }));
    assert!(err.to_string().contains("trial 1 fitness is NaN"), "{err}");

    // A body that is not the 5x5 text form, and a parent from the wrong generation.
    let mut r = robot(run_id, 0, 0, None, 1.0);
    r.body = "00300/01330".into();
    assert!(matches!(
        store.insert_robot(&r, &[]).await,
        Err(StoreError::Constraint { .. })
    ));
    let (g0, _) = store
        .insert_robot(&robot(run_id, 0, 0, None, 1.0), &[])
        .await
        .unwrap();
    let orphan = robot(run_id, 0, 1, Some(g0), 1.0); // generation 0 with a parent
    assert!(matches!(
        store.insert_robot(&orphan, &[]).await,
        Err(StoreError::Constraint { .. })
    ));
    // Robots need their generation row first.
    let early = robot(run_id, 1, 0, Some(g0), 1.0);
    assert!(matches!(
        store.insert_robot(&early, &[]).await,
        Err(StoreError::Constraint { .. })
    ));
    // Same slot twice.
    let err = store
        .insert_robot(&robot(run_id, 0, 0, None, 2.0), &[])
        .await
        .unwrap_err();
    assert!(err.to_string().contains("UNIQUE"), "{err}");
}

#[tokio::test]
async fn a_text_file_is_reported_and_left_byte_for_byte_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let path = db(&dir, "notes.txt");
    let text = b"these are my notes, not a database\n".repeat(200);
    std::fs::write(&path, &text).unwrap();
    for read_only in [false, true] {
        let err = if read_only {
            Store::open_read_only(&path).await.unwrap_err()
        } else {
            Store::open(&path).await.unwrap_err()
        };
        assert!(matches!(err, StoreError::NotSqlite { .. }), "{err}");
        assert!(err.to_string().contains("notes.txt"), "{err}");
    }
    assert!(
        std::fs::read(&path).unwrap() == text,
        "the text file was modified"
    );
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        names,
        vec![std::ffi::OsString::from("notes.txt")],
        "no -wal/-shm files"
    );
}

#[tokio::test]
async fn another_programs_sqlite_database_is_refused_and_unchanged() {
    use sqlx::Connection;
    let dir = tempfile::tempdir().unwrap();
    let path = db(&dir, "other.db");
    {
        let opts = sqlx::sqlite::SqliteConnectOptions::new()
            .filename(&path)
            .create_if_missing(true);
        let mut c = sqlx::SqliteConnection::connect_with(&opts).await.unwrap();
        sqlx::query("CREATE TABLE invoices (id INTEGER PRIMARY KEY, total REAL)")
            .execute(&mut c)
            .await
            .unwrap();
        c.close().await.unwrap();
    }
    let before = std::fs::read(&path).unwrap();
    let err = Store::open(&path).await.unwrap_err();
    assert!(matches!(err, StoreError::NotLamarck { .. }), "{err}");
    let err = Store::open_read_only(&path).await.unwrap_err();
    assert!(matches!(err, StoreError::NotLamarck { .. }), "{err}");
    assert!(
        std::fs::read(&path).unwrap() == before,
        "the foreign database was modified"
    );
}

/// A reader that polls a run which is just starting can open the file between its creation
/// and its first migration: that is "not yet", not "someone else's file" nor "an old schema
/// to upgrade" (python/tests/test_run.py's Ctrl-C test met it on a loaded machine).
#[tokio::test]
async fn a_database_with_no_migration_yet_reads_as_not_yet_created_and_is_left_unchanged() {
    use sqlx::Connection;
    let dir = tempfile::tempdir().unwrap();
    // An empty SQLite file, and one whose migrations table is there with nothing recorded.
    let empty = db(&dir, "empty.db");
    std::fs::write(&empty, b"").unwrap();
    let starting = db(&dir, "starting.db");
    {
        let opts = sqlx::sqlite::SqliteConnectOptions::new()
            .filename(&starting)
            .create_if_missing(true);
        let mut c = sqlx::SqliteConnection::connect_with(&opts).await.unwrap();
        sqlx::query(
            "CREATE TABLE _sqlx_migrations (version BIGINT PRIMARY KEY, description TEXT NOT NULL, \
             installed_on TIMESTAMP NOT NULL DEFAULT CURRENT_TIMESTAMP, success BOOLEAN NOT NULL, \
             checksum BLOB NOT NULL, execution_time BIGINT NOT NULL)",
        )
        .execute(&mut c)
        .await
        .unwrap();
        c.close().await.unwrap();
    }
    for path in [&empty, &starting] {
        let before = std::fs::read(path).unwrap();
        let err = Store::open_read_only(path).await.unwrap_err();
        assert!(matches!(err, StoreError::NotYetCreated { .. }), "{err}");
        assert!(err.to_string().contains("try again"), "{err}");
        assert_eq!(std::fs::read(path).unwrap(), before, "{}", path.display());
    }
    // Opened for writing, both simply become lamarck stores.
    for path in [&empty, &starting] {
        let store = Store::open(path).await.unwrap();
        store.close().await;
        Store::open_read_only(path).await.unwrap().close().await;
    }
}

#[tokio::test]
async fn a_read_only_directory_and_a_write_protected_database_get_clear_errors() {
    use std::os::unix::fs::PermissionsExt;
    const TEST: &str = "a_read_only_directory_and_a_write_protected_database_get_clear_errors";
    let dir = tempfile::tempdir().unwrap();
    let volume = dir.path().join("volume");
    std::fs::create_dir(&volume).unwrap();
    let file = volume.join("protected.db");
    Store::open(&file).await.unwrap().close().await;
    // Root ignores permission bits, so as root the directory and the file are seen through
    // read-only bind mounts (EROFS, as on a write-protected volume; the file's view sits in a
    // writable directory, as a chmod 444 file does); anyone else gets permission bits.
    let views = dir.path().join("views");
    std::fs::create_dir(&views).unwrap();
    let (ro_dir, protected, _mounts) = if common::is_root() {
        let mounts = common::ReadOnlyMount::new(&volume, &dir.path().join("ro")).and_then(|d| {
            common::ReadOnlyMount::new(&file, &views.join("protected.db")).map(|f| (d, f))
        });
        match mounts {
            Ok((d, f)) => (d.path.clone(), f.path.clone(), Some((f, d))),
            Err(why) => return common::cannot_set_up(TEST, &why),
        }
    } else {
        std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o444)).unwrap();
        let locked = dir.path().join("locked");
        std::fs::create_dir(&locked).unwrap();
        std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
        (locked, file.clone(), None)
    };
    assert!(
        std::fs::write(ro_dir.join("probe"), b"x").is_err(),
        "the read-only directory is writable"
    );
    assert!(
        std::fs::OpenOptions::new()
            .append(true)
            .open(&protected)
            .is_err(),
        "the protected file is writable"
    );

    // A new database in a directory nobody may write into.
    let target = ro_dir.join("lineage.db");
    let err = Store::open(&target).await.unwrap_err();
    assert!(matches!(err, StoreError::ReadOnly { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains(&target.display().to_string()) && msg.contains("writable"),
        "{msg}"
    );
    assert!(!target.exists());

    // An existing database that cannot be written: SQLite would open it read-only without a
    // word, so open must find out.
    let before = std::fs::read(&protected).unwrap();
    let err = Store::open(&protected).await.unwrap_err();
    assert!(matches!(err, StoreError::ReadOnly { .. }), "{err}");
    assert!(err.to_string().contains("protected.db"), "{err}");
    // Reading it is still fine, and nothing was changed.
    let reader = Store::open_read_only(&protected).await.unwrap();
    assert!(reader.runs().await.unwrap().is_empty());
    reader.close().await;
    assert!(std::fs::read(&protected).unwrap() == before);
    if !common::is_root() {
        std::fs::set_permissions(ro_dir, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
}

/// A WAL database needs a `-shm` file beside it even to be read, so in a directory nobody may
/// write into (an archive, a read-only mount) SQLite cannot open it. Readers then read the
/// file as immutable, which is exact when its `-wal` holds nothing; with rows still in the
/// `-wal` they refuse with the read-only error instead of reading a stale file.
#[tokio::test]
async fn a_database_in_a_read_only_directory_is_read_unless_its_wal_holds_rows() {
    use std::os::unix::fs::PermissionsExt;
    const TEST: &str = "a_database_in_a_read_only_directory_is_read_unless_its_wal_holds_rows";
    let dir = tempfile::tempdir().unwrap();
    let volume = dir.path().join("volume");
    std::fs::create_dir(&volume).unwrap();
    // Closed: every row is in the main file, no -wal left.
    let closed = volume.join("closed.db");
    let s = Store::open(&closed).await.unwrap();
    s.create_run(&new_run("c", 0)).await.unwrap();
    s.create_run(&new_run("c", 1)).await.unwrap();
    s.close().await;
    // Named with their sizes: an empty -wal and one holding frames are different failures.
    let side_files = |v: &Path| {
        ["closed.db-shm", "closed.db-wal"]
            .into_iter()
            .filter_map(|f| {
                let len = std::fs::metadata(v.join(f)).ok()?.len();
                Some(format!("{f} ({len} bytes)"))
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(
        side_files(&volume),
        Vec::<String>::new(),
        "left by the writer's close"
    );
    // A copy taken while its writer was open: its last run is only in the -wal.
    let live = db(&dir, "live.db");
    let s = Store::open(&live).await.unwrap();
    s.create_run(&new_run("c", 0)).await.unwrap();
    for ext in ["", "-wal"] {
        std::fs::copy(
            format!("{}{ext}", live.display()),
            format!("{}/pending.db{ext}", volume.display()),
        )
        .unwrap();
    }
    s.close().await;
    assert!(
        std::fs::metadata(volume.join("pending.db-wal"))
            .unwrap()
            .len()
            > 0
    );
    let before = std::fs::read(&closed).unwrap();
    let (ro, _mount) = if common::is_root() {
        match common::ReadOnlyMount::new(&volume, &dir.path().join("ro")) {
            Ok(m) => (m.path.clone(), Some(m)),
            Err(why) => return common::cannot_set_up(TEST, &why),
        }
    } else {
        std::fs::set_permissions(&volume, std::fs::Permissions::from_mode(0o555)).unwrap();
        (volume.clone(), None)
    };
    assert!(
        std::fs::write(ro.join("probe"), b"x").is_err(),
        "the directory is writable"
    );

    let reader = Store::open_read_only(ro.join("closed.db")).await.unwrap();
    assert_eq!(reader.runs().await.unwrap().len(), 2);
    reader.close().await;
    assert!(
        std::fs::read(&closed).unwrap() == before,
        "closed.db was modified"
    );
    assert_eq!(
        side_files(&volume),
        Vec::<String>::new(),
        "left by the reader"
    );

    let err = Store::open_read_only(ro.join("pending.db"))
        .await
        .unwrap_err();
    assert!(matches!(err, StoreError::ReadOnly { .. }), "{err}");
    assert!(err.to_string().contains("pending.db"), "{err}");
    if !common::is_root() {
        std::fs::set_permissions(&volume, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
}

#[tokio::test]
async fn a_missing_directory_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no/such/dir/lineage.db");
    let err = Store::open(&path).await.unwrap_err();
    assert!(matches!(err, StoreError::NoDirectory { .. }), "{err}");
    assert!(err.to_string().contains("no/such/dir"), "{err}");
}

#[tokio::test]
async fn reading_a_missing_path_errors_and_creates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = db(&dir, "absent.db");
    let err = Store::open_read_only(&path).await.unwrap_err();
    assert!(matches!(err, StoreError::Missing { .. }), "{err}");
    assert!(err.to_string().contains("absent.db"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// A database of 20 robots with 321-gene genomes, closed (WAL checkpointed); its bytes.
async fn closed_fixture(path: &Path) -> Vec<u8> {
    let store = Store::open(path).await.unwrap();
    let run_id = store.create_run(&new_run("c", 0)).await.unwrap();
    store
        .insert_generation(&generation(run_id, 0))
        .await
        .unwrap();
    for slot in 0..20 {
        let mut r = robot(run_id, 0, slot, None, 1.0);
        r.genome = Some(genes(u64::from(slot), 321));
        store
            .insert_robot(&r, &own_trials(u64::from(slot), &[1.0; 4]))
            .await
            .unwrap();
    }
    store.close().await; // checkpoints the WAL into the main file
    assert!(!Path::new(&format!("{}-wal", path.display())).exists());
    std::fs::read(path).unwrap()
}

#[tokio::test]
async fn a_corrupted_database_is_detected_and_left_as_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let page = 4096;
    // Damage right after the schema page (the tables SQLite reads first), and damage in the
    // last pages (robot/trial data that only the integrity scan reaches).
    for (name, damage) in [("early.db", 1..6), ("late.db", 0..0)] {
        let path = db(&dir, name);
        let mut bytes = closed_fixture(&path).await;
        let pages = bytes.len() / page;
        assert!(pages > 8, "fixture too small: {} bytes", bytes.len());
        let damage = if damage.is_empty() {
            pages - 2..pages
        } else {
            damage
        };
        for b in &mut bytes[damage.start * page..damage.end * page] {
            *b = 0xa5;
        }
        std::fs::write(&path, &bytes).unwrap();
        let err = Store::open(&path).await.unwrap_err();
        assert!(matches!(err, StoreError::Corrupt { .. }), "{name}: {err}");
        assert!(err.to_string().contains(name), "{err}");
        assert!(
            std::fs::read(&path).unwrap() == bytes,
            "{name} was modified by open"
        );
    }

    // A damaged page of an index no read of runs uses: every query of runs still works, only
    // the integrity scan notices, and its report is passed on. (This was a wrong free-list
    // count in the header until schema 2: SQLite's quick_check skips the free list of a
    // database whose schema has a view, such as `trials`.)
    let path = db(&dir, "index.db");
    let mut bytes = closed_fixture(&path).await;
    let pool = common::read_only_pool(&path).await;
    let (root, page_size): (i64, i64) = sqlx::query_as(
        "SELECT (SELECT rootpage FROM sqlite_master WHERE name = 'robots_by_parent'), \
         (SELECT page_size FROM pragma_page_size)",
    )
    .fetch_one(&pool)
    .await
    .unwrap();
    pool.close().await;
    // An invalid b-tree page type.
    bytes[((root - 1) * page_size) as usize] = 0x00;
    std::fs::write(&path, &bytes).unwrap();
    let reader = Store::open_read_only(&path).await.unwrap();
    assert_eq!(reader.runs().await.unwrap().len(), 1);
    let err = reader.quick_check().await.unwrap_err();
    assert!(matches!(err, StoreError::Corrupt { .. }), "{err}");
    reader.close().await;
    let err = Store::open(&path).await.unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, StoreError::Corrupt { .. }), "{msg}");
    assert!(
        msg.contains("quick_check") && msg.contains(&format!("page {root}")),
        "{msg}"
    );
    assert!(
        std::fs::read(&path).unwrap() == bytes,
        "index.db was modified by open"
    );
}

#[tokio::test]
async fn a_database_from_a_newer_schema_is_refused() {
    use sqlx::Connection;
    let dir = tempfile::tempdir().unwrap();
    let path = db(&dir, "future.db");
    Store::open(&path).await.unwrap().close().await;
    {
        let opts = sqlx::sqlite::SqliteConnectOptions::new().filename(&path);
        let mut c = sqlx::SqliteConnection::connect_with(&opts).await.unwrap();
        sqlx::query(
            "INSERT INTO _sqlx_migrations (version, description, success, checksum, execution_time) \
             VALUES (9999, 'from the future', 1, x'00', 0)",
        )
        .execute(&mut c)
        .await
        .unwrap();
        c.close().await.unwrap();
    }
    let err = Store::open(&path).await.unwrap_err();
    assert!(
        matches!(err, StoreError::NewerSchema { version: 9999, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("future.db") && err.to_string().contains("9999"));
    let err = Store::open_read_only(&path).await.unwrap_err();
    assert!(
        matches!(err, StoreError::NewerSchema { version: 9999, .. }),
        "{err}"
    );
}

/// Three generations; the chain is g2/s1 -> g1/s0 -> g0/s1, with siblings around it.
/// Returns the store, the run and the robot ids by (generation, slot).
async fn three_generation_fixture(path: &Path) -> (Store, i64, Vec<Vec<i64>>) {
    let store = Store::open(path).await.unwrap();
    let run_id = store
        .create_run(&new_run("bo-lamarckian-rugged-c10", 0))
        .await
        .unwrap();
    let mut ids: Vec<Vec<i64>> = Vec::new();
    let mut trial_ids: Vec<Vec<Vec<i64>>> = Vec::new();
    let fitness = [[1.0, 2.0], [3.0, 1.5], [4.0, 5.0]];
    for g in 0..3u32 {
        store
            .insert_generation(&generation(run_id, g))
            .await
            .unwrap();
        let mut row = Vec::new();
        let mut trow = Vec::new();
        for slot in 0..2u32 {
            let f = fitness[g as usize][slot as usize];
            let (parent, trials) = if g == 0 {
                (None, own_trials(u64::from(slot), &[f / 2.0, f]))
            } else {
                // Chain: g1/s0 from g0/s1, g2/s1 from g1/s0; siblings from slot 0.
                let p = if g == 1 { 1 - slot as usize } else { 0 };
                let src = &trial_ids[g as usize - 1][p];
                // Inherited trial 0 copies the parent's trial 1 (its best), trial 1 its trial 0.
                // On the chain, trial 0 improves on the parent's and trial 1 does not.
                let t = vec![
                    trial(0, TrialKind::Inherited, Some(src[1]), genes(9, 5), f),
                    trial(1, TrialKind::Inherited, Some(src[0]), genes(8, 5), -100.0),
                ];
                (Some(ids[g as usize - 1][p]), t)
            };
            let mut r = robot(run_id, g, slot, parent, f);
            r.before_fitness = Some(f - 0.5);
            let (id, tids) = store.insert_robot(&r, &trials).await.unwrap();
            row.push(id);
            trow.push(tids);
        }
        ids.push(row);
        trial_ids.push(trow);
    }
    (store, run_id, ids)
}

#[tokio::test]
async fn the_lineage_of_a_three_generation_chain_comes_back_in_order() {
    let dir = tempfile::tempdir().unwrap();
    // LAMARCK_SCHEMA_DB keeps the fixture for trying docs/schema.md's queries in sqlite3.
    let path = std::env::var_os("LAMARCK_SCHEMA_DB")
        .map(PathBuf::from)
        .unwrap_or_else(|| db(&dir, "lineage.db"));
    let (store, run_id, ids) = three_generation_fixture(&path).await;
    let chain = store.lineage(ids[2][1]).await.unwrap();
    let got: Vec<(i64, u32, u32)> = chain
        .iter()
        .map(|s| (s.robot_id, s.generation, s.slot))
        .collect();
    assert_eq!(
        got,
        vec![(ids[2][1], 2, 1), (ids[1][0], 1, 0), (ids[0][1], 0, 1)]
    );
    assert!(chain.iter().all(|s| s.run_id == run_id && s.body == BODY));
    assert_eq!(
        chain.iter().map(|s| s.fitness).collect::<Vec<_>>(),
        vec![5.0, 3.0, 2.0]
    );
    assert_eq!(chain[0].before_fitness, Some(4.5));
    // g2/s1 (5.0) copies g1/s0's trials 1 (-100) and 0 (3.0): trial 0 scores 5.0 > -100.
    // g1/s0 (3.0) copies g0/s1's trials 1 (2.0) and 0 (1.0): trial 0 scores 3.0 > 2.0.
    assert_eq!(
        chain
            .iter()
            .map(|s| (s.inherited_trials, s.inherited_improved))
            .collect::<Vec<_>>(),
        vec![(2, 1), (2, 1), (0, 0)]
    );
    assert_eq!(store.lineage(ids[0][0]).await.unwrap().len(), 1);
    let err = store.lineage(ids[2][1] + 1000).await.unwrap_err();
    assert!(matches!(err, StoreError::NotFound { .. }), "{err}");
}

#[tokio::test]
async fn whole_tables_read_as_columns_agree_with_the_row_reads() {
    let dir = tempfile::tempdir().unwrap();
    let path = db(&dir, "columns.db");
    let (store, run_id, ids) = three_generation_fixture(&path).await;
    // And a Lamarckian child stored as Lamarckian offspring are, with no genome of its own:
    // its one trial copies its parent's best.
    store
        .insert_generation(&generation(run_id, 3))
        .await
        .unwrap();
    let source = store.stored_robot(ids[2][1]).await.unwrap().unwrap().trials[0].id;
    let mut child = robot(run_id, 3, 0, Some(ids[2][1]), 6.0);
    child.genome = None;
    let (child_id, _) = store
        .insert_robot(
            &child,
            &[trial(
                0,
                TrialKind::Inherited,
                Some(source),
                genes(7, 5),
                6.0,
            )],
        )
        .await
        .unwrap();
    store.close().await;
    let store = Store::open_read_only(&path).await.unwrap();

    let gens = store.generations(None).await.unwrap();
    assert_eq!(
        gens.iter().map(|g| g.generation).collect::<Vec<_>>(),
        [0, 1, 2, 3]
    );
    assert_eq!(gens[1], store.generation(run_id, 1).await.unwrap().unwrap());
    assert!(
        store
            .generations(Some(run_id + 1))
            .await
            .unwrap()
            .is_empty()
    );

    let robots = store.robot_columns(None).await.unwrap();
    let mut flat: Vec<i64> = ids.concat();
    flat.push(child_id);
    assert_eq!(robots.id, flat);
    assert_eq!(robots.parent_id[..2], [None, None]);
    assert_eq!(robots.parent_id[2], Some(ids[0][1]));
    assert_eq!(robots.parent_id[6], Some(ids[2][1]));
    assert_eq!(robots.fitness, [1.0, 2.0, 3.0, 1.5, 4.0, 5.0, 6.0]);
    assert_eq!(robots.seed[1], 1001);
    assert_eq!(
        robots.own_genome,
        [true, true, true, true, true, true, false]
    );
    assert_eq!(robot_with(&store, run_id, 3, 0).await.genome, None);
    assert_eq!(store.robot_columns(Some(run_id)).await.unwrap(), robots);
    assert!(
        store
            .robot_columns(Some(run_id + 1))
            .await
            .unwrap()
            .id
            .is_empty()
    );

    let trials = store.trial_columns(None, None).await.unwrap();
    assert_eq!(trials.id.len(), 13);
    assert_eq!(
        store.trial_columns(Some(run_id), None).await.unwrap(),
        trials
    );
    let one = store.trial_columns(None, Some(ids[2][1])).await.unwrap();
    let stored = store.stored_robot(ids[2][1]).await.unwrap().unwrap();
    assert_eq!(
        one.id,
        stored.trials.iter().map(|t| t.id).collect::<Vec<_>>()
    );
    assert_eq!(one.kind, [TrialKind::Inherited, TrialKind::Inherited]);
    assert_eq!(
        one.source_trial_id,
        stored
            .trials
            .iter()
            .map(|t| t.trial.source_trial_id)
            .collect::<Vec<_>>()
    );
    assert_eq!(one.fitness, [5.0, -100.0]);
    // The row reads give the genomes the columns leave out, bit for bit.
    assert_eq!(stored.robot.robot, robot_with(&store, run_id, 2, 1).await);
    assert_eq!(bits(&stored.trials[0].trial.genome), bits(&genes(9, 5)));
    assert_eq!(store.stored_robot(ids[2][1] + 1000).await.unwrap(), None);
}

async fn robot_with(store: &Store, run_id: i64, generation: u32, slot: u32) -> NewRobot {
    store.robots(run_id, generation).await.unwrap()[slot as usize]
        .robot
        .robot
        .clone()
}

#[tokio::test]
async fn any_select_reads_as_typed_columns_and_cannot_write() {
    use lamarck::store::Values;
    let dir = tempfile::tempdir().unwrap();
    let path = db(&dir, "select.db");
    let (store, _, ids) = three_generation_fixture(&path).await;
    store.close().await;
    let store = Store::open_read_only(&path).await.unwrap();
    let t = store
        .select(
            "SELECT id, parent_id, fitness, body, genome, NULL AS nil, \
             CASE WHEN slot = 0 THEN 1 ELSE 'one' END AS mixed FROM robots ORDER BY id",
        )
        .await
        .unwrap();
    assert_eq!(t.rows, 6);
    let names: Vec<&str> = t.columns.iter().map(|c| c.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "id",
            "parent_id",
            "fitness",
            "body",
            "genome",
            "nil",
            "mixed"
        ]
    );
    assert_eq!(
        t.columns[0].1,
        Values::Int(ids.concat().into_iter().map(Some).collect())
    );
    let Values::Int(parents) = &t.columns[1].1 else {
        panic!("{:?}", t.columns[1].1)
    };
    assert_eq!(parents[..3], [None, None, Some(ids[0][1])]);
    assert!(matches!(&t.columns[2].1, Values::Real(v) if v[0] == Some(1.0)));
    assert!(matches!(&t.columns[3].1, Values::Text(v) if v[0].as_deref() == Some(BODY)));
    assert!(matches!(&t.columns[4].1, Values::Blob(v) if v[0].as_ref().map(Vec::len) == Some(40)));
    assert_eq!(t.columns[5].1, Values::Real(vec![None; 6]));
    assert!(
        matches!(&t.columns[6].1, Values::Text(v) if v[0].as_deref() == Some("1") && v[1].as_deref() == Some("one"))
    );

    let empty = store
        .select("SELECT id, body FROM robots WHERE id < 0")
        .await
        .unwrap();
    assert_eq!(empty.rows, 0);
    assert_eq!(
        empty
            .columns
            .iter()
            .map(|c| c.0.as_str())
            .collect::<Vec<_>>(),
        ["id", "body"]
    );

    let before = std::fs::read(&path).unwrap();
    let err = store.select("DELETE FROM robots").await.unwrap_err();
    assert!(err.to_string().contains("DELETE FROM robots"), "{err}");
    let err = store
        .select("SELECT nonsense FROM robots")
        .await
        .unwrap_err();
    assert!(err.to_string().contains("no such column"), "{err}");
    assert_eq!(store.robot_columns(None).await.unwrap().id.len(), 6);
    assert_eq!(std::fs::read(&path).unwrap(), before);
}

/// A robot's (fitness, before-learning fitness).
type Fitness = (f64, Option<f64>);

#[tokio::test]
async fn generation_stats_match_a_hand_computation() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(db(&dir, "stats.db")).await.unwrap();
    let a = store
        .create_run(&new_run("bo-darwinian, rugged", 0))
        .await
        .unwrap();
    let b = store
        .create_run(&new_run("rl-lamarckian", 1))
        .await
        .unwrap();
    // Run a, generation 0: fitness 1, 10, 2, 3 (slot order) -> mean 4, median 2.5, best 10;
    // before-learning 0.5, -, 1.5, - -> mean 1.0.
    // Run a, generation 1: fitness 5, 1, 3 -> mean 3, median 3, best 5; no before values.
    // Run b, generation 0: fitness -2 -> mean = median = best = -2.
    let fixture: [(i64, u32, &[Fitness]); 3] = [
        (
            a,
            0,
            &[
                (1.0, Some(0.5)),
                (10.0, None),
                (2.0, Some(1.5)),
                (3.0, None),
            ],
        ),
        (a, 1, &[(5.0, None), (1.0, None), (3.0, None)]),
        (b, 0, &[(-2.0, Some(-3.0))]),
    ];
    let mut parents: Vec<i64> = Vec::new();
    for (run, g, robots) in fixture {
        store.insert_generation(&generation(run, g)).await.unwrap();
        let mut these = Vec::new();
        for (slot, &(f, before)) in robots.iter().enumerate() {
            let parent = (g > 0).then(|| parents[0]);
            let mut r = robot(run, g, slot as u32, parent, f);
            r.before_fitness = before;
            these.push(store.insert_robot(&r, &[]).await.unwrap().0);
        }
        parents = these;
    }
    let expected = vec![
        GenStats {
            run_id: a,
            condition: "bo-darwinian, rugged".into(),
            repetition: 0,
            generation: 0,
            robots: 4,
            mean: 4.0,
            median: 2.5,
            best: 10.0,
            mean_before: Some(1.0),
        },
        GenStats {
            run_id: a,
            condition: "bo-darwinian, rugged".into(),
            repetition: 0,
            generation: 1,
            robots: 3,
            mean: 3.0,
            median: 3.0,
            best: 5.0,
            mean_before: None,
        },
        GenStats {
            run_id: b,
            condition: "rl-lamarckian".into(),
            repetition: 1,
            generation: 0,
            robots: 1,
            mean: -2.0,
            median: -2.0,
            best: -2.0,
            mean_before: Some(-3.0),
        },
    ];
    let all = store.generation_stats(None).await.unwrap();
    assert_eq!(all, expected);
    assert_eq!(
        store.generation_stats(Some(b)).await.unwrap(),
        expected[2..]
    );

    let mut csv = Vec::new();
    write_generation_stats_csv(&mut csv, &all).unwrap();
    assert_eq!(
        String::from_utf8(csv).unwrap(),
        format!(
            "run_id,condition,repetition,generation,robots,mean_fitness,median_fitness,best_fitness,mean_before_fitness\n\
             {a},\"bo-darwinian, rugged\",0,0,4,4,2.5,10,1\n\
             {a},\"bo-darwinian, rugged\",0,1,3,3,3,5,\n\
             {b},rl-lamarckian,1,0,1,-2,-2,-2,-3\n"
        )
    );

    let status = store.status().await.unwrap();
    assert_eq!(status.len(), 2);
    assert_eq!(
        (status[0].run_id, status[0].robots, status[0].best_fitness),
        (a, 7, Some(10.0))
    );
    assert_eq!(status[0].generations_done, 0, "no generation was finished");
    assert_eq!(status[0].generations_planned, 3);
    store
        .finish_generation(
            a,
            0,
            &GenerationStats {
                mean: 4.0,
                best: 10.0,
                mean_before: Some(1.0),
            },
        )
        .await
        .unwrap();
    store
        .set_run_status(b, RunState::Interrupted)
        .await
        .unwrap();
    let status = store.status().await.unwrap();
    assert_eq!(status[0].generations_done, 1);
    assert_eq!(status[1].status, RunState::Interrupted);
    assert!(matches!(
        store.set_run_status(b + 10, RunState::Finished).await,
        Err(StoreError::NotFound { .. })
    ));
}

/// Lets every spawned task run up to its first wait (on a current-thread runtime, a task's
/// request is in the writer's queue by then: sending into a channel with room never waits).
async fn let_tasks_send() {
    for _ in 0..4 {
        tokio::task::yield_now().await;
    }
}

/// Tasks that each insert robot `slot` of generation 0 (fitness = slot, two own trials),
/// holding their own clone of `handle`.
fn queue_robots(
    handle: &StoreHandle,
    run_id: i64,
    n: u32,
) -> tokio::task::JoinSet<Result<RobotIds, StoreError>> {
    let mut tasks = tokio::task::JoinSet::new();
    for slot in 0..n {
        let h = handle.clone();
        tasks.spawn(async move {
            h.insert_robot(
                robot(run_id, 0, slot, None, f64::from(slot)),
                own_trials(u64::from(slot), &[1.0, 2.0]),
            )
            .await
        });
    }
    tasks
}

/// Every one of the `n` queued robots is stored, in slot order, with its two trials.
async fn assert_all_stored(store: &Store, run_id: i64, n: u32) {
    let stored = store.robots(run_id, 0).await.unwrap();
    assert_eq!(stored.len(), n as usize);
    assert!(
        stored
            .iter()
            .enumerate()
            .all(|(i, s)| s.robot.robot.slot == i as u32 && s.trials.len() == 2)
    );
}

#[tokio::test]
async fn shutdown_commits_everything_queued_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(db(&dir, "writer.db")).await.unwrap();
    let handle = LineageStore::spawn(store.clone());
    let run_id = handle.create_run(new_run("c", 0)).await.unwrap();
    handle
        .insert_generation(generation(run_id, 0))
        .await
        .unwrap();
    let n = 60u32;
    let mut tasks = queue_robots(&handle, run_id, n);
    let_tasks_send().await;
    handle.shutdown().await.unwrap();
    let mut ok = 0;
    while let Some(res) = tasks.join_next().await {
        let (_, trial_ids) = res.unwrap().unwrap();
        assert_eq!(trial_ids.len(), 2);
        ok += 1;
    }
    assert_eq!(ok, n);
    assert_all_stored(&store, run_id, n).await;
    let err = handle.flush().await.unwrap_err();
    assert!(matches!(err, StoreError::WriterStopped { .. }), "{err}");
}

#[tokio::test]
async fn a_failing_robot_in_a_batch_does_not_lose_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(db(&dir, "batch.db")).await.unwrap();
    let handle = LineageStore::spawn(store.clone());
    let run_id = handle.create_run(new_run("c", 0)).await.unwrap();
    handle
        .insert_generation(generation(run_id, 0))
        .await
        .unwrap();
    let mut tasks = tokio::task::JoinSet::new();
    for slot in 0..10u32 {
        let h = handle.clone();
        tasks.spawn(async move {
            let mut trials = own_trials(u64::from(slot), &[1.0, 2.0]);
            if slot == 4 {
                trials[1].idx = 0; // duplicate index: this robot must fail alone
            }
            (
                slot,
                h.insert_robot(robot(run_id, 0, slot, None, 1.0), trials)
                    .await,
            )
        });
    }
    let_tasks_send().await;
    handle.flush().await.unwrap();
    while let Some(res) = tasks.join_next().await {
        let (slot, res) = res.unwrap();
        assert_eq!(res.is_err(), slot == 4, "slot {slot}: {res:?}");
    }
    let slots: Vec<u32> = store
        .robots(run_id, 0)
        .await
        .unwrap()
        .iter()
        .map(|s| s.robot.robot.slot)
        .collect();
    assert_eq!(slots, vec![0, 1, 2, 3, 5, 6, 7, 8, 9]);
}

#[tokio::test]
async fn dropping_every_handle_commits_what_was_queued_and_ends_the_writer() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(db(&dir, "dropped.db")).await.unwrap();
    let (handle, writer) = LineageStore::spawn_joinable(store.clone());
    let run_id = handle.create_run(new_run("c", 0)).await.unwrap();
    handle
        .insert_generation(generation(run_id, 0))
        .await
        .unwrap();
    // 40 robots queued by tasks holding the only other handles; the original handle is
    // dropped while they wait, so the writer ends only when the last of them has its answer.
    let n = 40u32;
    let mut tasks = queue_robots(&handle, run_id, n);
    let_tasks_send().await;
    drop(handle);
    while let Some(res) = tasks.join_next().await {
        assert_eq!(res.unwrap().unwrap().1.len(), 2);
    }
    // The last handle went with the last task: the writer task ends by itself (a writer
    // left waiting on its queue would hold the database open until the process exits).
    tokio::time::timeout(std::time::Duration::from_secs(60), writer)
        .await
        .expect("the writer task ends once every handle is dropped")
        .expect("the writer task did not panic");
    assert_all_stored(&store, run_id, n).await;
}

/// Builds the same content, storing generation 1's robots in the given slot order; with
/// `reopen`, closes and reopens the file halfway through generation 1 (as resume does).
async fn same_content(path: &Path, order: &[u32], tweak: bool, reopen: bool) -> Store {
    let mut store = Store::open(path).await.unwrap();
    let run_id = store.create_run(&new_run("c", 0)).await.unwrap();
    store
        .insert_generation(&generation(run_id, 0))
        .await
        .unwrap();
    let (p, pt) = store
        .insert_robot(&robot(run_id, 0, 0, None, 2.0), &own_trials(0, &[1.0, 2.0]))
        .await
        .unwrap();
    store
        .insert_generation(&generation(run_id, 1))
        .await
        .unwrap();
    for (i, &slot) in order.iter().enumerate() {
        if reopen && i == order.len() / 2 {
            store.close().await;
            store = Store::open(path).await.unwrap();
        }
        let mut r = robot(run_id, 1, slot, Some(p), 3.0);
        if tweak && slot == 2 {
            r.fitness = f64::from_bits(3.0f64.to_bits() + 1); // one ulp
        }
        let t = vec![trial(
            0,
            TrialKind::Inherited,
            Some(pt[slot as usize % 2]),
            genes(3, 5),
            3.0,
        )];
        store.insert_robot(&r, &t).await.unwrap();
    }
    store
        .finish_generation(
            run_id,
            1,
            &GenerationStats {
                mean: 3.0,
                best: 3.0,
                mean_before: None,
            },
        )
        .await
        .unwrap();
    store
}

#[tokio::test]
async fn equal_content_gives_equal_dumps_and_one_changed_value_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let a = same_content(&db(&dir, "a.db"), &[0, 1, 2, 3], false, false).await;
    // Different insertion order: robot and trial ids are derived from (run, generation,
    // slot, index), so neither the content nor the ids may change.
    let b = same_content(&db(&dir, "b.db"), &[3, 1, 0, 2], false, false).await;
    let c = same_content(&db(&dir, "c.db"), &[0, 1, 2, 3], true, false).await;
    // Written in two sessions: the same content.
    let d = same_content(&db(&dir, "d.db"), &[1, 0, 3, 2], false, true).await;
    assert_eq!(d.dump().await.unwrap(), a.dump().await.unwrap());
    let (da, db_, dc) = (
        a.dump().await.unwrap(),
        b.dump().await.unwrap(),
        c.dump().await.unwrap(),
    );
    assert_eq!(da, db_);
    assert_ne!(da, dc);
    let diff: Vec<(&str, &str)> = da.lines().zip(dc.lines()).filter(|(x, y)| x != y).collect();
    assert_eq!(diff.len(), 1, "{diff:?}");
    assert!(diff[0].0.starts_with("robot r0/g1/s2 "), "{diff:?}");
    // The dump shows links by meaning and genomes in hex.
    assert!(da.contains("robot r0/g1/s3 parent=r0/g0/s0 "), "{da}");
    assert!(
        da.contains("trial r0/g1/s3#0 kind=inherited source=r0/g0/s0#1 "),
        "{da}"
    );
    assert!(!da.contains("created_at"));
    let own = lamarck::store::genome::encode(&genes(3, 5));
    let hex: String = own.iter().map(|b| format!("{b:02x}")).collect();
    assert!(da.contains(&format!("genome={hex}")));
}
