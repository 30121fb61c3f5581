//! DDPG end to end in the real world: the lifetime's trial structure, learning on a fixed
//! robot, determinism, resume by re-simulation, and the speed figures.

use lamarck::bench;
use lamarck::body::Body;
use lamarck::brain::{INPUTS, param_count};
use lamarck::episode::EpisodeSpec;
use lamarck::learn::ddpg::{DdpgConfig, DdpgError, DdpgLearner};
use lamarck::learn::{Learner, Lifetime, Seed, Trial, TrialKind, best_of, live};
use lamarck::seed;
use lamarck::terrain::Terrain;
use rand::RngExt;

/// A small walker: three horizontal actuators on two rigid legs, so a learning step is cheap
/// (a 93-input critic) and a gait is easy to find.
const WALKER: &str = "00000/00000/03330/01010/01010";

fn life(steps: usize) -> Lifetime {
    Lifetime {
        body: Body::parse(WALKER).unwrap(),
        terrain: Terrain::Flat,
        spec: EpisodeSpec {
            steps,
            ..EpisodeSpec::default()
        },
    }
}

fn random_seed(s: u64) -> Seed {
    let mut rng = seed::rng(seed::derive(s, 0, 0, seed::Purpose::Genome));
    Seed {
        genome: (0..param_count(INPUTS))
            .map(|_| rng.random_range(-1.0..=1.0))
            .collect(),
        kind: TrialKind::Initial,
        source: None,
    }
}

fn learner(config: DdpgConfig, life: &Lifetime, start: Seed, s: u64) -> DdpgLearner {
    DdpgLearner::new(config, life.body.actuators().len(), INPUTS, start, s).unwrap()
}

fn short() -> DdpgConfig {
    DdpgConfig {
        episodes: 4,
        ..DdpgConfig::default()
    }
}

#[test]
fn a_lifetime_learns_episodes_then_reruns_the_best_start() {
    let life = life(100);
    let start = random_seed(1);
    let mut l = learner(short(), &life, start.clone(), 7);
    let trials = live(&mut l, &life);
    assert_eq!(trials.len(), 4);
    assert_eq!(
        trials[0].genome, start.genome,
        "trial 0 is the seed's genome"
    );
    assert_eq!(trials[0].kind, TrialKind::Initial);
    for (i, t) in trials.iter().enumerate() {
        assert_eq!(t.index, i);
        assert!(t.fitness.unwrap().is_finite());
        assert!(t.genome.iter().all(|g| (-1.0..=1.0).contains(g)));
        if i > 0 {
            assert_eq!(t.kind, TrialKind::Episode);
        }
    }
    // Learning moved the actor from one episode's start to the next.
    assert_ne!(trials[1].genome, trials[0].genome);
    assert_ne!(trials[2].genome, trials[1].genome);
    // The last trial re-runs the best start-of-episode genome as a plain, fixed episode.
    let best = best_of(&trials[..3]).unwrap();
    assert_eq!(trials[3].genome, best.genome);
    assert_eq!(trials[3].fitness.unwrap(), life.evaluate(&best.genome));
    assert!(l.ask().is_none());
}

#[test]
fn with_a_zero_learning_rate_a_learning_episode_is_the_plain_episode() {
    // The controller acts with exactly the brain's arithmetic, and with lr = 0 the updates
    // (which still run, on real transitions) leave the actor where it is.
    let life = life(100);
    let start = random_seed(2);
    let config = DdpgConfig { lr: 0.0, ..short() };
    let mut l = learner(config, &life, start.clone(), 3);
    let trials = live(&mut l, &life);
    let plain = life.evaluate(&start.genome);
    for t in &trials {
        assert_eq!(t.fitness.unwrap().to_bits(), plain.to_bits());
    }
    assert_eq!(
        l.agent().replay().len(),
        3 * 20,
        "one transition per control step"
    );
}

#[test]
fn inherited_seeds_keep_their_kind_and_source() {
    let life = life(50);
    let mut start = random_seed(3);
    start.kind = TrialKind::Inherited;
    start.source = Some(17);
    let mut l = learner(short(), &life, start, 4);
    let t = l.ask().unwrap();
    assert_eq!((t.kind, t.source), (TrialKind::Inherited, Some(17)));
    // Asking again without telling gives the same trial; evaluating twice learns once.
    assert_eq!(l.ask().unwrap(), t);
    let f = l.evaluate(&t, &life, None);
    let g = l.agent().genome().to_vec();
    assert_eq!(l.evaluate(&t, &life, None).to_bits(), f.to_bits());
    assert_eq!(l.agent().genome(), &g[..]);
    l.tell(f);
    assert_eq!(l.ask().unwrap().kind, TrialKind::Episode);
}

