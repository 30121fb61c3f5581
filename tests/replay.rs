//! `lamarck replay` and `lamarck fixed-robots` on databases of the tiny scenario (40-step
//! episodes): stored trials re-simulate to their stored fitness bit for bit, the GIF decodes
//! to the expected frames, a tampered fitness is reported, and without the sensor a fixed
//! robot's fitness towards −x is exactly minus its fitness towards +x.

use lamarck::ids::{robot_id, split_robot_id};
use lamarck::learn::TrialKind;
use lamarck::report::{FixedConfig, ReplayConfig, ReplayOutput, TrialChoice, fixed_robots, replay};
use lamarck::store::Store;
use std::path::{Path, PathBuf};

use crate::common;
use common::{TINY, rt, run, stdout_ok};

/// Tiny's episodes: 40 steps, control every 5.
const STEPS: usize = 40;

/// Runs one task of the tiny scenario (0: bo-lamarckian-rugged-c10, 1:
/// bo-darwinian-bidirectional, 2: rl-lamarckian-bidirectional-sensor) into `dir/NAME`.
fn tiny_task(dir: &Path, task: usize) -> PathBuf {
    let db = dir.join(format!("task{task}.db"));
    stdout_ok(&[
        "run",
        TINY,
        "--db",
        db.to_str().unwrap(),
        "--threads",
        "2",
        "--task-index",
        &task.to_string(),
    ]);
    db
}

/// (index, kind, fitness) of a stored robot's trials.
fn trials(db: &Path, robot: i64) -> Vec<(u32, TrialKind, f64)> {
    let (run, g, _) = split_robot_id(robot).unwrap();
    rt().block_on(async {
        let s = Store::open_read_only(db).await.unwrap();
        let r = s.robots(run, g).await.unwrap();
        let r = r.iter().find(|r| r.robot.id == robot).unwrap();
        r.trials
            .iter()
            .map(|t| (t.trial.idx, t.trial.kind, t.trial.fitness))
            .collect()
    })
}

fn gif_frames(path: &Path) -> (usize, (u16, u16), Vec<u16>) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts.read_info(std::fs::File::open(path).unwrap()).unwrap();
    let size = (d.width(), d.height());
    let mut delays = Vec::new();
    while let Some(f) = d.read_next_frame().unwrap() {
        delays.push(f.delay);
    }
    (delays.len(), size, delays)
}

#[test]
fn a_stored_bo_trial_replays_to_its_fitness_and_renders_a_gif_of_every_fifth_step() {
    let dir = tempfile::tempdir().unwrap();
    let db = tiny_task(dir.path(), 0);
    // A Lamarckian offspring: trial 0 is inherited, later ones suggested.
    let robot = robot_id(1, 1, 2);
    let stored = trials(&db, robot);
    assert_eq!(stored[0].1, TrialKind::Inherited);
    let suggested = stored
        .iter()
        .find(|t| t.1 == TrialKind::Suggested)
        .expect("BO suggests after the inherited trials");
    let gif = dir.path().join("robot.gif");
    let s = rt()
        .block_on(replay(&ReplayConfig {
            db: db.clone(),
            robot,
            trial: TrialChoice::Index(suggested.0),
            output: ReplayOutput::Gif(gif.clone()),
            every: None,
            size: (480, 270),
        }))
        .unwrap();
    assert_eq!(s.stored_fitness.to_bits(), suggested.2.to_bits());
    assert_eq!(s.replayed_fitness.to_bits(), suggested.2.to_bits());
    assert_eq!((s.every, s.frames), (5, STEPS / 5 + 1));
    let (n, size, delays) = gif_frames(&gif);
    assert_eq!(n, STEPS / 5 + 1, "frames at steps 0, 5, ..., 40");
    assert_eq!(size, (480, 270));
    assert!(
        delays.iter().all(|&d| d == 5),
        "5 steps of 10 ms: {delays:?}"
    );

    // The CLI: the best trial as an animated SVG, and a frame every 3 steps as PNGs.
    let svg = dir.path().join("robot.svg");
    let id = robot.to_string();
    let text = stdout_ok(&[
        "replay",
        "--db",
        db.to_str().unwrap(),
        "--robot",
        &id,
        "--best",
        "--out",
        svg.to_str().unwrap(),
    ]);
    let best = stored.iter().map(|t| t.2).fold(f64::NEG_INFINITY, f64::max);
    assert!(
        text.contains(&format!(
            "stored fitness {best:?}, replayed fitness {best:?}"
        )),
        "{text}"
    );
    let svg = std::fs::read_to_string(svg).unwrap();
    assert!(
        svg.contains("<animate attributeName=\"points\"") && svg.contains("horizontal actuator")
    );
    let frames = dir.path().join("frames");
    stdout_ok(&[
        "replay",
        "--db",
        db.to_str().unwrap(),
        "--robot",
        &id,
        "--trial",
        "0",
        "--every",
        "3",
        "--frames",
        frames.to_str().unwrap(),
    ]);
    let pngs = std::fs::read_dir(&frames).unwrap().count();
    assert_eq!(pngs, 15, "steps 0, 3, ..., 39 and 40");
    // At most the episode's steps: more would draw the first and last frame only.
    let args = |every: &'static str, out: &Path| {
        run(&[
            "replay",
            "--db",
            common::s(&db),
            "--robot",
            &id,
            "--trial",
            "0",
            "--every",
            every,
            "--out",
            common::s(out),
        ])
    };
    let out = args("40", &dir.path().join("ok.svg"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let too_far = dir.path().join("far.svg");
    let out = args("41", &too_far);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--every 41 is more than the episode's 40"),
        "{err}"
    );
    assert!(!too_far.exists());
}

