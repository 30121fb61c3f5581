//! BO as a lifetime learner: it optimises, it is deterministic, it resumes exactly, and it
//! evaluates its seeds first (SPEC §5.1).

use lamarck::learn::bo::{BoConfig, BoLearner};
use lamarck::learn::{Learner, Seed, Trial, TrialKind};
use lamarck::seed::{self, Purpose};
use rand::RngExt;

const DIM: usize = 10;

/// The optimum of the test function: a shifted sphere, off-centre in every coordinate and
/// away from the corners, so neither the box centre nor a bound is a free answer.
const SHIFT: [f64; DIM] = [0.3, -0.5, 0.1, 0.6, -0.2, 0.4, -0.6, 0.0, 0.5, -0.1];

/// Fitness to maximise: the negated squared distance to [`SHIFT`].
fn sphere(x: &[f64]) -> f64 {
    -x.iter()
        .zip(SHIFT)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
}

fn random_genome(stream: u64) -> Vec<f64> {
    let mut rng = seed::rng(stream);
    (0..DIM).map(|_| rng.random_range(-1.0..1.0)).collect()
}

/// Generation 0's setup: one random genome as the initial seed.
fn initial(stream: u64) -> Vec<Seed> {
    vec![Seed {
        genome: random_genome(stream),
        kind: TrialKind::Initial,
        source: None,
    }]
}

fn run(learner: &mut BoLearner, f: impl Fn(&[f64]) -> f64) -> Vec<Trial> {
    while let Some(t) = learner.ask() {
        learner.tell(f(&t.genome));
    }
    learner.trials().to_vec()
}

/// Ackley's function (a = 20, b = 0.2, c = 2π) around [`SHIFT`], negated: a bowl covered in
/// local optima one unit apart, so in the box a few of them surround the global one.
fn ackley(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let sq = x
        .iter()
        .zip(SHIFT)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / n;
    let cos = x
        .iter()
        .zip(SHIFT)
        .map(|(a, b)| (2.0 * std::f64::consts::PI * (a - b)).cos())
        .sum::<f64>()
        / n;
    20.0 * (-0.2 * sq.sqrt()).exp() + cos.exp() - 20.0 - std::f64::consts::E
}

#[test]
fn bo_beats_random_search_on_a_shifted_sphere() {
    // Defaults throughout (50 trials, length scale 10, κ = 3, 10 000 candidates, 1 restart):
    // length scale 10 is meant for 321-D, but in the 10-D box it only makes the surrogate
    // smoother than the sphere, which a quadratic bowl tolerates, so nothing is changed.
    beats_random_search(sphere, "sphere");
}

#[test]
fn bo_beats_random_search_on_a_shifted_ackley() {
    // Defaults as for the sphere, length scale 10 included: the surrogate then models the bowl
    // and UCB explores its ripples.
    beats_random_search(ackley, "ackley");
}

fn beats_random_search(f: fn(&[f64]) -> f64, name: &str) {
    let config = BoConfig::default();
    let mut wins = 0;
    let mut report = Vec::new();
    for s in 0..20u64 {
        let learn = seed::derive(s, 0, 0, Purpose::Learning);
        let genome = seed::derive(s, 0, 0, Purpose::Genome);
        let mut bo = BoLearner::new(config.clone(), DIM, initial(genome), learn).unwrap();
        let trials = run(&mut bo, f);
        assert_eq!(trials.len(), 50);
        let bo_best = bo.best().unwrap().fitness.unwrap();
        let random_best = (0..50)
            .map(|i| f(&random_genome(seed::derive(s, 0, i, Purpose::Analysis))))
            .fold(f64::NEG_INFINITY, f64::max);
        wins += usize::from(bo_best > random_best);
        report.push(format!("{s}: bo {bo_best:.4} random {random_best:.4}"));
    }
    println!(
        "{name}: BO beat random search on {wins}/20 seeds\n{}",
        report.join("\n")
    );
    assert!(
        wins >= 18,
        "{name}: BO won only {wins}/20:\n{}",
        report.join("\n")
    );
}

fn small() -> BoConfig {
    BoConfig {
        trials: 14,
        candidates: 1000,
        ..BoConfig::default()
    }
}

