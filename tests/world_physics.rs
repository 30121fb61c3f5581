//! Physical behaviour of the soft-voxel world (SPEC §2-3): free fall, stiffness, actuation,
//! stability under random actions, touch and the other senses, mirror symmetry, determinism.

use lamarck::body::Body;
use lamarck::brain::INPUTS;
use lamarck::episode::{self, ControlStep, Controller, EpisodeSpec, Goal};
use lamarck::terrain::{RuggedProfile, Terrain};
use lamarck::world::{BALL_RADIUS, GRAVITY, Setup, VOXEL, World, WorldParams};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const L2: f32 = VOXEL * VOXEL;

/// How far a ball may sink into the terrain (its radius is 10 mm): what the contact parameters (120 Hz, allowed error
/// 0.5 mm, prediction distance 5 mm) hold it to under random actions, with a margin. Measured
/// worst over 200 random bodies per terrain: see docs/WORLD.md.
const MAX_PENETRATION: f32 = 0.005;

fn world(body: &str, terrain: &Terrain, setup: Setup) -> World {
    World::with_setup(
        &Body::parse(body).unwrap(),
        terrain,
        &WorldParams::default(),
        &setup,
    )
}

fn min_corner_y(w: &World) -> f32 {
    w.corner_positions()
        .iter()
        .map(|p| p[1])
        .fold(f32::INFINITY, f32::min)
}

#[test]
fn free_fall_matches_half_g_t_squared_within_2_percent() {
    // A valid body dropped from 1 m: it falls freely (no contact) for the first 0.3 s.
    let mut w = world(
        "00000/00000/11311/00000/00000",
        &Terrain::Flat,
        Setup {
            lift: 1.0,
            ..Setup::default()
        },
    );
    let y0 = w.mean_y();
    for _ in 0..30 {
        w.step();
    }
    let fallen = (y0 - w.mean_y()) as f32;
    let t = 0.3f32;
    let expected = 0.5 * GRAVITY * t * t;
    assert!(
        (fallen - expected).abs() < 0.02 * expected,
        "fell {fallen} m in 0.3 s, expected {expected} m"
    );
    assert!(min_corner_y(&w) > 0.5, "still in the air");
}

#[test]
fn rigid_3x3_block_at_rest_keeps_areas_within_3_percent() {
    // A 3x3 rigid block with one actuator on top (bodies need one), held at u = 1.
    let mut w = world(
        "00300/01110/01110/01110/00000",
        &Terrain::Flat,
        Setup::default(),
    );
    w.set_actions(&[1.0]);
    let mut worst = 0.0f32;
    for t in 0..200 {
        w.step();
        if t >= 20 {
            for r in 1..4 {
                for c in 1..4 {
                    let a = w.voxel_area(r, c).unwrap() / L2;
                    worst = worst.max((a - 1.0).abs());
                }
            }
        }
    }
    assert!(worst < 0.03, "a rigid voxel's area deviated by {worst}");
}

