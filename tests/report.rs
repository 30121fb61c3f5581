//! `lamarck report` on a fixture written through the Store API: two databases (as from two
//! job-array tasks), runs grouped by condition across them, percentiles and smoothing checked
//! against values worked out by hand.
//!
//! The fixture: every run's mean fitness at generation g is `base + 0.5·g`, so across runs
//! every percentile is the percentile of the bases plus `0.5·g`, and smoothing a straight line
//! leaves its interior unchanged. Before-learning means are `mean − 1`.

use lamarck::episode::Goal;
use lamarck::report::{CSV_HEADER, SeriesKind};
use lamarck::report::{ReportConfig, report};
use lamarck::scenario::{Condition, EnvironmentKind, Inheritance, LearnerKind};
use lamarck::store::{GenerationRow, GenerationStats, NewRun, Store};
use std::path::Path;

use crate::common;
use common::{rt, run, s, stdout_ok};

fn cond(learner: LearnerKind, inheritance: Inheritance, environment: EnvironmentKind) -> Condition {
    let change = if environment == EnvironmentKind::Rugged {
        0.1
    } else {
        0.0
    };
    Condition::new(learner, inheritance, environment, change)
}

/// One run of `finished + running` planned generations: `finished` with mean `base + 0.5·g`,
/// then (if `running`) one more generation without statistics.
async fn add_run(
    store: &Store,
    id: i64,
    c: &Condition,
    repetition: u32,
    base: f64,
    finished: u32,
    running: bool,
) {
    let run = NewRun {
        scenario_name: "fixture".into(),
        scenario_hash: "feedfacefeedface".into(),
        scenario_text: String::new(),
        condition: c.name(),
        condition_json: serde_json::to_string(c).unwrap(),
        repetition,
        seed: id as u64,
        generations: finished + u32::from(running),
    };
    store.create_run_with_id(Some(id), &run).await.unwrap();
    for g in 0..finished + u32::from(running) {
        let mean = base + 0.5 * g as f64;
        store
            .insert_generation(&GenerationRow {
                run_id: id,
                generation: g,
                environment_json: r#"{"kind":"flat"}"#.into(),
                goal: Goal::Right,
                sensor: false,
                stats: (g < finished).then_some(GenerationStats {
                    mean,
                    best: mean + 1.0,
                    mean_before: Some(mean - 1.0),
                }),
            })
            .await
            .unwrap();
    }
}

fn fixture(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    use EnvironmentKind::*;
    use Inheritance::*;
    use LearnerKind::*;
    let (a, b) = (dir.join("task-a.db"), dir.join("task-b.db"));
    rt().block_on(async {
        let sa = Store::open(&a).await.unwrap();
        let bo_lam = cond(Bo, Lamarckian, Rugged);
        let bo_dar = cond(Bo, Darwinian, Rugged);
        let rl_lam = cond(Rl, Lamarckian, Bidirectional);
        // bo-lamarckian-rugged-c10: bases 1, 2, 4 (median 2, q25 1.5, q75 3).
        add_run(&sa, 1, &bo_lam, 0, 1.0, 5, false).await;
        add_run(&sa, 2, &bo_lam, 1, 4.0, 5, false).await;
        add_run(&sa, 3, &bo_lam, 2, 2.0, 5, false).await;
        add_run(&sa, 4, &bo_dar, 0, 0.0, 5, false).await;
        add_run(&sa, 5, &bo_dar, 1, 1.0, 5, false).await;
        sa.close().await;
        let sb = Store::open(&b).await.unwrap();
        add_run(&sb, 6, &bo_dar, 2, 5.0, 5, false).await;
        // rl-lamarckian-bidirectional: bases 1, 2, 3, 10 (median 2.5, q25 1.75, q75 4.75);
        // the run with base 10 has finished only 3 generations (its 4th is running).
        add_run(&sb, 7, &rl_lam, 0, 3.0, 4, false).await;
        add_run(&sb, 8, &rl_lam, 1, 10.0, 3, true).await;
        add_run(&sb, 9, &rl_lam, 2, 1.0, 4, false).await;
        add_run(&sb, 10, &rl_lam, 3, 2.0, 4, false).await;
        sb.close().await;
    });
    (a, b)
}