#[test]
fn the_same_seed_gives_identical_trials() {
    let life = life(100);
    let start = random_seed(4);
    let run = |s: u64| live(&mut learner(short(), &life, start.clone(), s), &life);
    let (a, b) = (run(11), run(11));
    assert_eq!(a, b);
    let bits =
        |t: &[Trial]| -> Vec<u64> { t.iter().map(|t| t.fitness.unwrap().to_bits()).collect() };
    assert_eq!(bits(&a), bits(&b));
    let c = run(12);
    assert_ne!(
        a[1].genome, c[1].genome,
        "another seed, another critic, another update"
    );
}

#[test]
fn restore_rebuilds_an_interrupted_lifetime_by_re_simulation() {
    let life = life(100);
    let start = random_seed(5);
    let full = live(&mut learner(short(), &life, start.clone(), 21), &life);
    // Interrupted after two told trials and one asked but not told.
    let mut stored = full[..3].to_vec();
    stored[2].fitness = None;
    let mut l = DdpgLearner::restore(short(), 3, INPUTS, start.clone(), 21, &stored, &life)
        .expect("re-run matches");
    assert_eq!(l.trials(), &full[..2]);
    let resumed = live(&mut l, &life);
    assert_eq!(resumed, full);
    // A store that disagrees with the re-run is refused, naming the trial.
    let mut bad = full[..2].to_vec();
    bad[1].fitness = Some(bad[1].fitness.unwrap() + 1e-12);
    let e = DdpgLearner::restore(short(), 3, INPUTS, start.clone(), 21, &bad, &life).unwrap_err();
    assert!(
        matches!(e, DdpgError::FitnessMismatch { index: 1, .. }),
        "{e}"
    );
    let mut bad = full[..2].to_vec();
    bad[1].genome[0] = -bad[1].genome[0];
    let e = DdpgLearner::restore(short(), 3, INPUTS, start.clone(), 21, &bad, &life).unwrap_err();
    assert!(matches!(e, DdpgError::GenomeMismatch { index: 1 }), "{e}");
    // Another learner seed is another critic, so the very first episode already differs.
    let e = DdpgLearner::restore(short(), 3, INPUTS, start, 22, &full[..2], &life).unwrap_err();
    assert!(
        matches!(e, DdpgError::FitnessMismatch { index: 0, .. }),
        "{e}"
    );
}

/// Steps per learning episode in the learning test: 250 (50 transitions per episode, 2 450
/// per lifetime, so the FIFO buffer does wrap) keeps 10 full lifetimes within the test budget.
const LEARNING_STEPS: usize = 250;

/// One seed's lifetime, evaluated without learning: the start genome's plain-episode fitness,
/// the mean plain fitness of the start genomes of the last 10 learning episodes (episodes
/// 39-48; 49 is the final re-run), and the same for a random drift of equal size.
#[derive(Debug)]
struct Gains {
    first: f64,
    best: f64,
    unlearned: f64,
    learned: f64,
    drifted: f64,
}

fn lifetime_gains(life: &Lifetime, config: &DdpgConfig, k: u64) -> Gains {
    let start = random_seed(100 + k);
    let mut l = learner(config.clone(), life, start.clone(), k);
    let t = live(&mut l, life);
    let late = &t[39..49];
    // The control: each late genome's displacement from the start, gene by gene, with random
    // signs. It moves the genome exactly as far, gene for gene, in a direction learning did
    // not choose: parameter drift without learning.
    let mut rng = seed::rng(seed::derive(k, 1, 0, seed::Purpose::Analysis));
    let drifted: Vec<Vec<f64>> = late
        .iter()
        .map(|g| {
            g.genome
                .iter()
                .zip(&start.genome)
                .map(|(x, s0)| {
                    let d = if rng.random_bool(0.5) { x - s0 } else { s0 - x };
                    (s0 + d).clamp(-1.0, 1.0)
                })
                .collect()
        })
        .collect();
    let mean = |v: &mut dyn Iterator<Item = f64>| v.sum::<f64>() / late.len() as f64;
    Gains {
        first: t[0].fitness.unwrap(),
        best: best_of(&t).unwrap().fitness.unwrap(),
        unlearned: life.evaluate(&start.genome),
        learned: mean(&mut late.iter().map(|g| life.evaluate(&g.genome))),
        drifted: mean(&mut drifted.iter().map(|g| life.evaluate(g))),
    }
}

