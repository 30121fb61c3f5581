//! Validity of the world (issue 10, docs/WORLD.md): a robot holding a constant action does not
//! travel once it has settled into its pose, dropped bodies come to rest, and the measures the
//! bench reports are what they say.
//!
//! The ignored tests at the end are the measurement tools behind docs/WORLD.md (see
//! scripts/world/); they print figures and assert nothing.

use lamarck::bench::validity;
use lamarck::body::Body;
use lamarck::terrain::Terrain;
use lamarck::world::{Setup, World, WorldParams};

use crate::common;

/// The body of issue 10: at u = 1.33 it crept -7.82 voxels in 500 steps in world version 1.
const ISSUE_BODY: &str = "11042/24301/23002/40413/23130";

/// Bodies that stand on a bottom row as wide as they are (or on legs at both ends), so none can
/// lean or topple: whatever they travel under a constant action is creep.
const STANDING_BODIES: [&str; 12] = [
    "00000/00000/00000/33333/11111",
    "00000/00000/13431/11111/11111",
    "00000/00300/01410/11111/22222",
    "00000/00000/44444/22222/11111",
    "00000/30003/11111/11111/00000",
    ISSUE_BODY,
    "11111/13331/14441/13331/11111",
    "13241/24132/31423/42314/14243",
    "00000/00000/00000/34343/43434",
    "00000/02220/23432/21112/11111",
    "00000/00000/31113/40004/40004",
    "00000/00000/33333/20002/20002",
];

#[test]
fn standing_bodies_holding_a_constant_action_do_not_travel() {
    // Issue 10's targets, on bodies that cannot fall over: median <= 0.05 and max <= 0.3
    // voxels over 500 steps. World version 1 on these 36 episodes: median 0.22, max 7.82;
    // version 2: median 0.0000, max 0.17 (the issue body at u = 1.33, which settles into a
    // lean in its first 50 steps; its late travel is 0.01).
    let bodies: Vec<Body> = STANDING_BODIES
        .iter()
        .map(|b| Body::parse(b).unwrap())
        .collect();
    let f = validity::creep(&bodies);
    assert!(f.median_voxels <= 0.05, "{f:?}");
    assert!(f.max_voxels <= 0.3, "{f:?}");
    assert!(f.late_max_voxels <= 0.05, "{f:?}");
}

#[test]
fn random_bodies_do_not_creep_once_settled() {
    // 20 random bodies x 3 constant actions; about 40 % of random bodies lean or topple at the
    // start (real motion: they stand on a one-voxel foot or carry an overhang), so the bounds
    // are on late travel (steps 250-500) and on the median. World version 1 on these: total
    // median 0.85, late median 0.40 and late p90 1.85 voxels; version 2: 0.17, 0.0029 and
    // 0.036. The late maximum (0.72) is a body on a one-voxel foot that tips over between
    // steps 120 and 300.
    let bodies = validity::random_bodies(20, 2718);
    let f = validity::creep(&bodies);
    assert!(f.late_median_voxels < 0.02, "{f:?}");
    assert!(f.late_p90_voxels < 0.1, "{f:?}");
    assert!(f.median_voxels < 0.35, "{f:?}");
}

#[test]
fn the_issue_body_holds_still() {
    let b = Body::parse(ISSUE_BODY).unwrap();
    for t in validity::constant_action_travel(&b, 500) {
        assert!(t.total.abs() < 0.3, "{t:?}");
        assert!(t.late.abs() < 0.02, "{t:?}");
    }
}

/// Step after which every corner of `body`, dropped from one voxel height at u = 1, stays slower
/// than 1 mm/s for the rest of 600 steps.
fn steps_to_rest(body: &str) -> usize {
    let mut w = World::with_setup(
        &Body::parse(body).unwrap(),
        &Terrain::Flat,
        &WorldParams::default(),
        &Setup {
            lift: lamarck::world::VOXEL,
            ..Setup::default()
        },
    );
    w.set_actions(&vec![1.0; w.actuator_count()]);
    let mut at_rest_from = 0;
    for t in 1..=600 {
        w.step();
        let fastest = w
            .corner_velocities()
            .iter()
            .map(|v| v[0].hypot(v[1]))
            .fold(0.0f32, f32::max);
        if fastest >= 1e-3 {
            at_rest_from = t + 1;
        }
    }
    at_rest_from
}

