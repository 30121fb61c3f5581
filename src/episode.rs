//! One episode: a controller drives a robot for `steps` simulation steps (SPEC §2-3) and the
//! episode's fitness is the goal-signed displacement of the mean corner x, in voxel lengths.
//!
//! The controller is called at every control step (0, 5, 10, ...) and once more after the last
//! step with `last = true`, so a learner (DDPG) can close its final transition; a fixed brain
//! simply ignores that call.

use crate::body::Body;
use crate::brain::Brain;
use crate::terrain::Terrain;
use crate::world::sense::{AreaMode, SenseOptions, TOUCH_TOLERANCE};
use crate::world::{VOXEL, World, WorldParams};
use serde::{Deserialize, Serialize};

/// Which way the robot should walk.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Goal {
    /// +x.
    #[default]
    Right,
    /// -x.
    Left,
}

impl Goal {
    /// +1 for right, -1 for left: the sign of fitness, reward and the direction sensor.
    pub fn sign(self) -> f64 {
        match self {
            Goal::Right => 1.0,
            Goal::Left => -1.0,
        }
    }
}

/// How an episode runs; `Default` gives SPEC's values.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeSpec {
    /// Simulation steps (default 500).
    pub steps: usize,
    /// The controller acts every this many steps and its action is held (default 5).
    pub control_every: usize,
    /// Goal direction.
    pub goal: Goal,
    /// Whether actuators get the direction-sensor input.
    pub sensor: bool,
    /// Physical parameters.
    pub world: WorldParams,
    /// How the sensor inputs are encoded (the paper does not say; the authors' code differs).
    pub sensing: Sensing,
}

/// How the direction sensor encodes the goal. The paper only says "a single input that
/// indicates the goal direction"; lamarck feeds the goal's sign, the authors' code 1 and 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DirectionEncoding {
    /// +1 for +x, -1 for -x (lamarck's default).
    #[default]
    PlusMinusOne,
    /// 1 for +x, 0 for -x (authors' `robot/sensors.py:get_input_from_sensors`).
    OneZero,
}

/// Sensor-encoding choices (scenario section `[sensing]`); `Default` is lamarck's reading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sensing {
    /// Direction-sensor values.
    pub direction_encoding: DirectionEncoding,
    /// Velocity inputs are `tanh(v / velocity_scale)` with v the mean corner velocity in m/s.
    /// 1.0 is lamarck's (SPEC) value; the authors' `tanh(v/10)` in voxels per EvoGym second
    /// is 0.3 m/s in lamarck's units (EvoGym's 500 steps last 1.5 s, lamarck's 5 s).
    pub velocity_scale: f64,
    /// A corner touches the terrain (input 27) when its ball's surface is at most this many
    /// metres from the terrain surface. Lamarck's default is [`TOUCH_TOLERANCE`]
    /// (2 mm); the authors' `robot/touch_sensor_util.py: detect_ground_contact` counts a corner
    /// at most 0.005 voxel (0.5 mm) above the ground. Left out of the canonical text at its
    /// default, so scenarios that set other `[sensing]` fields keep their identity.
    #[serde(skip_serializing_if = "is_default_touch_tolerance")]
    pub touch_tolerance: f64,
    /// How the area inputs measure a voxel; left out of the canonical text at its default.
    #[serde(skip_serializing_if = "is_default_area_mode")]
    pub area_mode: AreaMode,
}

fn is_default_area_mode(v: &AreaMode) -> bool {
    *v == AreaMode::default()
}

fn is_default_touch_tolerance(v: &f64) -> bool {
    *v == TOUCH_TOLERANCE
}

impl Default for Sensing {
    fn default() -> Self {
        Sensing {
            direction_encoding: DirectionEncoding::PlusMinusOne,
            velocity_scale: 1.0,
            touch_tolerance: TOUCH_TOLERANCE,
            area_mode: AreaMode::Shoelace,
        }
    }
}

