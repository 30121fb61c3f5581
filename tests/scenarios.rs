//! The scenario files and what the README promises about seeds: every file in `scenarios/`
//! validates, `scenarios/paper/` is the paper's 24 conditions × 20 repetitions at SPEC's
//! defaults, `lamarck tasks` lists exactly the scenario's tasks, all runs of one repetition in
//! one environment family meet the same terrains, and adding a condition changes no other
//! run's seed or results.

use lamarck::scenario::Scenario;
use sqlx::Row;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use crate::common;
use common::*;

fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

/// Every `.toml` file under `dir`, sorted.
fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(toml_files(&p));
        } else if p.extension().is_some_and(|x| x == "toml") {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// The README's scenario example is a valid scenario, and the values it shows for each section
/// are the defaults (its text says "every default of the study is a field with that default"),
/// so a default changed in code without the README, or a field renamed, fails here.
#[test]
fn the_readme_scenario_example_parses_and_shows_the_defaults() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let section = &readme[readme.find("## Scenarios").expect("a Scenarios section")..];
    let start = section.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let block = &section[start..start + section[start..].find("```").unwrap()];
    let s = Scenario::parse(block, "README.md").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.evolution, Default::default());
    assert_eq!(s.episode, Default::default());
    assert_eq!(s.bo, Default::default());
    assert_eq!(s.ddpg, Default::default());
    assert_eq!(s.conditions.len(), 1);
}

#[test]
fn every_scenario_file_validates_through_the_library_and_lamarck_check() {
    let files = toml_files(&scenarios_dir());
    // quickstart, paper (6), replication (6), replication-bo20 (6), replication-rl50 (1).
    assert!(files.len() >= 20, "{files:?}");
    for f in &files {
        if let Err(e) = Scenario::load(f) {
            panic!("{}: {e}", f.display());
        }
    }
    let mut args = vec!["check"];
    args.extend(files.iter().map(|p| s(p)));
    let out = stdout_ok(&args);
    for f in &files {
        assert!(
            out.lines()
                .any(|l| l.starts_with(&format!("{}: ok (", f.display()))),
            "{}: {out}",
            f.display()
        );
    }
}

#[test]
fn the_paper_directory_holds_24_conditions_and_480_tasks_at_spec_scale() {
    let files = toml_files(&scenarios_dir().join("paper"));
    assert_eq!(files.len(), 6, "{files:?}");
    let mut names = BTreeSet::new();
    let mut tasks = 0;
    let defaults = Scenario::parse(
        "name = \"defaults\"\n[[condition]]\nlearner = \"bo\"\ninheritance = \"darwinian\"\nenvironment = \"bidirectional\"\n",
        "defaults",
    )
    .unwrap();
    for f in &files {
        let sc = Scenario::load(f).unwrap();
        assert_eq!(sc.repetitions, 20, "{}", f.display());
        assert_eq!(sc.evolution, defaults.evolution, "{}", f.display());
        assert_eq!(sc.episode, defaults.episode, "{}", f.display());
        assert_eq!(sc.bo, defaults.bo, "{}", f.display());
        assert_eq!(sc.ddpg, defaults.ddpg, "{}", f.display());
        assert_eq!(sc.conditions.len(), 4, "{}", f.display());
        // One environment per file.
        let envs: BTreeSet<String> = sc.conditions.iter().map(|c| c.environment_name()).collect();
        assert_eq!(envs.len(), 1, "{}: {envs:?}", f.display());
        for c in &sc.conditions {
            assert!(names.insert(c.name()), "{} twice", c.name());
        }
        tasks += sc.tasks().len();
    }
    let mut want = BTreeSet::new();
    for learner in ["bo", "rl"] {
        for inheritance in ["darwinian", "lamarckian"] {
            for env in [
                "rugged-c0",
                "rugged-c10",
                "rugged-c20",
                "rugged-c40",
                "bidirectional",
                "bidirectional-sensor",
            ] {
                want.insert(format!("{learner}-{inheritance}-{env}"));
            }
        }
    }
    assert_eq!(names, want);
    assert_eq!(tasks, 480);
}

