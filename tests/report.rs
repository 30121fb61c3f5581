//! `lamarck report` on a fixture written through the Store API: two databases (as from two
//! job-array tasks), runs grouped by condition across them, percentiles and smoothing checked
//! against values worked out by hand.
//!
//! The fixture: every run's mean fitness at generation g is `base + 0.5·g`, so across runs
//! every percentile is the percentile of the bases plus `0.5·g`, and smoothing a straight line
//! leaves its interior unchanged. Before-learning means are `mean − 1`.

use lamarck::episode::Goal;
use lamarck::report::study::{CSV_HEADER, SeriesKind};
use lamarck::report::{ReportConfig, report};
use lamarck::scenario::{Condition, EnvironmentKind, Inheritance, LearnerKind};
use lamarck::store::{GenerationRow, GenerationStats, NewRun, Store};
use std::path::Path;

mod common;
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
    assert!(
        table.contains("bo-darwinian-rugged-c10") && table.contains("1.5") && table.contains("2.5"),
        "{table}"
    );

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