#[test]
fn dropped_blocks_come_to_rest() {
    // A rigid 3x3 block (one actuator on top, as every body needs one) and a filled rigid 5x5
    // body; world version 1 never brought either below 1 mm/s (their corners kept vibrating
    // at 2-4 cm/s).
    for body in [
        "00300/01110/01110/01110/00000",
        "11111/11111/11311/11111/11111",
    ] {
        let t = steps_to_rest(body);
        assert!(t <= 200, "{body} came to rest only after step {t}");
    }
    // The bench's mixed filled body has soft voxels, whose slow modes take longer to die out
    // (208 steps measured; docs/WORLD.md).
    let t = steps_to_rest(lamarck::bench::world::FILLED_BODY);
    assert!(
        t <= 300,
        "the mixed 5x5 body came to rest only after step {t}"
    );
}

/// An ignored printing test's size setting: the environment variable `name` if it parses,
/// else `default`.
fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
#[ignore]
fn print_creep() {
    let n = env_or("N", 100);
    let bodies = validity::random_bodies(n, 1010);
    let t = std::time::Instant::now();
    let f = validity::creep(&bodies);
    println!("creep {f:?} in {:.1}s", t.elapsed().as_secs_f64());
    let b = Body::parse(ISSUE_BODY).unwrap();
    for steps in [50, 100, 200, 500] {
        println!(
            "issue body {steps}: {:?}",
            validity::constant_action_travel(&b, steps)
        );
    }
}

#[test]
#[ignore]
fn print_worst_creep() {
    use lamarck::brain::Brain;
    use lamarck::episode::{self, EpisodeSpec};
    use lamarck::terrain::Terrain;
    let n = env_or("N", 100);
    let bodies = validity::random_bodies(n, 1010);
    let mut rows = Vec::new();
    for b in &bodies {
        let biases: Vec<f64> = match std::env::var("BIASES") {
            Ok(v) => v.split(',').map(|x| x.parse().unwrap()).collect(),
            Err(_) => validity::CONSTANT_BIASES.to_vec(),
        };
        for bias in biases {
            let mut brain =
                Brain::decode(&validity::constant_genome(bias), lamarck::brain::INPUTS).unwrap();
            let mut xs = Vec::new();
            let mut vmax = Vec::new();
            let mut obs = |w: &lamarck::world::World| {
                xs.push(w.mean_x() / 0.1);
                let v = w
                    .corner_velocities()
                    .iter()
                    .map(|v| v[0].hypot(v[1]))
                    .fold(0.0f32, f32::max);
                vmax.push(v);
            };
            episode::run(
                b,
                &Terrain::Flat,
                &EpisodeSpec::default(),
                &mut brain,
                Some(&mut obs),
            );
            let d = |t: usize| xs[t] - xs[0];
            rows.push((
                d(500).abs(),
                b.to_string(),
                bias,
                d(50),
                d(100),
                d(250),
                d(500),
                vmax[100],
                vmax[250],
                vmax[500],
            ));
        }
    }
    rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    let over = rows.iter().filter(|r| r.0 > 0.3).count();
    let moving = rows.iter().filter(|r| r.9 > 0.001).count();
    println!(
        "{} episodes: {over} travel > 0.3 voxels, {moving} have a corner faster than 1 mm/s at step 500",
        rows.len()
    );
    let mut late: Vec<f64> = rows.iter().map(|r| (r.6 - r.5).abs()).collect();
    late.sort_by(f64::total_cmp);
    println!(
        "late travel (250..500): median {:.4} p90 {:.4} max {:.4}; {} over 0.05",
        late[late.len() / 2],
        late[late.len() * 9 / 10],
        late[late.len() - 1],
        late.iter().filter(|&&d| d > 0.05).count()
    );
    if std::env::var("SORT_LATE").is_ok() {
        rows.sort_by(|a, b| (b.6 - b.5).abs().total_cmp(&(a.6 - a.5).abs()));
    }
    let top = env_or("TOP", 12);
    for r in rows.iter().take(top) {
        println!(
            "{} bias {:+} d50 {:+.3} d100 {:+.3} d250 {:+.3} d500 {:+.3} vmax100 {:.4} vmax250 {:.4} vmax500 {:.4}",
            r.1, r.2, r.3, r.4, r.5, r.6, r.7, r.8, r.9
        );
    }
}