/// The CSV as rows of named fields.
fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn num(row: &std::collections::HashMap<String, String>, k: &str) -> f64 {
    row[k].parse().unwrap()
}

#[test]
fn report_writes_every_figure_and_the_hand_computed_percentiles() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = fixture(dir.path());
    let out = dir.path().join("figures");
    let summary = rt()
        .block_on(report(&ReportConfig::new(vec![a, b], out.clone())))
        .unwrap();

    // Runs grouped across both databases: 3 + 3 + 4.
    assert_eq!(summary.runs, 10);
    let count = |cond: &str| {
        summary
            .series
            .iter()
            .filter(|s| s.condition == cond)
            .count()
    };
    assert_eq!(
        count("bo-lamarckian-rugged-c10"),
        2,
        "fitness and before-learning"
    );
    assert_eq!(
        count("bo-darwinian-rugged-c10"),
        1,
        "Darwinian: fitness only"
    );
    assert_eq!(count("rl-lamarckian-bidirectional"), 2);
    let dar = summary
        .series
        .iter()
        .find(|s| s.condition == "bo-darwinian-rugged-c10")
        .unwrap();
    assert_eq!(dar.runs, 3, "two runs in one database, one in the other");
    assert_eq!(dar.points.len(), 5);
    assert_eq!(dar.window, 4);

    for f in [
        "fitness-rugged-c10",
        "before-learning-rugged-c10",
        "fitness-bidirectional",
        "before-learning-bidirectional",
    ] {
        let svg = std::fs::read_to_string(out.join(format!("{f}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("Generation"),
            "{f}.svg"
        );
        let png = std::fs::read(out.join(format!("{f}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{f}.png");
    }
    let legend = std::fs::read_to_string(out.join("fitness-rugged-c10.svg")).unwrap();
    assert!(legend.contains("BO-Lamarckian (3 runs)") && legend.contains("BO-Darwinian (3 runs)"));
    assert!(
        !out.join("before-learning-bidirectional-both.svg").exists(),
        "the combined figure needs both bidirectional settings"
    );

    let rows = csv_rows(&out.join("report.csv"));
    let header = std::fs::read_to_string(out.join("report.csv")).unwrap();
    assert_eq!(header.lines().next().unwrap(), CSV_HEADER);
    // 5 + 5 generations (bo-lamarckian, two series) + 5 (bo-darwinian) + 4 + 4 (rl).
    assert_eq!(rows.len(), 23);
    let row = |cond: &str, series: &str, g: u32| {
        rows.iter()
            .find(|r| {
                r["condition"] == cond && r["series"] == series && r["generation"] == g.to_string()
            })
            .unwrap_or_else(|| panic!("no row {cond} {series} {g}"))
            .clone()
    };
    // Three runs, bases 1, 2, 4.
    let r = row("bo-lamarckian-rugged-c10", "fitness", 0);
    assert_eq!(
        (num(&r, "median"), num(&r, "q25"), num(&r, "q75")),
        (2.0, 1.5, 3.0)
    );
    assert_eq!(num(&r, "runs"), 3.0);
    let r = row("bo-lamarckian-rugged-c10", "before_learning", 2);
    assert_eq!(
        (num(&r, "median"), num(&r, "q25"), num(&r, "q75")),
        (2.0, 1.5, 3.0)
    );
    // Smoothing with window 4: the interior of a line is unchanged; generation 0 keeps
    // offsets 0, 1, 2 with weights 1, 1, ½: (2 + 2.5 + 0.5·3) / 2.5 = 2.4.
    let r = row("bo-lamarckian-rugged-c10", "fitness", 2);
    assert_eq!((num(&r, "median"), num(&r, "median_smoothed")), (3.0, 3.0));
    let r = row("bo-lamarckian-rugged-c10", "fitness", 0);
    assert_eq!(num(&r, "median_smoothed"), 2.4);
    assert_eq!(num(&r, "window"), 4.0);
    // Four runs, bases 1, 2, 3, 10, at generation 1 (+0.5): IQR 1.75 + 0.5 to 4.75 + 0.5.
    let r = row("rl-lamarckian-bidirectional", "fitness", 1);
    assert_eq!(
        (num(&r, "median"), num(&r, "q25"), num(&r, "q75")),
        (3.0, 2.25, 5.25)
    );
    assert_eq!(num(&r, "runs"), 4.0);
    // Generation 3: the base-10 run is still running there, so three runs: 1, 2, 3 (+1.5).
    let r = row("rl-lamarckian-bidirectional", "fitness", 3);
    assert_eq!(
        (num(&r, "median"), num(&r, "q25"), num(&r, "q75")),
        (3.5, 3.0, 4.0)
    );
    assert_eq!(num(&r, "runs"), 3.0);
    // Window 2 at generation 1: weights ½, 1, ½ on generations 0, 1, 2 (medians 2.5, 3, 3.5).
    assert_eq!(num(&r, "window"), 2.0);
    let r = row("rl-lamarckian-bidirectional", "fitness", 1);
    assert_eq!(num(&r, "median_smoothed"), 3.0);
    let before = summary
        .series
        .iter()
        .find(|s| {
            s.kind == SeriesKind::BeforeLearning && s.condition == "rl-lamarckian-bidirectional"
        })
        .unwrap();
    assert_eq!(before.points[0].raw.median, 1.5);
}

#[test]
fn the_same_run_in_two_databases_is_refused_with_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let (a, _) = fixture(dir.path());
    let figures = dir.path().join("figures");
    let out = run(&["report", "--db", s(&a), s(&a), "--out", s(&figures)]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("is in both") && err.contains("task-a.db"),
        "{err}"
    );
    assert!(!dir.path().join("figures").exists());
}

#[test]
fn compare_pairs_conditions_across_databases_with_hand_computed_u() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = fixture(dir.path());
    let text = stdout_ok(&["compare", "--csv", "--db", s(&a), s(&b)]);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], lamarck::report::compare::CSV_HEADER);
    // One pair: the two rugged conditions. rl-lamarckian-bidirectional has nobody to meet.
    assert_eq!(lines.len(), 2, "{text}");
    let f: Vec<&str> = lines[1].split(',').collect();
    // Last 3 of 5 generations average base + 1.5: Darwinian 1.5, 2.5, 6.5 (bases 0, 1, 5),
    // Lamarckian 2.5, 3.5, 5.5 (bases 1, 4, 2). Darwinian wins 3 pairs (6.5) and ties one
    // (2.5 = 2.5): U = 3.5 of 9.
    assert_eq!(f[1], "bo-darwinian-rugged-c10");
    assert_eq!(f[3], "bo-lamarckian-rugged-c10");
    assert_eq!((f[2], f[4]), ("2.5", "3.5"), "medians");
    assert_eq!((f[5], f[6]), ("3", "3"), "runs, from both databases");
    assert_eq!(f[7].parse::<f64>().unwrap(), 3.5);
    assert!((f[8].parse::<f64>().unwrap() - 3.5 / 9.0).abs() < 1e-12);

    // --before compares the before-learning means instead (mean - 1 in the fixture): the
    // medians move down by 1, the ranks and so U stay.
    let text = stdout_ok(&["compare", "--csv", "--before", "--db", s(&a), s(&b)]);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    let f: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(
        (f[1], f[3]),
        ("bo-darwinian-rugged-c10", "bo-lamarckian-rugged-c10")
    );
    assert_eq!((f[2], f[4]), ("1.5", "2.5"), "before-learning medians");
    assert_eq!((f[5], f[6]), ("3", "3"));
    assert_eq!(f[7].parse::<f64>().unwrap(), 3.5);
    // The table form names the conditions and the same medians.
    let table = stdout_ok(&["compare", "--before", "--db", s(&a), s(&b)]);
    let row: Vec<&str> = table
        .lines()
        .find(|l| l.contains("bo-darwinian-rugged-c10") && l.contains("bo-lamarckian-rugged-c10"))
        .unwrap_or_else(|| panic!("no row of the pair: {table}"))
        .split_whitespace()
        .collect();
    let at = |name: &str| row.iter().position(|c| *c == name).unwrap();
    // Each condition's median follows its name.
    assert_eq!(row[at("bo-darwinian-rugged-c10") + 1], "1.500", "{row:?}");
    assert_eq!(row[at("bo-lamarckian-rugged-c10") + 1], "2.500", "{row:?}");

    // Asking for more generations than the runs have says so; 0 is refused.
    let out = run(&["compare", "--last", "9", "--db", s(&a)]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("more than the 5 generations"), "{err}");
    let out = run(&["compare", "--last", "0", "--db", s(&a)]);
    assert_eq!(out.status.code(), Some(2));
    // A database given twice would count its runs twice: refused, as by the report.
    let out = run(&["compare", "--db", s(&a), s(&a)]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("is in both"), "{err}");
}

