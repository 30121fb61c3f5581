//! `lamarck audit`: on a run without blow-ups it re-simulates every audited robot's best trial
//! to its stored fitness and recomputes `compare`'s statistic exactly; a diverging trial is
//! found (a diverging trial stored with a fitness its re-simulation does not give is a
//! mismatch in its own world, and the divergence when tolerated), and bad input is named.

use lamarck::body::Body;
use lamarck::episode::EpisodeSpec;
use lamarck::learn::Lifetime;
use lamarck::report::audit::audit_trial;
use lamarck::report::compare::collect;
use lamarck::report::replay::load_trial;
use lamarck::report::{AuditConfig, ReportError, TrialChoice, audit};
use lamarck::terrain::Terrain;
use std::path::Path;

use crate::common;
use common::{TINY, expect, rt, stdout_ok};

#[test]
fn without_blow_ups_the_audit_reproduces_every_best_trial_and_compares_statistic() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("tiny.db");
    stdout_ok(&["run", TINY, "--db", db.to_str().unwrap(), "--threads", "2"]);
    for before in [false, true] {
        audit_matches_compare(&db, before);
    }
    let text = stdout_ok(&["audit", "--db", db.to_str().unwrap(), "--last", "2"]);
    assert!(
        text.contains("audited the best trial of 32 robots")
            && text.contains("diverged (a corner faster than 30 m/s): 0"),
        "{text}"
    );
    let text = stdout_ok(&["audit", "--db", db.to_str().unwrap(), "--before"]);
    assert!(
        text.contains("audited the before-learning trial of 48 robots"),
        "{text}"
    );
}

/// Audits `db`'s last 2 generations (best or before-learning trials) and checks the audit
/// against `compare`.
fn audit_matches_compare(db: &Path, before: bool) {
    let report = rt()
        .block_on(audit(&AuditConfig {
            dbs: vec![db.to_path_buf()],
            last: 2,
            threads: 2,
            before,
        }))
        .unwrap();
    // tiny: 4 runs of 3 generations of 4 robots; the last 2 generations are audited.
    assert_eq!(report.trials.len(), 4 * 2 * 4);
    assert!(
        report
            .trials
            .iter()
            .all(|t| !t.diverged && t.steps == t.planned)
    );
    assert!(
        report
            .trials
            .iter()
            .all(|t| t.stored.to_bits() == t.replayed.to_bits())
    );
    assert!(report.trials.iter().all(|t| t.generation >= 1));
    assert!(
        report
            .trials
            .iter()
            .all(|t| t.peak_speed > 0.0 && t.peak_speed < 30.0)
    );
    // Recomputed from the robots, the statistic is compare's, bit for bit.
    let compared = rt()
        .block_on(collect(&[db.to_path_buf()], 2, before))
        .unwrap();
    assert_eq!(report.all.len(), compared.len());
    for (a, c) in report.all.iter().zip(&compared) {
        assert_eq!(
            (&a.condition, a.values.len()),
            (&c.condition, c.values.len())
        );
        for (x, y) in a.values.iter().zip(&c.values) {
            assert_eq!(x.to_bits(), y.to_bits(), "{x} vs {y}");
        }
    }
    assert_eq!(
        report.without, report.all,
        "nothing diverged, so nothing is left out"
    );
    if before {
        // tiny's Lamarckian offspring audit an inherited trial, everyone else trial 0.
        let lamarckian =
            |t: &&lamarck::report::audit::AuditedTrial| t.condition.contains("lamarckian");
        assert!(
            report
                .trials
                .iter()
                .filter(|t| !lamarckian(t))
                .all(|t| t.trial == 0)
        );
        assert!(report.trials.iter().filter(lamarckian).any(|t| t.trial > 0));
    }
}

#[test]
fn a_diverging_trial_is_found_and_a_wrong_stored_fitness_is_a_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("bo.db");
    stdout_ok(&[
        "run",
        TINY,
        "--db",
        db.to_str().unwrap(),
        "--task-index",
        "1",
    ]);
    // Any stored BO trial, turned into the blow-up: its body, ground, episode and genome.
    let runs = rt()
        .block_on(collect(std::slice::from_ref(&db), 1, false))
        .unwrap();
    assert_eq!(runs[0].condition, "bo-darwinian-bidirectional");
    // Run ids are task indices + 1.
    let robot = lamarck::ids::robot_id(2, 0, 0);
    let mut t = rt()
        .block_on(load_trial(&db, robot, TrialChoice::Best))
        .unwrap();
    t.life = Lifetime {
        body: Body::parse(common::BLOWUP_BODY).unwrap(),
        terrain: Terrain::Flat,
        spec: EpisodeSpec::default(),
    };
    let i = t.index;
    t.robot.trials[i].trial.genome = common::blowup_genome();
    // What an episode without the divergence stop would have stored: a wild fitness.
    t.robot.trials[i].trial.fitness = 92.3;
    // As a trial of this world, a fitness the re-simulation does not give is a mismatch.
    let e = audit_trial(&t, true).unwrap_err();
    assert!(matches!(e, ReportError::Mismatch { .. }), "{e}");
    // Tolerated (as an older world's trial was), the divergence is what the audit reports.
    let a = audit_trial(&t, false).unwrap();
    assert!(a.diverged, "{a:?}");
    // tests/common/mod.rs: this genome passes the limit at its 264th step, the last the
    // audit counts; the replayed fitness is the episode's own, scored at the state before
    // that step (world_validity).
    assert_eq!((a.steps, a.planned), (264, 500), "{a:?}");
    let episode = lamarck::episode::evaluate_genome(
        &t.life.body,
        &t.life.terrain,
        &t.life.spec,
        &common::blowup_genome(),
    )
    .unwrap();
    assert_eq!(a.replayed, episode, "{a:?}");
    assert!(a.replayed.abs() < 10.0, "scored at the state before: {a:?}");
    assert!(a.peak_speed <= 30.0, "no diverged state is observed: {a:?}");
    t.robot.trials[i].trial.fitness = a.replayed;
    let b = audit_trial(&t, true).unwrap();
    assert!(b.diverged && b.steps == a.steps && b.replayed == a.replayed);
}

#[test]
fn bad_input_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("none.db");
    expect(
        &["audit", "--db", missing.to_str().unwrap()],
        2,
        &["none.db"],
    );
    expect(
        &["audit", "--db", missing.to_str().unwrap(), "--last", "0"],
        2,
        &["--last", "0"],
    );
}