fn actuator_width(w: &World, row: usize, col: usize) -> f32 {
    // Mean length of the voxel's top and bottom edges.
    let pts = w.corner_positions();
    let grid = w.corner_grid_points();
    let at = |r: usize, c: usize| pts[grid.iter().position(|&g| g == (r, c)).unwrap()];
    let len = |a: [f32; 2], b: [f32; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    (len(at(row, col), at(row, col + 1)) + len(at(row + 1, col), at(row + 1, col + 1))) / 2.0
}

#[test]
fn unloaded_horizontal_actuator_reaches_its_target_width_within_10_steps() {
    for u in [1.5f32, 0.6] {
        // No gravity: the actuator in the middle of a row of soft voxels is unloaded.
        let mut w = world(
            "00000/00000/22322/00000/00000",
            &Terrain::Flat,
            Setup {
                gravity: 0.0,
                lift: 0.5,
                ..Setup::default()
            },
        );
        w.set_actions(&[u]);
        for _ in 0..10 {
            w.step();
        }
        let width = actuator_width(&w, 2, 2) / VOXEL;
        assert!(
            (width - u).abs() < 0.05 * u,
            "at u = {u} the width is {width} L after 10 steps"
        );
    }
}

fn tip_sag(body: &str) -> f32 {
    let mut w = world(
        body,
        &Terrain::Flat,
        Setup {
            lift: 0.5,
            pin_left: true,
            ..Setup::default()
        },
    );
    w.set_actions(&[1.0]);
    let grid = w.corner_grid_points().to_vec();
    let tip: Vec<usize> = (0..grid.len()).filter(|&i| grid[i].1 == 5).collect();
    let y0: f32 = tip.iter().map(|&i| w.corner_positions()[i][1]).sum::<f32>();
    for _ in 0..300 {
        w.step();
    }
    let y1: f32 = tip.iter().map(|&i| w.corner_positions()[i][1]).sum::<f32>();
    (y0 - y1) / tip.len() as f32
}

#[test]
fn soft_beam_held_at_one_end_sags_more_than_rigid() {
    // The free end is an actuator (held at u = 1) since a body needs one.
    let soft = tip_sag("00000/00000/22223/00000/00000");
    let rigid = tip_sag("00000/00000/11113/00000/00000");
    assert!(
        rigid > 0.0,
        "gravity bends the rigid beam a little: {rigid}"
    );
    assert!(
        soft > 1.5 * rigid,
        "soft tip sag {soft} m, rigid tip sag {rigid} m"
    );
}

/// Drives `n` random bodies with random actions and checks every step.
fn stability(terrain: &Terrain, n: usize, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for b in 0..n {
        let body = Body::random(&mut rng);
        let mut w = World::new(&body, terrain, &WorldParams::default());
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
                assert!(
                    p[0].is_finite() && p[1].is_finite(),
                    "body {b} {body}: corner at {p:?} at step {t}"
                );
                // Independent of the world's own geometry: the terrain's surface height.
                let surface = terrain.height_at((p[0] / VOXEL) as f64) as f32 * VOXEL;
                let depth = surface - (p[1] - BALL_RADIUS);
                assert!(
                    depth <= MAX_PENETRATION,
                    "body {b} {body}: a ball is {depth} m below the surface at step {t}"
                );
            }
            for (i, a) in w.voxel_areas().into_iter().enumerate() {
                assert!(
                    a > 0.0,
                    "body {b} {body}: voxel {i} inverted (area {a}) at step {t}"
                );
            }
        }
    }
}

#[test]
fn two_hundred_random_bodies_under_random_actions_stay_sound_on_flat_ground() {
    stability(&Terrain::Flat, 200, 11);
}

#[test]
fn two_hundred_random_bodies_under_random_actions_stay_sound_on_rugged_ground() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let terrain = Terrain::Rugged(RuggedProfile::random(&mut rng));
    stability(&terrain, 200, 13);
}

#[test]
fn touch_is_one_on_the_ground_and_zero_in_the_air() {
    let body = "00000/00000/00000/11311/11111";
    let mut grounded = world(body, &Terrain::Flat, Setup::default());
    for _ in 0..50 {
        grounded.step();
    }
    assert_eq!(grounded.voxel_touches(4, 2), Some(true));
    assert_eq!(
        grounded.voxel_touches(3, 2),
        Some(false),
        "top row is off the ground"
    );
    let mut obs = vec![0.0; INPUTS];
    grounded.sense(EpisodeSpec::default().sense_options(), &mut obs);
    // The actuator sits in row 3, one voxel above the ground row.
    assert_eq!(obs[27], 0.0);
    let mut low = world(
        "00000/00000/00000/00000/11311",
        &Terrain::Flat,
        Setup::default(),
    );
    low.step();
    low.sense(EpisodeSpec::default().sense_options(), &mut obs);
    assert_eq!(obs[27], 1.0);
    let mut air = world(
        "00000/00000/00000/00000/11311",
        &Terrain::Flat,
        Setup {
            lift: 0.5,
            ..Setup::default()
        },
    );
    air.step();
    air.sense(EpisodeSpec::default().sense_options(), &mut obs);
    assert_eq!(obs[27], 0.0);
}