impl Default for EpisodeSpec {
    fn default() -> Self {
        EpisodeSpec {
            steps: 500,
            control_every: 5,
            goal: Goal::Right,
            sensor: false,
            world: WorldParams::default(),
            sensing: Sensing::default(),
        }
    }
}

impl EpisodeSpec {
    /// Inputs per actuator: 30, or 31 with the sensor.
    pub fn inputs(&self) -> usize {
        if self.sensor {
            crate::brain::INPUTS_WITH_SENSOR
        } else {
            crate::brain::INPUTS
        }
    }

    /// The direction-sensor value handed to [`World::sense`].
    pub fn direction(&self) -> Option<f32> {
        self.sensor.then(|| match self.sensing.direction_encoding {
            DirectionEncoding::PlusMinusOne => self.goal.sign() as f32,
            DirectionEncoding::OneZero => match self.goal {
                Goal::Right => 1.0,
                Goal::Left => 0.0,
            },
        })
    }

    /// The sensing options handed to [`World::sense`].
    pub fn sense_options(&self) -> SenseOptions {
        SenseOptions {
            direction: self.direction(),
            velocity_scale: self.sensing.velocity_scale as f32,
            // The default, `TOUCH_TOLERANCE as f32`, is exactly the 0.002f32 the world used before.
            touch_tolerance: self.sensing.touch_tolerance as f32,
            area_mode: self.sensing.area_mode,
        }
    }
}

/// What a controller sees at a control step.
pub struct ControlStep<'a> {
    /// Simulation step index t.
    pub step: usize,
    /// Inputs of every actuator, `n_act × inputs` row-major.
    pub obs: &'a [f32],
    /// Actuated voxels.
    pub n_act: usize,
    /// Inputs per actuator.
    pub inputs: usize,
    /// Goal-signed displacement of the mean corner x since step 0, in voxel lengths: the
    /// fitness so far, from which DDPG computes its reward.
    pub progress: f64,
    /// True for the call after the last step; its actions are not applied.
    pub last: bool,
}

