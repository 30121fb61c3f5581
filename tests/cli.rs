//! The single-robot and inspection commands through the binary, each checked against what the
//! library or the database says: `evaluate` prints the episode's fitness bit for bit, `learn`
//! prints every trial and the best of them, `lineage` prints the stored ancestry chain, and
//! `run --seed` replaces the master seed every run seed derives from.

use lamarck::body::Body;
use lamarck::episode::{EpisodeSpec, Goal, evaluate_genome};
use lamarck::scenario::Scenario;
use lamarck::terrain::Terrain;
use rand::RngExt;
use sqlx::Row;
use std::path::{Path, PathBuf};

use crate::common;
use common::*;

const BODY: &str = "00300/01330/11111/01010/01010";

fn genome(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = lamarck::seed::rng(seed);
    (0..n).map(|_| rng.random_range(-1.0..=1.0)).collect()
}

fn genome_file(dir: &Path, name: &str, g: &[f64]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string(g).unwrap()).unwrap();
    p
}

/// The one number `evaluate` prints.
fn fitness_of(args: &[&str]) -> f64 {
    let out = stdout_ok(args);
    let line = out.trim();
    line.parse()
        .unwrap_or_else(|e| panic!("lamarck {args:?}: '{line}' is not a number: {e}"))
}

#[test]
fn evaluate_prints_the_episode_fitness_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let g = genome(321, 5);
    let file = genome_file(dir.path(), "g.json", &g);
    let body = Body::parse(BODY).unwrap();
    let spec = |goal, steps| EpisodeSpec {
        steps,
        goal,
        ..EpisodeSpec::default()
    };
    let right = fitness_of(&[
        "evaluate",
        "--body",
        BODY,
        "--genome",
        s(&file),
        "--steps",
        "120",
    ]);
    let want = evaluate_genome(&body, &Terrain::Flat, &spec(Goal::Right, 120), &g).unwrap();
    assert_eq!(right.to_bits(), want.to_bits(), "{right} vs {want}");
    assert_ne!(right, 0.0, "the robot moved");
    // Without the sensor the brain does not know the goal: towards -x the same motion
    // scores exactly minus.
    let left = fitness_of(&[
        "evaluate",
        "--body",
        BODY,
        "--genome",
        s(&file),
        "--steps",
        "120",
        "--goal",
        "left",
    ]);
    assert_eq!(left.to_bits(), (-right).to_bits());
    // The default episode is SPEC's 500 steps.
    let full = fitness_of(&["evaluate", "--body", BODY, "--genome", s(&file)]);
    let want = evaluate_genome(&body, &Terrain::Flat, &spec(Goal::Right, 500), &g).unwrap();
    assert_eq!(full.to_bits(), want.to_bits());
    // A random genome is drawn from --seed: the same seed, the same fitness; rugged ground
    // (also drawn from --seed) is another episode.
    let random = |seed: &str, terrain: &str| {
        fitness_of(&[
            "evaluate",
            "--body",
            BODY,
            "--random-genome",
            "--seed",
            seed,
            "--steps",
            "100",
            "--terrain",
            terrain,
        ])
    };
    assert_eq!(random("3", "flat").to_bits(), random("3", "flat").to_bits());
    assert_ne!(random("3", "flat"), random("4", "flat"));
    assert_ne!(random("3", "flat"), random("3", "rugged"));

    // With the sensor a genome has 331 values: a 321-value file is refused, naming both.
    let t = expect(
        &["evaluate", "--body", BODY, "--genome", s(&file), "--sensor"],
        2,
        &["331"],
    );
    assert!(t.contains("321"), "{t}");
    let g331 = genome_file(dir.path(), "g331.json", &genome(331, 6));
    let sensed = fitness_of(&[
        "evaluate",
        "--body",
        BODY,
        "--genome",
        s(&g331),
        "--sensor",
        "--steps",
        "120",
    ]);
    let mut sensor_spec = spec(Goal::Right, 120);
    sensor_spec.sensor = true;
    let want = evaluate_genome(&body, &Terrain::Flat, &sensor_spec, &genome(331, 6)).unwrap();
    assert_eq!(sensed.to_bits(), want.to_bits());
}