fn inherited(sources: &[usize]) -> Vec<Seed> {
    sources
        .iter()
        .map(|&s| Seed {
            genome: random_genome(100 + s as u64),
            kind: TrialKind::Inherited,
            source: Some(s),
        })
        .collect()
}

#[test]
fn the_same_seed_gives_identical_trials_and_another_seed_does_not() {
    let a = run(
        &mut BoLearner::new(small(), DIM, initial(1), 42).unwrap(),
        sphere,
    );
    let b = run(
        &mut BoLearner::new(small(), DIM, initial(1), 42).unwrap(),
        sphere,
    );
    let c = run(
        &mut BoLearner::new(small(), DIM, initial(1), 43).unwrap(),
        sphere,
    );
    assert_eq!(a, b);
    assert_eq!(a[0], c[0]); // the seed trial
    assert_ne!(a[1..], c[1..]);
}

#[test]
fn restore_from_any_prefix_continues_identically() {
    let seeds = inherited(&[3, 0, 7]);
    let full = run(
        &mut BoLearner::new(small(), DIM, seeds.clone(), 9).unwrap(),
        sphere,
    );
    for cut in [0, 2, 3, 4, 9, 13, 14] {
        let mut stored = full[..cut].to_vec();
        // A crash between ask and tell leaves an untold trial behind.
        if cut < full.len() {
            let mut pending = full[cut].clone();
            pending.fitness = None;
            stored.push(pending);
        }
        let mut resumed = BoLearner::restore(small(), DIM, seeds.clone(), 9, &stored).unwrap();
        assert_eq!(resumed.trials(), &full[..cut], "cut {cut}");
        assert_eq!(run(&mut resumed, sphere), full, "cut {cut}");
    }
}

#[test]
fn restore_rejects_trials_this_learner_would_not_have_made() {
    let seeds = inherited(&[3, 0]);
    let full = run(
        &mut BoLearner::new(small(), DIM, seeds.clone(), 9).unwrap(),
        sphere,
    );
    let mut wrong = full[..4].to_vec();
    wrong[1].source = Some(5);
    let e = BoLearner::restore(small(), DIM, seeds.clone(), 9, &wrong).unwrap_err();
    assert!(e.to_string().contains("stored trial 1"), "{e}");
    let mut gap = full[..4].to_vec();
    gap[2].fitness = None;
    let e = BoLearner::restore(small(), DIM, seeds, 9, &gap).unwrap_err();
    assert!(e.to_string().contains("stored trial 3"), "{e}");
}

#[test]
fn inherited_seeds_come_first_in_order_with_kind_and_source() {
    let sources = [4, 1, 9, 0, 2, 7, 5, 3];
    let seeds = inherited(&sources);
    let trials = run(
        &mut BoLearner::new(small(), DIM, seeds.clone(), 5).unwrap(),
        sphere,
    );
    assert_eq!(trials.len(), 14);
    for (i, (t, s)) in trials.iter().zip(&seeds).enumerate() {
        assert_eq!(t.index, i);
        assert_eq!(t.kind, TrialKind::Inherited);
        assert_eq!(t.source, Some(sources[i]));
        assert_eq!(t.genome, s.genome);
        assert_eq!(t.fitness, Some(sphere(&s.genome)));
    }
    for t in &trials[8..] {
        assert_eq!((t.kind, t.source), (TrialKind::Suggested, None));
        assert!(t.genome.iter().all(|v| (-1.0..=1.0).contains(v)));
    }
}

#[test]
fn suggestions_learn_from_this_lifetime_only() {
    // Two learners with the same inherited genomes whose bodies score them differently: the
    // suggestions must differ, because the GP sees only the new evaluations.
    let seeds = inherited(&[0, 1, 2]);
    let a = run(
        &mut BoLearner::new(small(), DIM, seeds.clone(), 8).unwrap(),
        sphere,
    );
    let b = run(&mut BoLearner::new(small(), DIM, seeds, 8).unwrap(), |x| {
        -sphere(x)
    });
    assert_eq!(
        a[..3].iter().map(|t| &t.genome).collect::<Vec<_>>(),
        b[..3].iter().map(|t| &t.genome).collect::<Vec<_>>()
    );
    assert_ne!(a[3].genome, b[3].genome);
}