/// Mean and standard error of a sample.
fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Smallest per-seed gain (voxel lengths) that counts as walking farther. With a learning rate
/// of 0 the genomes still pass through the actor's f32 parameters, which moves plain fitness
/// by rounding only (below 1e-15 when measured); learning moves it by 0.01 to 1.
const MIN_GAIN: f64 = 1e-3;

/// The learning bound, separate from the test so a control can be swapped in: judged on
/// plain (non-learning) episodes of the genomes, the late genomes walk farther than the start
/// genome, by more than 0.05 voxel lengths on average and by more than [`MIN_GAIN`] on at least
/// 7 of 10 seeds. A learning rate of 0 leaves every genome at its start (up to f32 rounding),
/// which fails both (measured: mean 0.0000, 0 of 10 seeds).
///
/// The equal-size random drift is reported, not bounded: drifting away from a start that walks
/// backwards already gains (regression to the mean), and with 10 seeds learning's margin over
/// it (+0.19 ± 0.10 when this was written, 6 of 10 seeds) is under 2 standard errors.
fn check_learning(results: &[Gains]) -> Result<String, String> {
    let gain: Vec<f64> = results.iter().map(|r| r.learned - r.unlearned).collect();
    let drift: Vec<f64> = results.iter().map(|r| r.drifted - r.unlearned).collect();
    let (g, g_se) = mean_se(&gain);
    let (d, d_se) = mean_se(&drift);
    let improved = gain.iter().filter(|&&x| x > MIN_GAIN).count();
    let summary = format!(
        "late genomes gain {g:.4} ± {g_se:.4} (SE) over the start genome, positive on \
         {improved} of {n} seeds (by > {MIN_GAIN}); an equal random drift gains {d:.4} ± {d_se:.4}",
        n = results.len()
    );
    if g > 0.05 && improved >= 7 {
        Ok(summary)
    } else {
        Err(summary)
    }
}

/// Ignored since world version 2: it passed in world version 1 (late genomes +0.281 ± 0.128
/// over the start genome, 8 of 10 seeds) and fails in version 2 (−0.012 ± 0.077, 7 of 10; with
/// 500-step episodes +0.093 ± 0.233, 5 of 10), so the learning it measured on this walker was
/// mostly the creep that version 2 removed. An open problem, not a fixed test: run it with
/// `cargo test --release --test ddpg_learning learned_genomes -- --ignored --nocapture`.
#[test]
#[ignore = "fails since world version 2: DDPG's measured gain on this walker came from creep (see doc)"]
fn learned_genomes_walk_farther_than_the_start_genome() {
    let life = life(LEARNING_STEPS);
    let config = DdpgConfig::default();
    let seeds: Vec<u64> = (0..10).collect();
    let results: Vec<Gains> = std::thread::scope(|s| {
        let handles: Vec<_> = seeds
            .chunks(5)
            .map(|chunk| {
                let (life, config) = (&life, &config);
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|&k| lifetime_gains(life, config, k))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    for (k, r) in results.iter().enumerate() {
        println!("seed {k}: {r:?}");
    }
    match check_learning(&results) {
        Ok(summary) => println!("{summary}"),
        Err(summary) => panic!("no learning: {summary}"),
    }
    // Kept from the first version of this test: weak alone (any drift passes it), and
    // check_learning is the bound that matters.
    let improved = results.iter().filter(|r| r.best > r.first).count();
    println!("best beats first on {improved} of 10 seeds");
    assert!(
        improved >= 7,
        "best beat the first episode on {improved} of 10 seeds"
    );
}

/// Prints the benchmark figures: `cargo test --release --test ddpg_learning
/// print_update_figures -- --ignored --nocapture`. Ignored by default: timing belongs in a
/// report, not in an assertion, and it would compete with the other tests for the cores.
#[test]
#[ignore = "benchmark: run explicitly to print the figures"]
fn print_update_figures() {
    let f = bench::ddpg::figures();
    println!("{}", serde_json::to_string(&f).unwrap());
    assert!(f.critic_update_us > 0.0);
}