/// A trial line of `learn`: index, kind, fitness as printed.
type TrialLine = (usize, String, String);

/// `learn`'s trial lines, and its best line's (index, fitness as printed).
fn learn_output(out: &str) -> (Vec<TrialLine>, (usize, String)) {
    let mut trials = Vec::new();
    let mut best = None;
    for line in out.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f.as_slice() {
            ["trial", i, kind, fitness] => {
                trials.push((i.parse().unwrap(), kind.to_string(), fitness.to_string()))
            }
            ["best:", "trial", i, "fitness", fitness, ..] => {
                best = Some((i.parse().unwrap(), fitness.to_string()))
            }
            _ => panic!("unexpected line in learn's output: '{line}'\n{out}"),
        }
    }
    (trials, best.expect("a best line"))
}

#[test]
fn learn_prints_every_trial_and_the_best_one() {
    let walker = "00000/00000/03330/01010/01010";
    for (learner, trials, later) in [("bo", 5, "suggested"), ("rl", 4, "episode")] {
        let args = [
            "learn",
            "--body",
            walker,
            "--learner",
            learner,
            "--trials",
            &trials.to_string(),
            "--steps",
            "60",
            "--seed",
            "2",
        ];
        let out = stdout_ok(&args);
        let (lines, best) = learn_output(&out);
        assert_eq!(lines.len(), trials, "{out}");
        for (k, (i, kind, _)) in lines.iter().enumerate() {
            assert_eq!(*i, k, "{out}");
            assert_eq!(kind, if k == 0 { "initial" } else { later }, "{out}");
        }
        // The best line names a trial with the highest printed fitness, and prints it.
        let value = |f: &str| f.parse::<f64>().unwrap();
        let top = lines
            .iter()
            .map(|l| value(&l.2))
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(value(&best.1), top, "{out}");
        assert_eq!(value(&lines[best.0].2), top, "{out}");
        // Deterministic: the same seed prints the same trials.
        assert_eq!(learn_output(&stdout_ok(&args)).0, lines);
    }
    // BO's trial 0 is the random genome of --seed, as `evaluate --random-genome` runs it.
    let out = stdout_ok(&[
        "learn", "--body", walker, "--trials", "2", "--steps", "60", "--seed", "2",
    ]);
    let plain = fitness_of(&[
        "evaluate",
        "--body",
        walker,
        "--random-genome",
        "--steps",
        "60",
        "--seed",
        "2",
    ]);
    assert_eq!(learn_output(&out).0[0].2, format!("{plain:.4}"), "{out}");
}