/// The fixture study of `lamarck compare --runs`: its runs CSV is committed, and a fresh run
/// must still write it, byte for byte; `lamarck recompute` on the committed file gives
/// compare's comparisons exactly, and the declared-tests file built on it recomputes.
#[test]
fn compare_runs_csv_is_what_recompute_turns_back_into_compares_tests() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("recompute.db");
    let scenario = fixtures.join("recompute.toml");
    stdout_ok(&["run", s(&scenario), "--db", s(&db), "--threads", "1"]);
    // Fitness, fitness per goal, then the two before-learning measures: recompute's order.
    let calls: [&[&str]; 4] = [
        &[],
        &["--by-goal"],
        &["--measure", "before"],
        &["--measure", "before-trial0"],
    ];
    let (mut runs, mut compared) = (String::new(), String::new());
    for (i, extra) in calls.iter().enumerate() {
        let file = dir.path().join(format!("runs-{i}.csv"));
        let mut args = vec![
            "compare",
            "--db",
            s(&db),
            "--last",
            "2",
            "--csv",
            "--runs",
            s(&file),
        ];
        args.extend_from_slice(extra);
        let out = stdout_ok(&args);
        let written = std::fs::read_to_string(&file).unwrap();
        let skip = usize::from(i > 0);
        for l in written.lines().skip(skip) {
            runs.push_str(l);
            runs.push('\n');
        }
        for l in out.lines().skip(skip) {
            compared.push_str(l);
            compared.push('\n');
        }
    }
    let committed = fixtures.join("recompute-runs.csv");
    assert_eq!(
        runs,
        std::fs::read_to_string(&committed).unwrap(),
        "the committed runs CSV is this scenario's"
    );
    // 3 runs × (fitness, +x, -x, stored before, trial 0) × 2 conditions.
    assert_eq!(runs.lines().count(), 1 + 3 * 5 * 2);
    // A Darwinian robot's stored before-learning fitness is its trial 0: the measures agree
    // there and differ for the Lamarckian runs (best inherited against first inherited).
    // (Up to summation order: the stored mean and SQLite's avg add the robots differently.)
    let value = |measure: &str, condition: &str| -> Vec<f64> {
        runs.lines()
            .filter(|l| {
                l.contains(&format!(",{condition},")) && l.contains(&format!(",{measure},"))
            })
            .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
            .collect()
    };
    let same = |a: Vec<f64>, b: Vec<f64>| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12);
    let d = "bo-darwinian-bidirectional";
    let l = "bo-lamarckian-bidirectional";
    assert!(same(
        value("before-best-inherited", d),
        value("before-trial0", d)
    ));
    assert!(!same(
        value("before-best-inherited", l),
        value("before-trial0", l)
    ));
    assert_eq!(
        stdout_ok(&["recompute", "--csv", "--runs", s(&committed)]),
        compared,
        "recompute gives compare's comparisons from the runs CSV alone"
    );
    let tests = fixtures.join("recompute-tests.csv");
    let text = stdout_ok(&["recompute", "--tests", s(&tests)]);
    assert!(
        text.contains("combined (Stouffer") && !text.contains("MISMATCH"),
        "{text}"
    );
    // A runs CSV with a damaged value is refused with its file and line.
    let bad = dir.path().join("bad.csv");
    std::fs::write(
        &bad,
        runs.replacen(",fitness,all,2;3,", ",fitness,all,2;x,", 1),
    )
    .unwrap();
    let out = run(&["recompute", "--runs", s(&bad)]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.csv:2") && err.contains("generations"),
        "{err}"
    );
}

