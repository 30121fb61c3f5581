//! End-to-end tests of the evolution engine through the `lamarck` binary: what a run stores,
//! determinism across thread counts, resume after SIGKILL, and bad inputs.

use lamarck::evolve::inheritance::mutate_genome;
use lamarck::learn::TrialKind;
use lamarck::scenario::Scenario;
use lamarck::seed::{self, Purpose};
use lamarck::store::Store;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::Duration;

mod common;
use common::{TINY, dump, is_root, lamarck, rt};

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
        let mut darwinian_checked = 0;
        for (run, task) in runs.iter().zip(scenario.tasks()) {
            assert_eq!(run.run.condition, task.condition.name());
            let budget = scenario.trials(&task.condition);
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
                        darwinian_checked += 1;
                    }
                }
                previous = robots;
            }
        }
        assert!(lamarckian_bo_checked >= pop * (gens - 1));
        assert!(darwinian_checked >= 2 * pop * (gens - 1));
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

#[test]
fn sigkill_at_random_points_then_resume_gives_the_uninterrupted_database() {
    let dir = tempfile::tempdir().unwrap();
    let started = std::time::Instant::now();
    let reference = tiny_db(dir.path(), "reference.db", "2");
    // Kill moments are fractions of the uninterrupted run's duration, so they fall inside the
    // run however fast the machine is; later attempts resume, with less work left.
    let run_ms = started.elapsed().as_millis() as u64;
    let db = dir.path().join("killed.db");
    let dbs = db.to_str().unwrap();
    let mut rng = seed::rng(42);
    let mut kills = 0;
    let mut first = true;
    for _ in 0..4 {
        let args: Vec<&str> = if first {
            vec!["run", TINY, "--db", dbs, "--threads", "2"]
        } else {
            vec!["resume", "--db", dbs, "--threads", "2"]
        };
        let mut child = lamarck()
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let wait_ms = run_ms * rand::RngExt::random_range(&mut rng, 10..60u64) / 100;
        std::thread::sleep(Duration::from_millis(wait_ms));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
        first = false;
        if !needs_resume(&db) {
            break;
        }
    }
    assert!(
        kills >= 1,
        "the run was never killed: make the waits shorter"
    );
    if needs_resume(&db) {
        run_ok(&["resume", "--db", dbs, "--threads", "2"]);
    }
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