#[test]
fn learn_json_gives_each_trial_with_its_genome_and_plain_fitness() {
    let walker = "00000/00000/03330/01010/01010";
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "learn",
        "--body",
        walker,
        "--learner",
        "rl",
        "--trials",
        "3",
        "--steps",
        "60",
        "--seed",
        "4",
    ];
    let out = stdout_ok(&[&base[..], &["--json", "--plain"]].concat());
    let trials: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(trials.len(), 3, "{out}");
    let spec = EpisodeSpec {
        steps: 60,
        ..EpisodeSpec::default()
    };
    let body = Body::parse(walker).unwrap();
    for (i, t) in trials.iter().enumerate() {
        assert_eq!(t["index"], i);
        let genome: Vec<f64> = serde_json::from_value(t["genome"].clone()).unwrap();
        assert_eq!(genome.len(), 321);
        // The plain fitness is the start-of-episode actor's own episode, without learning.
        let plain = evaluate_genome(&body, &Terrain::Flat, &spec, &genome).unwrap();
        assert_eq!(t["plain"].as_f64().unwrap(), plain, "{t}");
    }
    // --genome starts the lifetime from a given genome: trial 0 stores it unchanged.
    let start: Vec<f64> = serde_json::from_value(trials[1]["genome"].clone()).unwrap();
    let file = dir.path().join("start.json");
    std::fs::write(&file, serde_json::to_string(&start).unwrap()).unwrap();
    let out = stdout_ok(&[&base[..], &["--json", "--genome", s(&file)]].concat());
    let first: serde_json::Value = serde_json::from_str(out.lines().next().unwrap()).unwrap();
    assert_eq!(first["genome"], trials[1]["genome"]);
    assert!(first.get("plain").is_none(), "only with --plain");
    // A scenario's condition by a number it does not have names the valid ones.
    expect(
        &[
            "learn",
            "--body",
            walker,
            "--scenario",
            "scenarios/quickstart.toml",
            "--condition",
            "7",
        ],
        2,
        &["--condition 7", "0-1", "bo-lamarckian-rugged-c20"],
    );
    // By name, the condition's settings apply: quickstart's 300-step episodes, 16 BO trials.
    let out = stdout_ok(&[
        "learn",
        "--body",
        walker,
        "--scenario",
        "scenarios/quickstart.toml",
        "--condition",
        "bo-darwinian-rugged-c20",
        "--json",
    ]);
    assert_eq!(out.lines().count(), 16, "{out}");
}