#[test]
fn rl_learning_episodes_replay_exactly_from_the_robots_seed() {
    let dir = tempfile::tempdir().unwrap();
    let db = tiny_task(dir.path(), 2);
    let robot = robot_id(3, 1, 0);
    let stored = trials(&db, robot);
    assert_eq!(stored.len(), 3, "tiny: 3 DDPG episodes");
    // Episode 1 learns (after re-running episode 0); episode 2 is the final plain re-run.
    for t in [1, 2] {
        let s = rt()
            .block_on(replay(&ReplayConfig {
                db: db.clone(),
                robot,
                trial: TrialChoice::Index(t),
                output: ReplayOutput::Gif(dir.path().join(format!("rl{t}.gif"))),
                every: Some(10),
                size: (320, 180),
            }))
            .unwrap();
        assert_eq!(
            s.replayed_fitness.to_bits(),
            stored[t as usize].2.to_bits(),
            "trial {t}"
        );
        assert_eq!(s.frames, STEPS / 10 + 1);
        assert!(
            s.method.contains(if t == 1 {
                "learning"
            } else {
                "without learning"
            }),
            "{}",
            s.method
        );
    }
}

#[test]
fn a_fitness_that_does_not_replay_is_an_error_with_exit_code_1() {
    let dir = tempfile::tempdir().unwrap();
    let db = tiny_task(dir.path(), 0);
    let robot = robot_id(1, 0, 1);
    let trial = lamarck::ids::trial_id(robot, 0);
    rt().block_on(async {
        let pool = sqlx::SqlitePool::connect(&format!("sqlite://{}", db.display()))
            .await
            .unwrap();
        sqlx::query("UPDATE trials SET fitness = fitness + 0.25 WHERE id = ?")
            .bind(trial)
            .execute(&pool)
            .await
            .unwrap();
        pool.close().await;
    });
    let gif = dir.path().join("x.gif");
    let out = run(&[
        "replay",
        "--db",
        db.to_str().unwrap(),
        "--robot",
        &robot.to_string(),
        "--trial",
        "0",
        "--out",
        gif.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("re-simulation gave fitness") && err.contains("is stored"),
        "{err}"
    );
    assert!(
        !gif.exists(),
        "nothing is rendered from a trial that does not replay"
    );
    // A robot that does not exist is a usage error naming it.
    let out = run(&[
        "replay",
        "--db",
        db.to_str().unwrap(),
        "--robot",
        "12345",
        "--out",
        gif.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no robot with id 12345"));
}

#[test]
fn fixed_robots_without_the_sensor_move_left_exactly_as_far_as_right() {
    let dir = tempfile::tempdir().unwrap();
    let db = tiny_task(dir.path(), 1);
    let out = dir.path().join("fixed");
    let s = rt()
        .block_on(fixed_robots(&FixedConfig {
            db,
            bodies: 2,
            genomes: 3,
            seed: 11,
            condition: None,
            out: out.clone(),
            threads: 2,
        }))
        .unwrap();
    assert_eq!(s.steps, STEPS, "episode length from the stored scenario");
    assert_eq!(s.bodies.len(), 2);
    assert_ne!(s.bodies[0].body, s.bodies[1].body, "distinct bodies");
    assert!(s.bodies[0].fitness >= s.bodies[1].fitness, "best first");
    assert!(
        s.bodies.iter().all(|b| b.generation == 2),
        "tiny's last generation"
    );
    assert_eq!(s.pairs.len(), 2 * 3 * 2);
    let without: Vec<_> = s.pairs.iter().filter(|p| !p.sensor).collect();
    assert_eq!(without.len(), 6);
    for p in &without {
        assert_eq!(p.left.to_bits(), (-p.right).to_bits(), "{p:?}");
        assert_ne!(p.right, 0.0, "the robot moved");
    }
    assert_eq!(s.mirrored(), 6);
    // With the sensor the brain knows the goal, so the two directions decouple: not every
    // pair mirrors, and across pairs fitness(-x) is not minus fitness(+x) (correlation above
    // -1; exactly -1 would mean the sensor changed nothing).
    let with: Vec<_> = s.pairs.iter().filter(|p| p.sensor).collect();
    assert_eq!(with.len(), 6);
    let mirrored = with
        .iter()
        .filter(|p| p.left.to_bits() == (-p.right).to_bits())
        .count();
    assert!(mirrored < with.len(), "every sensor pair mirrors: {with:?}");
    let r = s.correlation(true);
    println!("with the sensor: {mirrored} of 6 pairs mirror, correlation {r:.3}");
    assert!(r > -0.999, "correlation {r}: {with:?}");
    assert!(
        (s.correlation(false) + 1.0).abs() < 1e-12,
        "mirrors correlate at -1"
    );
    assert_eq!(
        s.towards_both(false),
        0,
        "a mirroring pair moves one way only"
    );
    let both = with
        .iter()
        .filter(|p| p.right > 0.0 && p.left > 0.0)
        .count();
    assert_eq!(s.towards_both(true), both);
    let text = s.to_string();
    assert!(
        text.contains(&format!(
            "with sensor: correlation of fitness(goal +x) and fitness(goal -x) {r:.2}; {both} pairs"
        )),
        "{text}"
    );
    let csv = std::fs::read_to_string(out.join("fixed-robots.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 12);
    assert!(out.join("fixed-robots.svg").exists() && out.join("fixed-robots.png").exists());
    // Asking for more distinct bodies than exist is a usage error.
    let cli = run(&[
        "fixed-robots",
        "--db",
        dir.path().join("task1.db").to_str().unwrap(),
        "--bodies",
        "500",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(cli.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&cli.stderr).contains("distinct bodies"));
}