#[test]
fn lamarck_tasks_lists_every_task_with_its_seed_and_the_array_size() {
    let files = toml_files(&scenarios_dir().join("paper"));
    let mut args = vec!["tasks"];
    args.extend(files.iter().map(|p| s(p)));
    let out = stdout_ok(&args);
    let mut lines = out.lines();
    for f in &files {
        let sc = Scenario::load(f).unwrap();
        assert_eq!(
            lines.next(),
            Some(format!("# {} ({})", f.display(), sc.name).as_str())
        );
        for t in sc.tasks() {
            let line = lines.next().unwrap();
            let fields: Vec<&str> = line.split_whitespace().collect();
            assert_eq!(
                fields,
                [
                    t.index.to_string().as_str(),
                    &t.condition.name(),
                    "repetition",
                    &t.repetition.to_string(),
                    "seed",
                    &t.seed.to_string()
                ],
                "{line}"
            );
        }
        let n = sc.tasks().len();
        assert_eq!(
            lines.next(),
            Some(
                format!(
                    "# array size {n}: sbatch --array=0-{} (one task per run)",
                    n - 1
                )
                .as_str()
            )
        );
    }
    assert_eq!(lines.next(), Some("# 480 tasks in all"));
    assert_eq!(lines.next(), None);
}

/// A scenario of micro runs (population 2, 3 generations of 20-step episodes) with the given
/// condition tables and 2 repetitions.
fn micro(dir: &Path, name: &str, conditions: &[&str]) -> PathBuf {
    let mut text = String::from(
        "name = \"seeds\"\nseed = 11\nrepetitions = 2\n\
         [evolution]\npopulation = 2\ngenerations = 3\n\
         [episode]\nsteps = 20\n[bo]\ntrials = 3\ncandidates = 50\n[ddpg]\nepisodes = 2\n",
    );
    for c in conditions {
        text.push_str("[[condition]]\n");
        text.push_str(c);
        text.push('\n');
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const BO_LAM_C10: &str =
    "learner = \"bo\"\ninheritance = \"lamarckian\"\nenvironment = \"rugged\"\nchange = 0.1";
const RL_DAR_C10: &str =
    "learner = \"rl\"\ninheritance = \"darwinian\"\nenvironment = \"rugged\"\nchange = 0.1";
const BO_DAR_C20: &str =
    "learner = \"bo\"\ninheritance = \"darwinian\"\nenvironment = \"rugged\"\nchange = 0.2";
const BO_LAM_BI: &str =
    "learner = \"bo\"\ninheritance = \"lamarckian\"\nenvironment = \"bidirectional\"";

/// Everything a run stored, keyed by (condition, repetition), without row ids (which depend
/// on the task index): its seed, each generation's environment, every robot and trial.
type Content = BTreeMap<(String, i64), Vec<String>>;

fn content(db: &Path) -> Content {
    rt().block_on(async {
        let pool = read_only_pool(db).await;
        let mut out = Content::new();
        let runs = sqlx::query("SELECT id, condition, repetition, seed FROM runs")
            .fetch_all(&pool)
            .await
            .unwrap();
        for run in runs {
            let id: i64 = run.get(0);
            let mut rows = vec![format!("seed {}", run.get::<i64, _>(3))];
            for g in sqlx::query(
                "SELECT generation, environment_json, goal, mean_fitness FROM generations \
                 WHERE run_id = ? ORDER BY generation",
            )
            .bind(id)
            .fetch_all(&pool)
            .await
            .unwrap()
            {
                rows.push(format!(
                    "generation {} {} {} {:?}",
                    g.get::<i64, _>(0),
                    g.get::<String, _>(1),
                    g.get::<String, _>(2),
                    g.get::<Option<f64>, _>(3).map(f64::to_bits)
                ));
            }
            // Parents and sources as (generation, slot[, index]): the low bits of the ids.
            for r in sqlx::query(
                "SELECT generation, slot, parent_id & 16383, (parent_id >> 14) & 16383, body, \
                 hex(genome), fitness, before_fitness, seed FROM robots WHERE run_id = ? \
                 ORDER BY generation, slot",
            )
            .bind(id)
            .fetch_all(&pool)
            .await
            .unwrap()
            {
                rows.push(format!(
                    "robot g{} s{} parent {:?}/{:?} {} {:?} {} {:?} {}",
                    r.get::<i64, _>(0),
                    r.get::<i64, _>(1),
                    r.get::<Option<i64>, _>(3),
                    r.get::<Option<i64>, _>(2),
                    r.get::<String, _>(4),
                    r.get::<Option<String>, _>(5),
                    r.get::<f64, _>(6).to_bits(),
                    r.get::<Option<f64>, _>(7).map(f64::to_bits),
                    r.get::<i64, _>(8)
                ));
            }
            for t in sqlx::query(
                "SELECT r.generation, r.slot, t.idx, t.kind, t.source_trial_id & 16383, \
                 (t.source_trial_id >> 14) & 16383, hex(t.genome), t.fitness \
                 FROM trials t JOIN robots r ON r.id = t.robot_id WHERE r.run_id = ? \
                 ORDER BY r.generation, r.slot, t.idx",
            )
            .bind(id)
            .fetch_all(&pool)
            .await
            .unwrap()
            {
                rows.push(format!(
                    "trial g{} s{} #{} {} source {:?}#{:?} {} {}",
                    t.get::<i64, _>(0),
                    t.get::<i64, _>(1),
                    t.get::<i64, _>(2),
                    t.get::<String, _>(3),
                    t.get::<Option<i64>, _>(5),
                    t.get::<Option<i64>, _>(4),
                    t.get::<String, _>(6),
                    t.get::<f64, _>(7).to_bits()
                ));
            }
            out.insert((run.get(1), run.get(2)), rows);
        }
        pool.close().await;
        out
    })
}

/// The environment lines of a run's content.
fn terrains(rows: &[String]) -> Vec<&String> {
    rows.iter()
        .filter(|r| r.starts_with("generation "))
        .collect()
}

#[test]
fn runs_share_terrains_by_family_and_keep_their_results_when_a_condition_is_added() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let three = micro(d, "three.toml", &[RL_DAR_C10, BO_DAR_C20, BO_LAM_BI]);
    // The same scenario with a condition added in front: every other task's index shifts.
    let four = micro(
        d,
        "four.toml",
        &[BO_LAM_C10, RL_DAR_C10, BO_DAR_C20, BO_LAM_BI],
    );
    let (db3, db4) = (d.join("three.db"), d.join("four.db"));
    run_ok(&["run", s(&three), "--db", s(&db3), "--threads", "2"]);
    run_ok(&["run", s(&four), "--db", s(&db4), "--threads", "2"]);
    let (c3, c4) = (content(&db3), content(&db4));
    assert_eq!((c3.len(), c4.len()), (6, 8));

    // Adding a condition leaves every other run's seed, terrains, robots and trials as they
    // were, although the runs moved to other task indices (and so other row ids).
    for (key, rows) in &c3 {
        assert!(
            c4[key] == *rows,
            "{key:?} changed when a condition was added"
        );
    }

    // One repetition, one family: the same terrain every generation (rugged c = 0.1 under BO
    // and under RL; the flat family is flat for all). Another repetition or another change
    // rate is another sequence.
    let run = |c: &str, r: i64| terrains(&c4[&(c.to_string(), r)]);
    for r in 0..2 {
        let c10 = run("bo-lamarckian-rugged-c10", r);
        assert_eq!(c10.len(), 3);
        assert!(c10[0].contains("\"rugged\""), "{}", c10[0]);
        assert_eq!(
            c10.iter().map(|l| env_of(l)).collect::<Vec<_>>(),
            run("rl-darwinian-rugged-c10", r)
                .iter()
                .map(|l| env_of(l))
                .collect::<Vec<_>>()
        );
        assert_ne!(env_of(c10[0]), env_of(run("bo-darwinian-rugged-c20", r)[0]));
        assert!(
            c10.windows(2).any(|w| env_of(w[0]) != env_of(w[1])),
            "c = 0.1 changes the terrain between generations"
        );
    }
    assert_ne!(
        env_of(run("bo-lamarckian-rugged-c10", 0)[0]),
        env_of(run("bo-lamarckian-rugged-c10", 1)[0])
    );
}

/// The environment JSON of a "generation G ENV GOAL MEAN" line.
fn env_of(line: &str) -> &str {
    line.split_whitespace().nth(2).unwrap()
}