#[test]
#[ignore]
fn print_settle() {
    use lamarck::terrain::Terrain;
    use lamarck::world::{Setup, World, WorldParams};
    for body in [
        "00300/01110/01110/01110/00000",
        "13241/24132/31423/42314/14243",
        "11111/11111/11311/11111/11111",
    ] {
        let mut w = World::with_setup(
            &Body::parse(body).unwrap(),
            &Terrain::Flat,
            &WorldParams::default(),
            &Setup {
                lift: 0.1,
                ..Setup::default()
            },
        );
        w.set_actions(&vec![1.0; w.actuator_count()]);
        let x0 = w.mean_x();
        let mut line = String::new();
        let mut settled_at = 0;
        for t in 1..=600 {
            w.step();
            let vm = w
                .corner_velocities()
                .iter()
                .map(|v| v[0].hypot(v[1]))
                .fold(0.0f32, f32::max);
            if vm >= 1e-3 {
                settled_at = t + 1;
            }
            if t % 50 == 0 {
                let v = w.corner_velocities();
                let vx = v.iter().map(|v| v[0].abs()).fold(0.0f32, f32::max);
                let vy = v.iter().map(|v| v[1].abs()).fold(0.0f32, f32::max);
                line += &format!(" t{t}: {:.1e}/{:.1e}", vx, vy);
            }
        }
        let depth = w
            .corner_clearances()
            .iter()
            .map(|&c| lamarck::world::BALL_RADIUS - c)
            .fold(f32::MIN, f32::max);
        println!(
            "{body} settled at {settled_at} dx {:+.2e} vox, depth {:.2e} m;{line}",
            (w.mean_x() - x0) / 0.1,
            depth
        );
    }
}

#[test]
#[ignore]
fn print_mirror_landscape() {
    let n = env_or("N", 100);
    let bodies = validity::random_bodies(n, 1011);
    let t = std::time::Instant::now();
    println!("mirror {:?}", validity::mirror(&bodies, 1012));
    println!(
        "landscape {:?} in {:.1}s",
        validity::landscape(&bodies, &[1013, 1014]),
        t.elapsed().as_secs_f64()
    );
}

#[test]
#[ignore]
fn print_trace() {
    use lamarck::brain::Brain;
    use lamarck::episode::{self, EpisodeSpec};
    use lamarck::terrain::Terrain;
    let body = Body::parse(&std::env::var("BODY").unwrap()).unwrap();
    let bias: f64 = std::env::var("BIAS").unwrap().parse().unwrap();
    let mut brain =
        Brain::decode(&validity::constant_genome(bias), lamarck::brain::INPUTS).unwrap();
    let mut t = 0;
    let mut x0 = None;
    let mut obs = |w: &lamarck::world::World| {
        let x = w.mean_x() / 0.1;
        let x0 = *x0.get_or_insert(x);
        if t % 10 == 0 {
            let v = w.corner_velocities();
            let (iv, vm) = v
                .iter()
                .enumerate()
                .map(|(i, v)| (i, v[0].hypot(v[1])))
                .fold((0, 0.0f32), |a, b| if b.1 > a.1 { b } else { a });
            let amin = w.voxel_areas().iter().fold(f32::MAX, |a, &b| a.min(b)) / 0.01;
            let clear = w.corner_clearances();
            let touching = clear
                .iter()
                .filter(|&&c| c < lamarck::world::BALL_RADIUS + 0.002)
                .count();
            println!(
                "t{t:4} dx {:+.4} y {:.4} vmax {vm:.4} at corner {:?} p {:?} amin {amin:.3} touching {touching}",
                x - x0,
                w.mean_y() / 0.1,
                w.corner_grid_points()[iv],
                w.corner_positions()[iv]
            );
        }
        t += 1;
    };
    episode::run(
        &body,
        &Terrain::Flat,
        &EpisodeSpec::default(),
        &mut brain,
        Some(&mut obs),
    );
}