/// Something that picks actions at control steps.
pub trait Controller {
    /// Writes one action per actuator into `actions` (each in [0.6, 1.6]).
    fn control(&mut self, step: &ControlStep<'_>, actions: &mut [f32]);

    /// If `Some(k)` with `1 ≤ k <` the control period: the controller also wants a reading
    /// ([`Controller::read`]) `k` steps after every control step. DDPG uses it to close a
    /// transition before the next decision (`ddpg.transition_steps`, the authors' code reads
    /// reward and next state after 4 of the 5 steps). Default `None`: no extra reading.
    fn reading_after(&self) -> Option<usize> {
        None
    }

    /// A reading asked for by [`Controller::reading_after`] (`last` is false; no action is
    /// taken).
    fn read(&mut self, _step: &ControlStep<'_>) {}
}

impl Controller for Brain {
    fn control(&mut self, step: &ControlStep<'_>, actions: &mut [f32]) {
        if !step.last {
            self.act(step.obs, actions);
        }
    }
}

/// One episode advanced from outside, a simulation step at a time: what [`run`] drives with a
/// [`Controller`], and what a caller that is itself driven (a gymnasium environment, whose
/// `step` is called by the learner) holds between calls. Progress, divergence and the score
/// are computed here once, so an episode stepped this way scores bit for bit as [`run`] does.
pub struct Episode {
    world: World,
    sense: SenseOptions,
    steps: usize,
    /// The mean corner x as built (step 0), metres.
    x0: f64,
    sign: f64,
    /// The mean x before the step that diverged, once one has.
    diverged_at: Option<f64>,
}

impl Episode {
    /// Builds the world of an episode at step 0.
    pub fn new(body: &Body, terrain: &Terrain, spec: &EpisodeSpec) -> Episode {
        let world = World::new(body, terrain, &spec.world);
        let x0 = world.mean_x();
        Episode {
            world,
            sense: spec.sense_options(),
            steps: spec.steps,
            x0,
            sign: spec.goal.sign(),
            diverged_at: None,
        }
    }

    /// The world (after the last step taken; after a divergence, the diverged state).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Simulation steps taken.
    pub fn step_index(&self) -> usize {
        self.world.step_index()
    }

    /// Whether a step diverged ([`crate::world::DIVERGED_SPEED`]): the episode is then over.
    pub fn diverged(&self) -> bool {
        self.diverged_at.is_some()
    }

    /// Whether the episode is over: every step taken, or one diverged.
    pub fn is_over(&self) -> bool {
        self.diverged() || self.step_index() >= self.steps
    }

    /// Writes every actuator's inputs (SPEC §3) into `obs` (`actuators × inputs`).
    pub fn observe(&self, obs: &mut [f32]) {
        self.world.sense(self.sense, obs);
    }

    /// Sets the actions held from now on (see [`World::set_actions`]).
    pub fn set_actions(&mut self, actions: &[f32]) {
        self.world.set_actions(actions);
    }

    /// Advances one simulation step, unless the episode is over. Returns false when it is
    /// over or this step diverged; a diverged episode is scored at the state before the step.
    pub fn step(&mut self) -> bool {
        if self.is_over() {
            return false;
        }
        let x_before = self.world.mean_x();
        self.world.step();
        if self.world.max_corner_speed() > crate::world::DIVERGED_SPEED {
            self.diverged_at = Some(x_before);
            return false;
        }
        true
    }

    /// Goal-signed displacement of the mean corner x since step 0, in voxel lengths: the
    /// fitness so far, and the episode's fitness once it is over.
    pub fn progress(&self) -> f64 {
        let x = self.diverged_at.unwrap_or_else(|| self.world.mean_x());
        (x - self.x0) / VOXEL as f64 * self.sign
    }
}

/// Runs one episode and returns its fitness. `observer`, if given, sees the world after
/// building and after every simulation step (rendering uses it). An episode whose simulation
/// diverges (a corner faster than [`crate::world::DIVERGED_SPEED`]) ends there: it is scored
/// at the state before the diverging step, which the observer saw last, so that a numerical
/// explosion is never selected as a gait.
pub fn run(
    body: &Body,
    terrain: &Terrain,
    spec: &EpisodeSpec,
    controller: &mut dyn Controller,
    mut observer: Option<&mut dyn FnMut(&World)>,
) -> f64 {
    let mut episode = Episode::new(body, terrain, spec);
    let n_act = episode.world().actuator_count();
    let inputs = spec.inputs();
    let mut obs = vec![0.0f32; n_act * inputs];
    let mut actions = vec![1.0f32; n_act];
    if let Some(o) = observer.as_mut() {
        o(episode.world());
    }
    let reading = controller
        .reading_after()
        .filter(|&k| (1..spec.control_every).contains(&k));
    for t in 0..spec.steps {
        if t % spec.control_every == 0 {
            episode.observe(&mut obs);
            let view = ControlStep {
                step: t,
                obs: &obs,
                n_act,
                inputs,
                progress: episode.progress(),
                last: false,
            };
            controller.control(&view, &mut actions);
            episode.set_actions(&actions);
        }
        if !episode.step() {
            break;
        }
        if let Some(o) = observer.as_mut() {
            o(episode.world());
        }
        if let Some(k) = reading
            && (t + 1) % spec.control_every == k
        {
            episode.observe(&mut obs);
            controller.read(&ControlStep {
                step: t + 1,
                obs: &obs,
                n_act,
                inputs,
                progress: episode.progress(),
                last: false,
            });
        }
    }
    // A diverged world is not sensed: the last call sees the last valid observation.
    if !episode.diverged() {
        episode.observe(&mut obs);
    }
    let fitness = episode.progress();
    let view = ControlStep {
        step: spec.steps,
        obs: &obs,
        n_act,
        inputs,
        progress: fitness,
        last: true,
    };
    controller.control(&view, &mut actions);
    fitness
}

/// Fitness of a fixed genome: decodes it and runs one episode.
pub fn evaluate_genome(
    body: &Body,
    terrain: &Terrain,
    spec: &EpisodeSpec,
    genome: &[f64],
) -> Result<f64, crate::brain::GenomeError> {
    let mut brain = Brain::decode(genome, spec.inputs())?;
    Ok(run(body, terrain, spec, &mut brain, None))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Placement;

    /// Every actuator at 0.6 or 1.6, switching every 25 steps.
    struct Square;

    impl Controller for Square {
        fn control(&mut self, step: &ControlStep<'_>, actions: &mut [f32]) {
            let u = if (step.step / 25).is_multiple_of(2) {
                1.6
            } else {
                0.6
            };
            actions.fill(u);
        }
    }

    #[test]
    fn an_episode_stepped_from_outside_scores_as_run_does() {
        // The brain's own loop (act every 5 steps, hold) written against `Episode`, as a
        // gymnasium environment drives it: the same fitness, bit for bit, on both terrains.
        let body = Body::parse("00000/00000/03330/01010/01010").unwrap();
        let spec = EpisodeSpec {
            steps: 120,
            sensor: true,
            goal: Goal::Left,
            ..EpisodeSpec::default()
        };
        let mut rng = crate::seed::rng(7);
        let genome = crate::evolve::inheritance::random_genome(
            crate::brain::param_count(spec.inputs()),
            &mut rng,
        );
        let brain = Brain::decode(&genome, spec.inputs()).unwrap();
        let rugged = Terrain::Rugged(crate::terrain::RuggedProfile::random(&mut rng));
        for terrain in [Terrain::Flat, rugged] {
            let mut ep = Episode::new(&body, &terrain, &spec);
            let n = ep.world().actuator_count();
            let (mut obs, mut actions) = (vec![0.0; n * spec.inputs()], vec![0.0; n]);
            while !ep.is_over() {
                if ep.step_index().is_multiple_of(spec.control_every) {
                    ep.observe(&mut obs);
                    brain.act(&obs, &mut actions);
                    ep.set_actions(&actions);
                }
                ep.step();
            }
            assert_eq!(ep.step_index(), 120);
            assert!(!ep.step(), "an episode that is over takes no step");
            assert_eq!(ep.step_index(), 120);
            let fitness = evaluate_genome(&body, &terrain, &spec, &genome).unwrap();
            assert_eq!(ep.progress().to_bits(), fitness.to_bits(), "{terrain:?}");
        }
    }

    #[test]
    fn under_grid_placement_the_fall_is_part_of_the_fitness_from_step_0() {
        // Two empty bottom rows: under grid the body starts 2 voxels up and falls.
        let body = Body::parse("03330/01010/01010/00000/00000").unwrap();
        for (placement, start_gap) in [(Placement::Bbox, 0.0), (Placement::Grid, 2.0)] {
            let spec = EpisodeSpec {
                steps: 120,
                world: WorldParams {
                    placement,
                    ..WorldParams::default()
                },
                ..EpisodeSpec::default()
            };
            let mut xs = Vec::new();
            let mut gaps = Vec::new();
            let mut watch = |w: &World| {
                xs.push(w.mean_x());
                let low = w
                    .corner_clearances()
                    .iter()
                    .fold(f32::INFINITY, |a, &b| a.min(b));
                gaps.push((low - crate::world::BALL_RADIUS) / VOXEL);
            };
            let fitness = run(&body, &Terrain::Flat, &spec, &mut Square, Some(&mut watch));
            assert!(
                (gaps[0] - start_gap).abs() < 1e-4,
                "{placement:?}: {}",
                gaps[0]
            );
            // Landed well before the end (touched the ground by step 60; in world 4 the square
            // gait then hops, so a corner is not on the ground at every step).
            let landed = gaps[..=60]
                .iter()
                .fold(f32::INFINITY, |a, &g| a.min(g.abs()));
            assert!(landed < 0.05, "{placement:?}: {landed}");
            // Fitness is the mean-x displacement from the world as built (step 0), as the
            // authors' `calculate_objective_value` measures it, fall included.
            assert_eq!(fitness, (xs[xs.len() - 1] - xs[0]) / VOXEL as f64);
        }
    }
}