#[test]
fn calibrate_prints_best_so_far_and_the_rl_gain_per_body() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("calibrate.jsonl");
    let out = stdout_ok(&[
        "calibrate",
        "--out",
        json.to_str().unwrap(),
        "--bodies",
        "00000/00000/03330/01010/01010",
        "--seeds",
        "2",
        "--trials",
        "12",
        "--steps",
        "40",
        "--threads",
        "2",
    ]);
    assert!(
        out.contains("## BO on 00000/00000/03330/01010/01010"),
        "{out}"
    );
    assert!(
        out.contains("## RL on 00000/00000/03330/01010/01010"),
        "{out}"
    );
    assert!(out.contains("median best after 10 / 25 / 50"), "{out}");
    assert!(out.contains("of 2 seeds positive"), "{out}");
    // Seed 1's BO best of 12 is the best of `lamarck learn --seed 1`'s trials.
    let learn = stdout_ok(&[
        "learn",
        "--body",
        "00000/00000/03330/01010/01010",
        "--trials",
        "12",
        "--steps",
        "40",
        "--seed",
        "1",
    ]);
    let best: f64 = learn_output(&learn).1.1.parse().unwrap();
    let row = out
        .lines()
        .skip_while(|l| !l.starts_with("## BO"))
        .find(|l| l.trim_start().starts_with("1 "))
        .unwrap();
    let cols: Vec<f64> = row.split_whitespace().map(|c| c.parse().unwrap()).collect();
    assert!((cols[4] - best).abs() < 1e-3, "{row} vs {best}");
    // The RL rows and summary, recomputed from the plain fitness of every trial written to
    // --out: the start is trial 0's, the gain the mean of the GAIN_WINDOW trials before the
    // final re-run minus the start, and the summary line their mean and positive count.
    let plains: Vec<Vec<f64>> = std::fs::read_to_string(&json)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["learner"] == "rl")
        .map(|v| {
            v["measured"]["plain"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(plains.len(), 2);
    let w = lamarck::learn::calibrate::GAIN_WINDOW;
    let gains: Vec<f64> = plains
        .iter()
        .map(|p| {
            let n = p.len();
            assert!(n >= w + 2, "{n} trials");
            p[n - 1 - w..n - 1].iter().sum::<f64>() / w as f64 - p[0]
        })
        .collect();
    let rl_rows: Vec<Vec<f64>> = out
        .lines()
        .skip_while(|l| !l.starts_with("## RL"))
        .skip(2)
        .take(2)
        .map(|l| l.split_whitespace().map(|c| c.parse().unwrap()).collect())
        .collect();
    for (i, row) in rl_rows.iter().enumerate() {
        assert_eq!(row[0], (i + 1) as f64);
        assert!((row[1] - plains[i][0]).abs() < 1e-3, "{row:?}");
        assert!((row[2] - gains[i]).abs() < 1e-3, "{row:?} vs {}", gains[i]);
    }
    let mean = (gains[0] + gains[1]) / 2.0;
    let positive = gains.iter().filter(|&&g| g > 0.0).count();
    let summary = out
        .lines()
        .find(|l| l.starts_with("plain-fitness gain"))
        .unwrap();
    assert!(
        summary.contains(&format!("{mean:+.3} ± ")),
        "{summary} vs {mean}"
    );
    assert!(
        summary.contains(&format!("{positive} of 2 seeds positive")),
        "{summary}"
    );
    expect(
        &["calibrate", "--learners", "ga"],
        2,
        &["ga is not bo or rl"],
    );
    // Each of its seeds draws its own profile and genome, so a single --seed, which it once
    // accepted and ignored, is refused and points to --seeds.
    expect(
        &["calibrate", "--terrain", "rugged", "--seed", "3"],
        2,
        &["unexpected argument '--seed'", "--seeds"],
    );
    // Refused before any lifetime runs: a learner twice, a learning rate no learner has, a
    // bad body (named by calibrate's own flag), one DDPG episode.
    expect(
        &["calibrate", "--learners", "bo,bo"],
        2,
        &["--learners: bo is given twice"],
    );
    expect(
        &["calibrate", "--learners", "bo", "--lr", "0.1"],
        2,
        &["--lr is DDPG's learning rate", "no rl"],
    );
    let bad_body = expect(
        &["calibrate", "--bodies", "abc"],
        2,
        &["--bodies: body `abc`"],
    );
    assert!(!bad_body.contains("--body:"), "{bad_body}");
    expect(
        &["calibrate", "--learners", "rl", "--trials", "1"],
        2,
        &["--trials is 1, must be at least 2 (learning episodes plus the final re-run)"],
    );
}

/// A slip in an output flag (`--out run.db`) must never replace a run, and a size no machine
/// has is refused with its bound instead of a panic or an allocation abort.
#[test]
fn output_flags_never_write_over_a_database_and_sizes_are_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let db = d.join("micro.db");
    let micro = common::micro(d);
    run_ok(&["run", s(&micro), "--db", s(&db), "--task-index", "0"]);
    let before = std::fs::read(&db).unwrap();
    let lock = d.join("micro.db.lock");
    std::fs::write(d.join("micro.db-wal"), b"").unwrap();
    let wal = d.join("micro.db-wal");
    for target in [&db, &lock, &wal] {
        let t = s(target);
        for (args, flag) in [
            (vec!["export", "--db", s(&db), "--out", t], "--out"),
            (vec!["compare", "--db", s(&db), "--runs", t], "--runs"),
            (
                vec![
                    "calibrate",
                    "--seeds",
                    "1",
                    "--trials",
                    "2",
                    "--steps",
                    "10",
                    "--out",
                    t,
                ],
                "--out",
            ),
        ] {
            expect(&args, 2, &[&format!("{flag} {t}: is an SQLite database")]);
        }
    }
    assert_eq!(
        std::fs::read(&db).unwrap(),
        before,
        "a refused output changed the database"
    );
    // Not a database: written as asked.
    let csv = d.join("export.csv");
    run_ok(&["export", "--db", s(&db), "--out", s(&csv)]);
    assert!(
        std::fs::read_to_string(&csv)
            .unwrap()
            .starts_with("run_id,")
    );
    // An output folder that is a file.
    for args in [
        vec!["report", "--db", s(&db), "--out", s(&csv)],
        vec!["fixed-robots", "--db", s(&db), "--out", s(&csv)],
    ] {
        expect(&args, 2, &["the output folder", "export.csv is a file"]);
    }
    // Sizes: threads beyond the pool's bound, a smoothing window beyond any run.
    let huge = u64::MAX.to_string();
    let fresh = d.join("fresh.db");
    expect(
        &["run", s(&micro), "--db", s(&fresh), "--threads", &huge],
        2,
        &[&format!("--threads {huge} is more than 4096")],
    );
    assert!(
        !fresh.exists(),
        "a refused --threads created {}",
        fresh.display()
    );
    for flag in ["--window-rugged", "--window-bidirectional"] {
        for w in ["0", huge.as_str()] {
            expect(
                &["report", "--db", s(&db), "--out", s(&d.join("r")), flag, w],
                2,
                &[&format!("{flag} is {w}, must be 1 to 16383")],
            );
        }
    }
    // Refused before any work: an empty file to resume (it must stay empty), a database
    // listed twice, a benchmark name after a slow group, a robot id below every run's.
    let empty = d.join("empty.db");
    std::fs::write(&empty, b"").unwrap();
    expect(
        &["resume", "--db", s(&empty)],
        2,
        &["is empty (0 bytes)", "lamarck run"],
    );
    assert_eq!(std::fs::metadata(&empty).unwrap().len(), 0);
    assert!(!d.join("empty.db-wal").exists());
    let dotted = format!("{}/./micro.db", d.display());
    expect(&["status", "--db", s(&db), &dotted], 2, &["is given twice"]);
    let bench = expect(
        &["bench", "--only", "world,bogus"],
        2,
        &["bogus", "generation"],
    );
    assert!(!bench.contains("measuring"), "{bench}");
    expect(
        &[
            "replay",
            "--db",
            s(&db),
            "--robot",
            "1",
            "--out",
            s(&d.join("r.gif")),
        ],
        2,
        &["no robot with id 1", "a robot id is (run << 28)"],
    );
    expect(
        &[
            "evaluate",
            "--body",
            "00300/01330/11111/01010/01010",
            "--steps",
            "1000001",
        ],
        2,
        &["--steps is 1000001, must be 1 to 1000000"],
    );
}

#[test]
fn lineage_prints_the_stored_ancestry_chain() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("tiny.db");
    // Task 0 of tiny: bo-lamarckian-rugged-c10, run 1, 3 generations.
    run_ok(&["run", TINY, "--db", s(&db), "--task-index", "0"]);
    let robot = lamarck::ids::robot_id(1, 2, 1);
    let out = stdout_ok(&["lineage", "--db", s(&db), "--robot", &robot.to_string()]);
    let mut lines = out.lines();
    let header: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
    assert_eq!(
        header,
        [
            "robot",
            "run",
            "gen",
            "slot",
            "body",
            "fitness",
            "before",
            "inherited",
            "(improved)"
        ]
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split_whitespace().map(str::to_string).collect())
        .collect();
    // The chain from the database itself: each robot's parent, its inherited trials and how
    // many of them beat the parent's trial they copy.
    let chain: Vec<Vec<String>> = rt().block_on(async {
        let pool = read_only_pool(&db).await;
        let mut chain = Vec::new();
        let mut id = Some(robot);
        while let Some(r) = id {
            let row = sqlx::query(
                "SELECT r.run_id, r.generation, r.slot, r.body, r.fitness, r.before_fitness, \
                 r.parent_id, \
                 (SELECT count(*) FROM trials t WHERE t.robot_id = r.id AND t.kind = 'inherited'), \
                 (SELECT count(*) FROM trials t JOIN trials p ON p.id = t.source_trial_id \
                  WHERE t.robot_id = r.id AND t.fitness > p.fitness) \
                 FROM robots r WHERE r.id = ?",
            )
            .bind(r)
            .fetch_one(&pool)
            .await
            .unwrap();
            chain.push(vec![
                r.to_string(),
                row.get::<i64, _>(0).to_string(),
                row.get::<i64, _>(1).to_string(),
                row.get::<i64, _>(2).to_string(),
                row.get::<String, _>(3),
                format!("{:.3}", row.get::<f64, _>(4)),
                format!("{:.3}", row.get::<f64, _>(5)),
                row.get::<i64, _>(7).to_string(),
                format!("({})", row.get::<i64, _>(8)),
            ]);
            id = row.get(6);
        }
        pool.close().await;
        chain
    });
    assert_eq!(chain.len(), 3, "generations 2, 1, 0");
    assert_eq!(rows, chain, "{out}");
    // An id no robot has is a usage error (exit 2) naming it.
    let out = run(&["lineage", "--db", s(&db), "--robot", "5"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(text(&out).contains("robot 5"), "{}", text(&out));
    // A slot beyond tiny's 4 robots of a finished generation is just a wrong id ...
    let beyond = lamarck::ids::robot_id(1, 2, 7).to_string();
    let t = expect(
        &["lineage", "--db", s(&db), "--robot", &beyond],
        2,
        &["does not exist"],
    );
    assert!(!t.contains("--check"), "{t}");
    // ... but a robot of a finished generation that has no row was stored and lost: the
    // message says how to scan the file for the damage.
    sql_without_foreign_keys(&db, &[&format!("DELETE FROM robots WHERE id = {robot}")]);
    expect(
        &["lineage", "--db", s(&db), "--robot", &robot.to_string()],
        2,
        &["generation 2, which has finished", "--check"],
    );
}

fn run_seeds(db: &Path) -> Vec<(String, i64, u64)> {
    rt().block_on(async {
        let pool = read_only_pool(db).await;
        let rows = sqlx::query("SELECT condition, repetition, seed FROM runs ORDER BY id")
            .fetch_all(&pool)
            .await
            .unwrap();
        pool.close().await;
        rows.iter()
            .map(|r| (r.get(0), r.get(1), r.get::<i64, _>(2) as u64))
            .collect()
    })
}

#[test]
fn run_seed_replaces_the_master_seed_of_every_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = micro(d);
    let scenario = Scenario::load(&sc).unwrap();
    let (plain, seeded, again) = (d.join("plain.db"), d.join("seeded.db"), d.join("again.db"));
    run_ok(&["run", s(&sc), "--db", s(&plain), "--threads", "2"]);
    run_ok(&[
        "run",
        s(&sc),
        "--db",
        s(&seeded),
        "--seed",
        "99",
        "--threads",
        "2",
    ]);
    run_ok(&[
        "run",
        s(&sc),
        "--db",
        s(&again),
        "--seed",
        "99",
        "--threads",
        "1",
    ]);

    let with_seed = |master: u64| -> Vec<(String, i64, u64)> {
        let mut sc = scenario.clone();
        sc.seed = master;
        sc.tasks()
            .iter()
            .map(|t| (t.condition.name(), t.repetition as i64, t.seed))
            .collect()
    };
    assert_eq!(run_seeds(&plain), with_seed(scenario.seed));
    assert_eq!(run_seeds(&seeded), with_seed(99));
    assert_ne!(scenario.seed, 99);
    // Another master seed is another experiment; the same one is the same database.
    assert!(dump(&seeded) != dump(&plain));
    assert!(dump(&seeded) == dump(&again));
}

/// `lamarck tasks ... | head`: the reader going away is success, not a failure or a panic.
#[test]
fn a_closed_pipe_is_success() {
    use std::io::Read;
    use std::process::{Command, Stdio};
    // The paper's six files four times over: about 140 KB, more than a pipe buffers, so the
    // writer is still writing when the reader has gone.
    let files: Vec<String> = (0..4)
        .flat_map(|_| std::fs::read_dir("scenarios/paper").unwrap())
        .map(|e| e.unwrap().path().display().to_string())
        .collect();
    let mut child = Command::new(env!("CARGO_BIN_EXE_lamarck"))
        .arg("tasks")
        .args(&files)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut first = [0u8; 100];
    stdout.read_exact(&mut first).unwrap();
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