#[test]
fn inputs_match_a_hand_computation_at_rest() {
    // A plus-shaped body: horizontal actuator at (2,2) with rigid voxels above, below, left
    // and right; corners of its Moore neighbourhood are empty. A second actuator (vertical)
    // at (4,2) sits on the ground, below the bottom arm.
    let w0 = world(
        "00000/00100/01310/00100/00400",
        &Terrain::Flat,
        Setup::default(),
    );
    let mut obs = vec![0.0; 2 * INPUTS];
    w0.sense(EpisodeSpec::default().sense_options(), &mut obs);
    let expect_areas_0 = [0., 1., 0., 1., 1., 1., 0., 1., 0.];
    let expect_areas_1 = [0., 1., 0., 0., 1., 0., 0., 0., 0.];
    for (a, expect) in [(0, expect_areas_0), (1, expect_areas_1)] {
        let o = &obs[a * INPUTS..(a + 1) * INPUTS];
        for k in 0..9 {
            assert!(
                (o[k] - expect[k]).abs() < 1e-4,
                "actuator {a} input {k}: {}",
                o[k]
            );
        }
        assert!(o[9..27].iter().all(|&v| v == 0.0), "at rest at t = 0");
        assert_eq!(
            o[27],
            if a == 1 { 1.0 } else { 0.0 },
            "touch of actuator {a}"
        );
        assert_eq!(o[28], 0.0, "sin 0");
        assert_eq!(o[29], 1.0, "cos 0");
    }
    // With the sensor the direction comes first, then the clock.
    let mut obs31 = vec![0.0; 2 * 31];
    // The sensor's value for a goal at -x is -1 (lamarck's encoding).
    let left = EpisodeSpec {
        sensor: true,
        goal: Goal::Left,
        ..EpisodeSpec::default()
    };
    w0.sense(left.sense_options(), &mut obs31);
    assert_eq!(obs31[28], -1.0);
    assert_eq!(obs31[29], 0.0);
    assert_eq!(obs31[30], 1.0);

    // After 5 steps at rest: the clock reads θ = 2π·5/25, areas stay ≈ 1, velocities small.
    let mut w = world(
        "00000/00100/01310/00100/00400",
        &Terrain::Flat,
        Setup::default(),
    );
    w.set_actions(&[1.0, 1.0]);
    for _ in 0..5 {
        w.step();
    }
    w.sense(EpisodeSpec::default().sense_options(), &mut obs);
    let theta = 2.0 * std::f32::consts::PI * 5.0 / 25.0;
    for a in 0..2 {
        let o = &obs[a * INPUTS..(a + 1) * INPUTS];
        assert!((o[28] - theta.sin()).abs() < 1e-6);
        assert!((o[29] - theta.cos()).abs() < 1e-6);
        let expect = if a == 0 {
            expect_areas_0
        } else {
            expect_areas_1
        };
        for k in 0..9 {
            assert!(
                (o[k] - expect[k]).abs() < 0.05,
                "actuator {a} area {k}: {}",
                o[k]
            );
        }
        // Velocity inputs are tanh of the mean corner velocity of each neighbour.
        let vel = w.corner_velocities();
        let grid = w.corner_grid_points();
        let (r, c) = [(2usize, 2usize), (4, 2)][a];
        for k in 0..9 {
            let (nr, nc) = (
                r as isize + k as isize / 3 - 1,
                c as isize + k as isize % 3 - 1,
            );
            if expect[k] == 0.0 || nr > 4 {
                continue;
            }
            let (nr, nc) = (nr as usize, nc as usize);
            let mut mean = [0.0f32; 2];
            for (pr, pc) in [(nr, nc), (nr, nc + 1), (nr + 1, nc + 1), (nr + 1, nc)] {
                let i = grid.iter().position(|&g| g == (pr, pc)).unwrap();
                mean[0] += vel[i][0] / 4.0;
                mean[1] += vel[i][1] / 4.0;
            }
            assert!((o[9 + 2 * k] - mean[0].tanh()).abs() < 1e-5);
            assert!((o[10 + 2 * k] - mean[1].tanh()).abs() < 1e-5);
        }
        // Velocity inputs of empty neighbours are exactly zero.
        for k in 0..9 {
            if expect[k] == 0.0 {
                assert_eq!(o[9 + 2 * k], 0.0);
                assert_eq!(o[10 + 2 * k], 0.0);
            }
        }
    }
    assert_eq!(obs[27], 0.0);
    assert_eq!(obs[INPUTS + 27], 1.0);
}

/// Replays a fixed action table, mapping actuators of the original body to the mirrored one.
struct OpenLoop {
    /// actions[control index][actuator] for the original body.
    table: Vec<Vec<f32>>,
    /// For each actuator of the driven body, the index of its counterpart in the table.
    map: Vec<usize>,
    i: usize,
}

impl Controller for OpenLoop {
    fn control(&mut self, step: &ControlStep<'_>, actions: &mut [f32]) {
        if step.last {
            return;
        }
        let row = &self.table[self.i % self.table.len()];
        for (a, &m) in actions.iter_mut().zip(&self.map) {
            *a = row[m];
        }
        self.i += 1;
    }
}

fn open_loop(body: &Body, table: &[Vec<f32>], original: &Body, mirrored: bool) -> OpenLoop {
    // The mirrored body's actuator at (r, c) is the original's at (r, 4 - c).
    let orig = original.actuators();
    let map = body
        .actuators()
        .iter()
        .map(|&(r, c)| {
            let target = if mirrored { (r, 4 - c) } else { (r, c) };
            orig.iter().position(|&p| p == target).unwrap()
        })
        .collect();
    OpenLoop {
        table: table.to_vec(),
        map,
        i: 0,
    }
}