/// Every p and Holm value in docs/REPLICATION.md's summary table is recomputed from the U and
/// n its section reported (docs/replication/tests.csv), and must round to what the table
/// prints; the few tests whose U was never recorded are listed here by name.
#[test]
fn the_replication_summary_table_recomputes_from_its_reported_u_and_n() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tests = root.join("docs/replication/tests.csv");
    let out = stdout_ok(&["recompute", "--csv", "--tests", s(&tests)]);
    let rows = replication_table("### Summary of both rounds");
    assert!(rows.len() > 8, "the summary table");
    let cell = |row: &str, col: usize| -> &str {
        let r = rows
            .iter()
            .find(|r| r[0].replace(',', "").starts_with(row))
            .unwrap_or_else(|| panic!("no summary row {row:?}"));
        &r[col]
    };
    let header: Vec<&str> = out.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut covered: Vec<(String, usize, String)> = Vec::new();
    let mut unrecorded = Vec::new();
    for line in out.lines().skip(1).take_while(|l| !l.is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        let summary = f[col("summary")];
        let Some((place, texts)) = summary.split_once('=') else {
            continue;
        };
        let (row, c) = place.split_once('@').unwrap();
        let c: usize = c.parse().unwrap();
        let here = cell(row, c);
        let mut texts = texts.split(';');
        let p_text = texts.next().unwrap();
        assert!(
            here.contains(p_text),
            "{row} column {c}: {here:?} lacks p {p_text}"
        );
        covered.push((row.to_string(), c, p_text.to_string()));
        let p = f[col("p")];
        match p.parse::<f64>() {
            Ok(p) => assert!(
                lamarck::report::recompute::rounds_to(p, p_text),
                "{row} column {c}: the table says p = {p_text}, recomputed {p}"
            ),
            Err(_) => unrecorded.push(format!("{} {}", f[col("finding")], f[col("sample")])),
        }
        if let Some(h_text) = texts.next() {
            assert!(
                here.contains("Holm") && here.contains(h_text),
                "{row} column {c}: {here:?} lacks Holm {h_text}"
            );
            if let Ok(h) = f[col("holm")].parse::<f64>() {
                assert!(
                    lamarck::report::recompute::rounds_to(h, h_text),
                    "{row} column {c}: Holm {h_text}, recomputed {h}"
                );
            }
        }
    }
    // The converse: every p the table prints is one of the tests above.
    for r in &rows[2..] {
        for (c, text) in r.iter().enumerate().skip(1) {
            for number in p_values(text) {
                let label = r[0].replace(',', "");
                assert!(
                    covered
                        .iter()
                        .any(|(row, cc, p)| label.starts_with(row.as_str())
                            && *cc == c
                            && *p == number),
                    "{label} column {c}: p = {number} is in no declared test of docs/replication/tests.csv"
                );
            }
        }
    }
    unrecorded.sort();
    assert_eq!(
        unrecorded,
        [
            "2-no-sensor-bo exp1-authors",
            "2-no-sensor-rl exp1-authors",
            "2-no-sensor-rl round1",
            "3-sensor-bo exp1-authors",
            "3-sensor-bo exp1-paper",
            "3-sensor-rl exp1-authors",
            "3-sensor-rl round1",
            "before-sensor-bo bo20-w1",
            "before-sensor-bo exp1-authors",
        ],
        "tests whose U no committed text records"
    );
}