#[test]
#[ignore]
fn print_penetration() {
    use lamarck::terrain::{RuggedProfile, Terrain};
    use lamarck::world::{BALL_RADIUS, VOXEL, World, WorldParams};
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let rugged = Terrain::Rugged(RuggedProfile::random(&mut rng));
    for (terrain, seed) in [(Terrain::Flat, 11u64), (rugged, 13)] {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut worst = 0.0f32;
        let mut min_area = f32::MAX;
        for _ in 0..200 {
            let body = Body::random(&mut rng);
            let mut w = World::new(&body, &terrain, &WorldParams::default());
            let mut actions = vec![1.0; w.actuator_count()];
            for t in 0..500 {
                if t % 5 == 0 {
                    for a in actions.iter_mut() {
                        *a = rng.random_range(0.6..1.6);
                    }
                    w.set_actions(&actions);
                }
                w.step();
                for p in w.corner_positions() {
                    let surface = terrain.height_at((p[0] / VOXEL) as f64) as f32 * VOXEL;
                    worst = worst.max(surface - (p[1] - BALL_RADIUS));
                }
                min_area = w.voxel_areas().into_iter().fold(min_area, f32::min);
            }
        }
        println!(
            "penetration: worst {worst:.5} m, min area {:.3} L^2",
            min_area / (VOXEL * VOXEL)
        );
    }
}

/// Steps the bench's filled body on the bench's rugged profile; run under
/// `valgrind --tool=callgrind` to compare instruction counts per step on a loaded machine.
#[test]
#[ignore]
fn step_filled_body_on_rugged_ground() {
    use lamarck::terrain::{RuggedProfile, Terrain};
    use lamarck::world::{World, WorldParams};
    use rand::RngExt;
    let mut rng = lamarck::seed::rng(lamarck::bench::world::SEED);
    let rugged = Terrain::Rugged(RuggedProfile::random(&mut rng));
    let body = Body::parse(lamarck::bench::world::FILLED_BODY).unwrap();
    let mut w = World::new(&body, &rugged, &WorldParams::default());
    let mut actions = vec![1.0; w.actuator_count()];
    for t in 0..500 {
        if t % 5 == 0 {
            for a in actions.iter_mut() {
                *a = rng.random_range(0.6..1.6);
            }
            w.set_actions(&actions);
        }
        w.step();
    }
    println!("{}", w.mean_x());
}

#[test]
#[ignore]
fn print_bodies() {
    let seed: u64 = std::env::var("SEED").unwrap().parse().unwrap();
    let n: usize = std::env::var("N").unwrap().parse().unwrap();
    for b in validity::random_bodies(n, seed) {
        println!("body {b}");
    }
}

#[test]
fn an_episode_that_blows_up_is_scored_at_its_last_valid_step() {
    use lamarck::brain::Brain;
    use lamarck::episode;
    use lamarck::world::DIVERGED_SPEED;
    let spec = episode::EpisodeSpec::default();
    let body = Body::parse(common::BLOWUP_BODY).unwrap();
    let genome = common::blowup_genome();
    assert_eq!(genome.len(), lamarck::brain::param_count(spec.inputs()));
    let mut brain = Brain::decode(&genome, spec.inputs()).unwrap();
    let (mut seen, mut vmax) = (0usize, 0.0f32);
    let (mut first_x, mut last_x) = (None, 0.0f64);
    let mut observe = |w: &World| {
        seen += 1;
        vmax = vmax.max(w.max_corner_speed());
        first_x.get_or_insert(w.mean_x());
        last_x = w.mean_x();
    };
    let fitness = episode::run(&body, &Terrain::Flat, &spec, &mut brain, Some(&mut observe));
    // Without the stop the episode would run all 500 steps and score the explosion (world
    // version 2 did).
    // tests/common/mod.rs: this genome's episode passes the limit at its 264th step, so the
    // observer sees the built world and the 263 steps before it.
    assert_eq!(
        seen, 264,
        "the episode ended where it diverged ({seen} states seen)"
    );
    assert!(
        vmax <= DIVERGED_SPEED,
        "no diverged state was observed ({vmax} m/s)"
    );
    // Scored at the last state the observer saw (goal +x), not at the diverged one.
    let first_x = first_x.unwrap();
    assert_eq!(
        fitness,
        (last_x - first_x) / lamarck::world::VOXEL as f64,
        "scored at the last valid state"
    );
    assert!(fitness.abs() < 10.0, "a physical state: {fitness}");
}
