//! End-to-end tests of the evolution engine through the `lamarck` binary: what a run stores,
//! determinism across thread counts, resume after SIGKILL, and bad inputs.

use lamarck::evolve::mutate_genome;
use lamarck::learn::TrialKind;
use lamarck::scenario::Scenario;
use lamarck::seed::{self, Purpose};
use lamarck::store::Store;
use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::time::Duration;

use crate::common;
use common::{TINY, dump, is_root, lamarck, rt, signal};

fn run_ok(args: &[&str]) -> Output {
    let out = lamarck().args(args).output().expect("lamarck runs");
    assert!(
        out.status.success(),
        "lamarck {args:?} failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn tiny_db(dir: &Path, name: &str, threads: &str) -> PathBuf {
    let db = dir.join(name);
    run_ok(&[
        "run",
        TINY,
        "--db",
        db.to_str().unwrap(),
        "--threads",
        threads,
    ]);
    db
}

#[test]
fn a_tiny_scenario_stores_what_it_ran() {
    let dir = tempfile::tempdir().unwrap();
    let db = tiny_db(dir.path(), "tiny.db", "2");
    let scenario = Scenario::load(Path::new(TINY)).unwrap();
    let pop = scenario.evolution.population;
    let gens = scenario.evolution.generations;
    rt().block_on(async {
        let store = Store::open_read_only(&db).await.unwrap();
        let runs = store.runs().await.unwrap();
        assert_eq!(runs.len(), scenario.tasks().len());
        let mut lamarckian_bo_checked = 0;
        let mut lamarckian_rl_checked = 0;
        let mut darwinian_checked = std::collections::BTreeMap::new();
        for (run, task) in runs.iter().zip(scenario.tasks()) {
            assert_eq!(run.run.condition, task.condition.name());
            let budget = scenario.learner_for(&task.condition).trials();
            let mut previous: Vec<lamarck::store::StoredRobot> = Vec::new();
            for g in 0..gens {
                let robots = store.robots(run.id, g as u32).await.unwrap();
                assert_eq!(robots.len(), pop, "run {} generation {g}", run.id);
                for r in &robots {
                    assert_eq!(r.trials.len(), budget, "robot {}", r.robot.id);
                    let best = r
                        .trials
                        .iter()
                        .map(|t| t.trial.fitness)
                        .fold(f64::MIN, f64::max);
                    assert_eq!(r.robot.robot.fitness, best);
                    if g == 0 {
                        assert!(r.robot.robot.parent_id.is_none());
                        continue;
                    }
                    let parent = previous
                        .iter()
                        .find(|p| Some(p.robot.id) == r.robot.robot.parent_id)
                        .expect("every offspring's parent is in the previous generation");
                    let lamarckian = task.condition.name().contains("lamarckian");
                    let bo = task.condition.name().starts_with("bo");
                    if lamarckian && bo {
                        // Its first 8 trials are its parent's 8 best genomes, best first,
                        // each linked to its source trial.
                        let mut by_fitness: Vec<_> = parent.trials.iter().collect();
                        by_fitness.sort_by(|a, b| {
                            b.trial
                                .fitness
                                .total_cmp(&a.trial.fitness)
                                .then(a.trial.idx.cmp(&b.trial.idx))
                        });
                        let mut expected: Vec<&lamarck::store::TrialRow> = Vec::new();
                        for t in by_fitness {
                            if expected.len() < 8
                                && !expected.iter().any(|e| e.trial.genome == t.trial.genome)
                            {
                                expected.push(t);
                            }
                        }
                        for (t, src) in r.trials.iter().zip(&expected) {
                            assert_eq!(t.trial.kind, TrialKind::Inherited);
                            assert_eq!(t.trial.genome, src.trial.genome);
                            assert_eq!(t.trial.source_trial_id, Some(src.id));
                        }
                        assert_eq!(r.trials[expected.len()].trial.kind, TrialKind::Suggested);
                        lamarckian_bo_checked += 1;
                    }
                    if lamarckian && !bo {
                        // RL: the first episode starts from the genome at the start of the
                        // parent's best episode (best fitness, the earlier on a tie), linked
                        // to that trial; the offspring has no genome of its own, and its
                        // before-learning fitness is that first episode's.
                        let best = parent
                            .trials
                            .iter()
                            .max_by(|a, b| {
                                a.trial
                                    .fitness
                                    .total_cmp(&b.trial.fitness)
                                    .then(b.trial.idx.cmp(&a.trial.idx))
                            })
                            .unwrap();
                        let first = &r.trials[0];
                        assert_eq!(first.trial.kind, TrialKind::Inherited);
                        assert_eq!(first.trial.genome, best.trial.genome);
                        assert_eq!(first.trial.source_trial_id, Some(best.id));
                        assert_eq!(r.robot.robot.genome, None);
                        assert_eq!(r.robot.robot.before_fitness, Some(first.trial.fitness));
                        assert!(
                            r.trials[1..]
                                .iter()
                                .all(|t| t.trial.kind == TrialKind::Episode
                                    && t.trial.source_trial_id.is_none())
                        );
                        lamarckian_rl_checked += 1;
                    }
                    if !lamarckian {
                        // The genome is the parent's plus exactly the seeded mutation.
                        let pg = parent.robot.robot.genome.as_ref().unwrap();
                        let mut rng = seed::rng(seed::derive(
                            task.seed,
                            g as u64,
                            r.robot.robot.slot as u64,
                            Purpose::Genome,
                        ));
                        let expected = mutate_genome(pg, scenario.evolution.genome_sigma, &mut rng);
                        let own = r.robot.robot.genome.as_ref().unwrap();
                        assert_eq!(own, &expected);
                        assert_ne!(own, pg);
                        assert_eq!(
                            &r.trials[0].trial.genome, own,
                            "Darwinian trial 0 is the genome"
                        );
                        assert_eq!(r.trials[0].trial.kind, TrialKind::Initial);
                        assert_eq!(
                            r.robot.robot.before_fitness,
                            Some(r.trials[0].trial.fitness),
                            "Darwinian before-learning fitness is trial 0's"
                        );
                        *darwinian_checked.entry(bo).or_insert(0) += 1;
                    }
                }
                previous = robots;
            }
        }
        // tiny has one run of each condition: every offspring of each was checked.
        let offspring = pop * (gens - 1);
        assert_eq!(lamarckian_bo_checked, offspring);
        assert_eq!(lamarckian_rl_checked, offspring);
        assert_eq!(darwinian_checked.get(&true), Some(&offspring), "BO");
        assert_eq!(darwinian_checked.get(&false), Some(&offspring), "RL");
    });
}

#[test]
fn one_and_two_threads_give_identical_databases() {
    let dir = tempfile::tempdir().unwrap();
    let one = tiny_db(dir.path(), "one.db", "1");
    let two = tiny_db(dir.path(), "two.db", "2");
    let (a, b) = (dump(&one), dump(&two));
    assert!(a.len() > 10_000, "the dump holds the rows");
    assert!(a == b, "databases differ between 1 and 2 threads");
}

/// Robots stored so far in `db`, read over a read-only connection while a run writes it
/// (WAL: readers do not block the writer); `None` before the file or its schema exists.
fn robots_stored(db: &Path) -> Option<i64> {
    if !db.exists() {
        return None;
    }
    rt().block_on(async {
        let opts = sqlx::sqlite::SqliteConnectOptions::new()
            .filename(db)
            .read_only(true);
        let mut c = <sqlx::SqliteConnection as sqlx::Connection>::connect_with(&opts)
            .await
            .ok()?;
        let n = sqlx::query_scalar::<_, i64>("SELECT count(*) FROM robots")
            .fetch_one(&mut c)
            .await
            .ok();
        let _ = sqlx::Connection::close(c).await;
        n
    })
}

/// Starts `args` and waits until at least `robots` robots are stored, then returns the
/// still-running child; `None` if the run ended first.
fn start_and_wait_for_robots(args: &[&str], db: &Path, robots: i64) -> Option<Child> {
    let mut child = lamarck()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    loop {
        if child.try_wait().unwrap().is_some() {
            return None;
        }
        if robots_stored(db).is_some_and(|n| n >= robots) {
            return Some(child);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// tiny stores 4 runs × 3 generations × 4 robots.
const TINY_ROBOTS: i64 = 48;

#[test]
fn sigkill_after_stored_robots_then_resume_gives_the_uninterrupted_database() {
    let dir = tempfile::tempdir().unwrap();
    let reference = tiny_db(dir.path(), "reference.db", "2");
    // Kills on an observed event, not a time: once 6, then 20, then 34 of the 48 robots are
    // stored (each attempt resumes what the last left), so every kill lands mid-run however
    // busy the machine is.
    let db = dir.path().join("killed.db");
    let dbs = db.to_str().unwrap();
    let mut kills = 0;
    for (attempt, at) in [6, 20, 34].into_iter().enumerate() {
        let args: Vec<&str> = if attempt == 0 {
            vec!["run", TINY, "--db", dbs, "--threads", "2"]
        } else {
            vec!["resume", "--db", dbs, "--threads", "2"]
        };
        let Some(mut child) = start_and_wait_for_robots(&args, &db, at) else {
            panic!("attempt {attempt}: the run ended before {at} robots were stored");
        };
        child.kill().unwrap(); // SIGKILL
        let status = child.wait().unwrap();
        if std::os::unix::process::ExitStatusExt::signal(&status) == Some(9) {
            kills += 1;
        }
        let stored = robots_stored(&db).unwrap();
        assert!(
            (at..TINY_ROBOTS).contains(&stored),
            "attempt {attempt}: {stored} robots after the kill"
        );
        assert!(needs_resume(&db));
    }
    assert_eq!(kills, 3, "every kill met a running process");
    run_ok(&["resume", "--db", dbs, "--threads", "2"]);
    assert!(dump(&db) == dump(&reference), "resumed database differs");
}

#[test]
fn ctrl_c_exits_130_with_the_resume_hint_and_resume_gives_the_uninterrupted_database() {
    let dir = tempfile::tempdir().unwrap();
    let reference = tiny_db(dir.path(), "reference.db", "2");
    let db = dir.path().join("interrupted.db");
    let dbs = db.to_str().unwrap();
    let child = start_and_wait_for_robots(&["run", TINY, "--db", dbs, "--threads", "2"], &db, 10)
        .expect("the run ended before 10 robots were stored");
    assert!(signal(child.id(), "-INT"));
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains(&format!("lamarck resume --db {dbs}")),
        "no resume hint: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    // Every robot finished before the signal is stored, and the run is not done.
    let stored = robots_stored(&db).unwrap();
    assert!((10..TINY_ROBOTS).contains(&stored), "{stored} robots");
    let status = String::from_utf8_lossy(&run_ok(&["status", "--db", dbs]).stdout).to_string();
    assert!(status.contains("interrupted"), "{status}");
    run_ok(&["resume", "--db", dbs, "--threads", "2"]);
    assert!(!needs_resume(&db));
    assert!(dump(&db) == dump(&reference), "resumed database differs");
}

fn needs_resume(db: &Path) -> bool {
    if !db.exists() {
        return true;
    }
    let out = lamarck()
        .args(["status", "--db", db.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    !out.status.success()
        || text.lines().skip(1).count() < 4
        || text.lines().skip(1).any(|l| !l.contains("finished"))
}

fn expect_code(args: &[&str], code: i32, needle: &str) -> String {
    let out = lamarck().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(code), "lamarck {args:?}: {err}");
    assert!(
        err.contains(needle),
        "lamarck {args:?}: expected '{needle}' in: {err}"
    );
    err
}

#[test]
fn bad_inputs_get_clear_errors_and_alter_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n);
    let tiny = std::fs::read_to_string(TINY).unwrap();
    let write = |n: &str, text: &str| {
        std::fs::write(p(n), text).unwrap();
        p(n).to_str().unwrap().to_string()
    };
    let malformed = write(
        "malformed.toml",
        "name = \"x\"\n[evolution\npopulation = 3\n",
    );
    expect_code(&["check", &malformed], 2, "malformed.toml");
    let unknown = write(
        "unknown.toml",
        &tiny.replace("population = 4", "populaton = 4"),
    );
    expect_code(
        &["run", &unknown, "--db", p("u.db").to_str().unwrap()],
        2,
        "populaton",
    );
    assert!(!p("u.db").exists(), "a bad scenario creates no database");
    let negative = write(
        "negative.toml",
        &tiny.replace("population = 4", "population = -4"),
    );
    expect_code(&["check", &negative], 2, "line");
    expect_code(
        &["run", p("missing.toml").to_str().unwrap()],
        2,
        "missing.toml",
    );

    let text_db = write("notes.db", "these are my notes, not a database\n");
    let before = std::fs::read(&text_db).unwrap();
    expect_code(&["run", TINY, "--db", &text_db], 2, "notes.db");
    assert_eq!(
        std::fs::read(&text_db).unwrap(),
        before,
        "the file is untouched"
    );

    let ro = p("ro");
    std::fs::create_dir(&ro).unwrap();
    let mut perm = std::fs::metadata(&ro).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o555);
    std::fs::set_permissions(&ro, perm).unwrap();
    // Root ignores directory permissions, so as root use a filesystem nobody can write.
    let ro_db = if is_root() {
        PathBuf::from("/proc/lamarck-test.db")
    } else {
        ro.join("x.db")
    };
    let name = ro_db.file_name().unwrap().to_str().unwrap();
    expect_code(&["run", TINY, "--db", ro_db.to_str().unwrap()], 2, name);

    // A database of another scenario is refused and left as it was.
    let db = tiny_db(dir.path(), "tiny.db", "2");
    let before = dump(&db);
    let other = write(
        "other.toml",
        &tiny.replace("name = \"tiny\"", "name = \"other\""),
    );
    expect_code(
        &["run", &other, "--db", db.to_str().unwrap()],
        2,
        "another scenario",
    );
    expect_code(&["resume", "--db", db.to_str().unwrap()], 2, "finished");
    assert!(dump(&db) == before, "refusals altered the database");
    // Running a finished scenario again changes nothing either.
    run_ok(&["run", TINY, "--db", db.to_str().unwrap()]);
    assert!(dump(&db) == before);
}