/// The combined verdicts of docs/REPLICATION.md's "Summary of all rounds" (issue 26, item 6)
/// are `lamarck recompute`'s: every row names its findings' keys in backticks, and its verdict
/// cells (over all independent samples, and over the world its header names) must carry the
/// declared label and the Z and p recomputed from docs/replication/tests.csv; every p of its
/// evidence must be a declared test's of those findings; every finding with an independent
/// sample has a row.
#[test]
fn the_summary_of_all_rounds_is_the_recomputed_verdicts() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tests = root.join("docs/replication/tests.csv");
    let out = stdout_ok(&["recompute", "--csv", "--tests", s(&tests)]);
    let (tests_csv, verdicts_csv) = out.split_once("\n\n").expect("tests, then verdicts");
    let table = |csv: &'_ str| -> (Vec<String>, Vec<Vec<String>>) {
        let mut lines = csv.lines();
        let header = lines.next().unwrap().split(',').map(String::from).collect();
        let rows = lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        (header, rows)
    };
    let (theader, declared) = table(tests_csv);
    let (vheader, verdicts) = table(verdicts_csv);
    let col = |header: &[String], name: &str| header.iter().position(|h| h == name).unwrap();
    let (tcol, vcol) = (|n: &str| col(&theader, n), |n: &str| col(&vheader, n));
    assert!(!verdicts.is_empty(), "recompute printed no verdicts");
    let rows = replication_table("### Summary of all rounds");
    assert!(rows.len() > 2, "no table under the summary of all rounds");
    // The world whose verdict the third column gives ("world 4 alone").
    let world: String = rows[0][2].chars().filter(char::is_ascii_digit).collect();
    assert!(!world.is_empty(), "{:?} names no world", rows[0][2]);
    let token = |cell: &str, after: &str| -> Option<String> {
        let i = cell.find(after)? + after.len();
        Some(leading_number(&cell[i..]).to_string())
    };
    let check = |key: &str, cell: &str, world: &str| {
        // The prose writes a negative Z with the minus sign, U+2212.
        let cell = &cell.replace('\u{2212}', "-");
        let label = cell.trim_start_matches('*');
        let row = verdicts
            .iter()
            .find(|v| v[vcol("finding")] == key && v[vcol("world")] == world);
        let verdict = row.map_or("untested", |v| v[vcol("verdict")].as_str());
        assert!(
            label.starts_with(verdict),
            "{key}, world {world}: the cell {cell:?} is not {verdict:?}"
        );
        let Some(v) = row.filter(|_| verdict != "untested") else {
            return;
        };
        let z: f64 = v[vcol("stouffer_z")].parse().unwrap();
        assert_eq!(
            token(cell, "Z = ").as_deref(),
            Some(format!("{z:.2}").as_str()),
            "{key}, world {world}: Z in {cell:?}"
        );
        let p: f64 = v[vcol("stouffer_p")].parse().unwrap();
        let printed = token(cell, "p = ").unwrap_or_default();
        assert!(
            lamarck::report::recompute::rounds_to(p, &printed),
            "{key}, world {world}: the cell {cell:?} says p = {printed}, recomputed {p}"
        );
    };
    let mut seen = Vec::new();
    for r in &rows[2..] {
        let keys: Vec<&str> = r[0].split('`').skip(1).step_by(2).collect();
        assert!(
            !keys.is_empty(),
            "row {:?} names no finding key in backticks",
            r[0]
        );
        for key in &keys {
            assert!(
                declared.iter().any(|t| t[tcol("finding")] == *key),
                "{key} is no finding of docs/replication/tests.csv"
            );
            check(key, &r[1], "all");
            check(key, &r[2], &world);
            seen.push(key.to_string());
        }
        // Every p of the evidence is the two-sided p of a declared test of the row's findings
        // (its reported text, or its recomputation rounded to the digits printed).
        for number in evidence_p_values(&r[3]) {
            let known = declared.iter().any(|t| {
                keys.contains(&t[tcol("finding")].as_str())
                    && (t[tcol("reported_p")] == number
                        || t[tcol("p")]
                            .parse::<f64>()
                            .is_ok_and(|p| lamarck::report::recompute::rounds_to(p, &number)))
            });
            assert!(
                known,
                "{keys:?}: the evidence's p = {number} is no declared test's of these findings"
            );
        }
    }
    for v in verdicts.iter().filter(|v| v[vcol("world")] == "all") {
        assert!(
            seen.iter().any(|k| *k == v[vcol("finding")]),
            "finding {} has a verdict but no row in the summary of all rounds",
            v[vcol("finding")]
        );
    }
}

