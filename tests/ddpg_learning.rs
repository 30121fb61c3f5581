//! DDPG end to end in the real world: the lifetime's trial structure, learning on a fixed
//! robot, determinism, resume by re-simulation, and the speed figures.

use lamarck::bench;
use lamarck::body::Body;
use lamarck::brain::{INPUTS, param_count};
use lamarck::episode::EpisodeSpec;
use lamarck::evolve::random_genome;
use lamarck::learn::calibrate::{self, MeanSe, RlGain};
use lamarck::learn::ddpg::{Agent, DdpgConfig, DdpgError, DdpgLearner};
use lamarck::learn::{Learner, LearnerSpec, Lifetime, Seed, Trial, TrialKind, best_of, live};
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

/// The velocity-input scale of the world-level learning test: one voxel length per second
/// (0.1 m/s). Under SPEC §3's 1 m/s a walker's velocity inputs are nearly constant (median
/// 0.08) and DDPG at the paper's rate gains +0.27 ± 0.32 voxels (5 of 10 seeds) in world
/// version 4; at 0.1 m/s it learns as the authors' code does in EvoGym (docs/CALIBRATION.md,
/// "World version 4"). Before world version 4 no velocity scale met the bound: world 3's
/// fitness was a chaotic function of the controller.
const WORLD_TEST_VELOCITY_SCALE: f64 = 0.1;

/// The plain-fitness gain of the walker's DDPG lifetimes of seeds 1-10 at learning rate `lr`,
/// each exactly the lifetime `lamarck learn --learner rl --seed s` runs (its random start
/// genome and learning stream) with 500-step episodes on flat ground, measured as
/// `lamarck calibrate` measures it ([`lamarck::learn::calibrate::RlGain`]).
fn calibrated_gains(lr: f64) -> Vec<f64> {
    let mut spec = life(500).spec;
    spec.sensing.velocity_scale = WORLD_TEST_VELOCITY_SCALE;
    let life = Lifetime { spec, ..life(500) };
    let learner = LearnerSpec::Rl(DdpgConfig {
        lr,
        ..DdpgConfig::default()
    });
    let one = |s: u64| {
        let mut rng = seed::rng(seed::derive(s, 0, 0, seed::Purpose::Genome));
        let start = Seed {
            genome: random_genome(param_count(INPUTS), &mut rng),
            kind: TrialKind::Initial,
            source: None,
        };
        let learn_seed = seed::derive(s, 0, 0, seed::Purpose::Learning);
        let m = calibrate::measure(&learner, &life, start, learn_seed).unwrap();
        RlGain::of(&m).unwrap().gain
    };
    let seeds: Vec<u64> = (1..=10).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = seeds
            .chunks(5)
            .map(|chunk| scope.spawn(move || chunk.iter().map(|&s| one(s)).collect::<Vec<_>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    })
}

/// Issue 23's learning bound: the start actors of the last 10 learning episodes walk, in
/// plain episodes, at least 1.5 voxel lengths farther than the start actor on average, and
/// farther on at least 8 of 10 seeds (the authors' code in EvoGym: +2.92 ± 0.79, 10 of 10).
fn check_learning(gains: &[f64]) -> Result<String, String> {
    let m = MeanSe::of(gains);
    let summary = format!(
        "gain {:+.3} ± {:.3} (SE), {} of {} seeds positive: {gains:.3?}",
        m.mean, m.se, m.positive, m.n
    );
    if m.mean >= 1.5 && m.positive >= 8 {
        Ok(summary)
    } else {
        Err(summary)
    }
}

/// DDPG learns within one lifetime at the paper's learning rate (1e-4, not 10×): on the walker
/// the late start actors beat the start actor by the bound of [`check_learning`] on the fixed
/// seeds 1-10 (measured: +1.698 ± 0.588, 8 of 10). The control, a learning rate of 0, runs the
/// same lifetimes, leaves every actor where it started and fails the bound.
#[test]
fn at_the_paper_learning_rate_the_walker_learns_within_a_lifetime_and_at_rate_0_it_does_not() {
    let learned = calibrated_gains(1e-4);
    match check_learning(&learned) {
        Ok(summary) => println!("lr 1e-4: {summary}"),
        Err(summary) => panic!("no learning at lr 1e-4: {summary}"),
    }
    let control = calibrated_gains(0.0);
    // At rate 0 Adam moves nothing, so every late start actor is the start actor and plays
    // its episode to the same fitness: the gain is 0 up to the rounding of the window's mean
    // (measured: at most 2.2e-16).
    assert!(
        control.iter().all(|&g| g.abs() < 1e-12),
        "lr 0 moved an actor: {control:?}"
    );
    match check_learning(&control) {
        Ok(summary) => panic!("the lr-0 control passes the bound: {summary}"),
        Err(summary) => println!("lr 0: {summary}"),
    }
}

/// Prints the benchmark figures: `cargo test --release --test integration
/// ddpg_learning::print_update_figures -- --ignored --nocapture`. Ignored by default: timing belongs in a
/// report, not in an assertion, and it would compete with the other tests for the cores.
#[test]
#[ignore = "benchmark: run explicitly to print the figures"]
fn print_update_figures() {
    let f = bench::ddpg::figures();
    println!("{}", serde_json::to_string(&f).unwrap());
}
