//! DDPG end to end in the real world: the lifetime's trial structure, learning on a fixed
//! robot, determinism, resume by re-simulation, and the speed figures.

use lamarck::bench;
use lamarck::body::Body;
use lamarck::brain::{INPUTS, param_count};
use lamarck::episode::EpisodeSpec;
use lamarck::learn::ddpg::{Agent, DdpgConfig, DdpgError, DdpgLearner};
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

/// Transitions of one paper lifetime: 49 learning episodes of 100 control steps.
const LIFETIME_TRANSITIONS: usize = 4900;

/// The action every actuator should learn in [`bandit_error`]'s task.
const BANDIT_TARGET: f32 = 0.8;

/// DDPG on a task whose answer is known, so learning can be told from drift: every control
/// step shows the agent a fresh random observation (3 actuators, the brain's 30 inputs each),
/// and the reward is `−Σ (a_i − 0.8)²`, the same for every state. The next state is the next
/// random observation, so the critic must learn `Q(s, a) ≈ r(a) + γ V` from the agent's own
/// actions alone (no exploration noise, as in the paper). Returns the actions' mean squared
/// distance from 0.8 on 200 fixed probe observations before and after one lifetime of
/// transitions, with the paper's settings apart from `config`.
fn bandit_error(config: &DdpgConfig, k: u64) -> (f32, f32) {
    const N_ACT: usize = 3;
    let start = random_seed(1000 + k).genome;
    let mut rng = seed::rng(seed::derive(1000 + k, 0, 0, seed::Purpose::Analysis));
    let mut agent = Agent::new(config, N_ACT, INPUTS, &start, k);
    let mut obs = || -> Vec<f32> {
        (0..N_ACT * INPUTS)
            .map(|_| rng.random_range(-1.0f32..1.0))
            .collect()
    };
    let probes: Vec<Vec<f32>> = (0..200).map(|_| obs()).collect();
    let mut a = [0.0f32; N_ACT];
    let error = |agent: &mut Agent, a: &mut [f32]| {
        let mut e = 0.0;
        for p in &probes {
            agent.act(p, a);
            e += a.iter().map(|x| (x - BANDIT_TARGET).powi(2)).sum::<f32>();
        }
        e / (probes.len() * N_ACT) as f32
    };
    let before = error(&mut agent, &mut a);
    let mut s = obs();
    for _ in 0..LIFETIME_TRANSITIONS {
        agent.act(&s, &mut a);
        let r = -a.iter().map(|x| (x - BANDIT_TARGET).powi(2)).sum::<f32>();
        let s2 = obs();
        agent.observe(&s, &a, r, &s2);
        s = s2;
    }
    let after = error(&mut agent, &mut a);
    println!("seed {k}: action error {before:.4} -> {after:.4}");
    (before, after)
}