#[test]
fn a_mirrored_body_with_mirrored_actions_walks_the_other_way() {
    // Rapier solves constraints sequentially; the world inserts springs in a mirror-symmetric
    // order so that a body and its mirror image are solved alike, but legged contact dynamics
    // amplify what asymmetry is left: over random clock-only gaits the mirrored distance differs
    // by a median of 0.6 % and a 90th percentile of 18 %
    // (`mirror_images_walk_alike_over_many_bodies`). This pins one steady, non-chaotic gait:
    // with period 16 control steps, phase shifts of 1.0, 1.05 and 1.1 rad all mirror within
    // 1 % and travel 1.6-2.1 voxels in world version 4. (World version 1 pinned period 4 and
    // shift 1 rad, a gait that moved mostly by creep; versions 2-3 period 12 and 0.55 rad, which
    // travels 0.44 voxels in version 4.)
    let body = Body::parse("00000/00000/31110/41011/40001").unwrap();
    let mirror = body.mirror();
    let n_act = body.actuators().len();
    // A periodic gait: each actuator a sine shifted by 1.05 rad, period 16 control steps.
    let table: Vec<Vec<f32>> = (0..16)
        .map(|k| {
            (0..n_act)
                .map(|a| {
                    1.1 + 0.5 * (k as f32 * std::f32::consts::TAU / 16.0 + 1.05 * a as f32).sin()
                })
                .collect()
        })
        .collect();
    let spec = EpisodeSpec::default();
    let f = episode::run(
        &body,
        &Terrain::Flat,
        &spec,
        &mut open_loop(&body, &table, &body, false),
        None,
    );
    let g = episode::run(
        &mirror,
        &Terrain::Flat,
        &spec,
        &mut open_loop(&mirror, &table, &body, true),
        None,
    );
    // Measured: −1.6146 and +1.6151 voxels (0.03 % apart); the bounds are the comment's above.
    assert!(f.abs() > 1.5, "the gait moves the body: {f} voxel lengths");
    assert!(
        (f + g).abs() < 0.01 * f.abs(),
        "original moved {f}, mirror moved {g} voxel lengths"
    );
    // Fitness negates with the goal for the same actions.
    let left = EpisodeSpec {
        goal: Goal::Left,
        ..EpisodeSpec::default()
    };
    let fl = episode::run(
        &body,
        &Terrain::Flat,
        &left,
        &mut open_loop(&body, &table, &body, false),
        None,
    );
    assert_eq!(fl, -f);
}

#[test]
fn mirror_images_walk_alike_over_many_bodies() {
    // 60 random bodies, each with a random clock-only controller, against their mirror images
    // with the goal mirrored (docs/WORLD.md: over 100 other bodies the median relative
    // difference is 0.6 % and the 90th percentile 18 %). Here: median 0.04 % and p90 15 % over
    // 23 moving episodes; with springs inserted row-major (left side first) they were 17 % and
    // 87 %, which these bounds reject.
    let bodies = lamarck::bench::validity::random_bodies(60, 2719);
    let f = lamarck::bench::validity::mirror(&bodies, 2720);
    assert!(f.episodes >= 15, "too few moving episodes: {f:?}");
    assert!(f.median_rel < 0.05, "{f:?}");
    assert!(f.p90_rel < 0.5, "{f:?}");
}

#[test]
fn episodes_are_bit_identical_alone_and_alongside_other_threads() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let body = Body::random(&mut rng);
    let terrain = Terrain::Rugged(RuggedProfile::random(&mut rng));
    let genome: Vec<f64> = (0..lamarck::brain::param_count(INPUTS))
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let spec = EpisodeSpec::default();
    let a = episode::evaluate_genome(&body, &terrain, &spec, &genome).unwrap();
    let b = episode::evaluate_genome(&body, &terrain, &spec, &genome).unwrap();
    assert_eq!(a.to_bits(), b.to_bits());
    let other = std::thread::spawn({
        let terrain = terrain.clone();
        move || {
            let mut rng = ChaCha8Rng::seed_from_u64(99);
            let mut s = 0.0;
            for _ in 0..4 {
                let body = Body::random(&mut rng);
                let g: Vec<f64> = (0..lamarck::brain::param_count(INPUTS))
                    .map(|_| rng.random_range(-1.0..1.0))
                    .collect();
                s +=
                    episode::evaluate_genome(&body, &terrain, &EpisodeSpec::default(), &g).unwrap();
            }
            s
        }
    });
    let c = episode::evaluate_genome(&body, &terrain, &spec, &genome).unwrap();
    let _ = other.join().unwrap();
    assert_eq!(a.to_bits(), c.to_bits());
}