/// Every number an evidence cell gives as a p: after each "p = " the number, and the numbers
/// of a list continuing it ("p = 0.15 (paper text), 1.0 (velocity 0.1), 1.0" gives three).
fn evidence_p_values(cell: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in cell.match_indices("p = ") {
        let mut rest = &cell[i + 4..];
        loop {
            let n = leading_number(rest).to_string();
            if n.is_empty() {
                break;
            }
            rest = &rest[n.len()..];
            out.push(n);
            // A parenthesis naming the sample, then ", " and the next number, if any.
            if let Some(after) = rest.strip_prefix(" (") {
                match after.find(')') {
                    Some(k) => rest = &after[k + 1..],
                    None => break,
                }
            }
            match rest.strip_prefix(", ") {
                Some(next) if next.starts_with(|c: char| c.is_ascii_digit()) => rest = next,
                _ => break,
            }
        }
    }
    out
}

/// The cells of the first table (its header and separator rows included) after `heading` in
/// docs/REPLICATION.md.
fn replication_table(heading: &str) -> Vec<Vec<String>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("docs/REPLICATION.md")).unwrap();
    let start = doc
        .find(heading)
        .unwrap_or_else(|| panic!("no {heading:?} in docs/REPLICATION.md"));
    // Only this section: a table further down belongs to another.
    let section = &doc[start..];
    let section = section[heading.len()..]
        .find("\n### ")
        .map_or(section, |end| &section[..heading.len() + end]);
    section
        .lines()
        .skip_while(|l| !l.starts_with("| finding"))
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            l.split(" | ")
                .map(|c| c.trim_matches(['|', ' ']).to_string())
                .collect()
        })
        .collect()
}

/// The p-values a summary cell prints after "p = ": one number or a range `a-b` (a minus
/// after an `e` is an exponent's).
fn p_values(cell: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in cell.match_indices("p = ") {
        let token = leading_number(&cell[i + 4..]);
        let mut start = 0;
        let bytes = token.as_bytes();
        for k in 1..bytes.len() {
            if bytes[k] == b'-' && bytes[k - 1] != b'e' {
                out.push(token[start..k].to_string());
                start = k + 1;
            }
        }
        out.push(token[start..].to_string());
    }
    out
}

/// The number (or range `a-b`) `s` starts with, as printed: digits, points, exponents and
/// minus signs, without the full stop of a sentence that ends on it.
fn leading_number(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | 'e' | '-')))
        .unwrap_or(s.len());
    s[..end].trim_end_matches('.')
}