/// Pins that the DDPG agent learns, with the paper's settings and a lifetime's transitions:
/// on 4 seeds the mean action error falls to under a third of its start, and below 0.1 on
/// every seed (measured: from 0.14-0.26 to 0.034-0.043, a ratio of 0.14-0.25; the floor near
/// 0.035 is the spread of actions across random observations). The control with a learning rate of 0, run through
/// the same loop, leaves every action where it was (ratio exactly 1), so it fails both bounds.
/// Without a critic that fits the rewards, or an actor step that climbs the critic's action
/// gradient in the right direction, the error would not fall.
#[test]
fn the_agent_learns_a_task_with_a_known_answer_and_a_zero_learning_rate_does_not() {
    let config = DdpgConfig::default();
    let results: Vec<(f32, f32)> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..2u64)
            .map(|half| {
                let config = &config;
                s.spawn(move || {
                    (0..2u64)
                        .map(|i| bandit_error(config, 2 * i + half))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    let before: f32 = results.iter().map(|r| r.0).sum::<f32>() / results.len() as f32;
    let after: f32 = results.iter().map(|r| r.1).sum::<f32>() / results.len() as f32;
    assert!(
        after < before / 3.0 && results.iter().all(|r| r.1 < 0.1),
        "no learning: action error {before:.4} -> {after:.4} ({results:?})"
    );
    let control = DdpgConfig {
        lr: 0.0,
        ..DdpgConfig::default()
    };
    let (b, a) = bandit_error(&control, 1);
    assert_eq!(
        a.to_bits(),
        b.to_bits(),
        "lr = 0 must leave the actor unchanged"
    );
}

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
/// genome, by more than 0.3 voxel lengths on average and by more than [`MIN_GAIN`] on at least
/// 7 of 10 seeds, and on average farther than an equal-size random drift of the start genome.
/// A learning rate of 0 leaves every genome at its start (up to f32 rounding), which fails all
/// three (gain 0.0000, 0 of 10 seeds). Measured at [`WORLD_TEST_LR`]: +0.944 ± 0.463 (SE), 8 of
/// 10 seeds, against a drift's −0.219 ± 0.140.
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
    if g > 0.3 && improved >= 7 && g > d {
        Ok(summary)
    } else {
        Err(summary)
    }
}

/// The learning rate of the world-level learning test: 10× the paper's 1e-4.
///
/// In world version 2 the paper's rate does not move this walker's plain fitness measurably
/// within one 50-episode lifetime (late genomes −0.012 ± 0.077 over the start genome with
/// 250-step episodes on seeds 0-9; with 500: +0.093 ± 0.233 on seeds 0-9 and +0.451 ± 0.346
/// on seeds 10-19; see
/// [`print_gain_at_the_paper_learning_rate`]); in world version 1 it did (+0.281 ± 0.128), but
/// that gain was mostly creep, which version 2 removed. At 1e-3 the walker learns: +0.94 ± 0.46
/// on seeds 0-9 (8 of 10 positive) and +2.34 ± 0.54 on seeds 10-19 (10 of 10), 500-step
/// episodes. That the agent learns at the paper's own rate is pinned by
/// [`the_agent_learns_a_task_with_a_known_answer_and_a_zero_learning_rate_does_not`].
const WORLD_TEST_LR: f64 = 1e-3;

/// Steps per episode of the world-level learning test: the paper's 500 (100 transitions per
/// episode, 4 900 per lifetime, so the 2 000-transition FIFO buffer wraps).
const WORLD_TEST_STEPS: usize = 500;

/// Lifetimes of seeds 0-9 in parallel on two threads.
fn gains_of_ten_seeds(life: &Lifetime, config: &DdpgConfig) -> Vec<Gains> {
    let seeds: Vec<u64> = (0..10).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = seeds
            .chunks(5)
            .map(|chunk| {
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
    })
}

/// DDPG learns to walk in the real world: judged on plain episodes, the start genomes of the
/// last 10 learning episodes walk farther than the start genome ([`check_learning`]), on
/// 10 seeds, at [`WORLD_TEST_LR`]. A learning rate of 0 leaves every genome where it started
/// and fails the bound (gain exactly 0, 0 of 10 seeds: `with_a_zero_learning_rate_...`).
#[test]
fn learned_genomes_walk_farther_than_the_start_genome() {
    let life = life(WORLD_TEST_STEPS);
    let config = DdpgConfig {
        lr: WORLD_TEST_LR,
        ..DdpgConfig::default()
    };
    let results = gains_of_ten_seeds(&life, &config);
    for (k, r) in results.iter().enumerate() {
        println!("seed {k}: {r:?}");
    }
    match check_learning(&results) {
        Ok(summary) => println!("{summary}"),
        Err(summary) => panic!("no learning: {summary}"),
    }
}

/// Prints the same measure at the paper's learning rate, an open problem of world version 2
/// (see [`WORLD_TEST_LR`]): `cargo test --release --test ddpg_learning
/// print_gain_at_the_paper_learning_rate -- --ignored --nocapture`.
#[test]
#[ignore = "a measurement, not a bound: at the paper's rate the gain is not distinguishable from 0"]
fn print_gain_at_the_paper_learning_rate() {
    let life = life(WORLD_TEST_STEPS);
    let results = gains_of_ten_seeds(&life, &DdpgConfig::default());
    for (k, r) in results.iter().enumerate() {
        println!("seed {k}: {r:?}");
    }
    let summary = check_learning(&results).unwrap_or_else(|s| s);
    println!("{summary}");
    let improved = results.iter().filter(|r| r.best > r.first).count();
    println!("best episode beats the first on {improved} of 10 seeds");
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
