//! The world stepped from Python, one control step per call: the engine of the gymnasium
//! environments `lamarck/Walker-v0` (`Walker`) and its vectorised form (`VecWalker`, N
//! robots stepped in Rust threads per call). Both drive [`lamarck::episode::Episode`], so an
//! episode scores here bit for bit as `evaluate` scores it when given the same actions.

use crate::args;
use crate::episodes::{parallel_map, robot};
use lamarck::body::Body;
use lamarck::brain::{ACTION_MAX, ACTION_MIN};
use lamarck::episode::{Episode, EpisodeSpec};
use lamarck::terrain::{RuggedProfile, Terrain};
use numpy::ndarray::{Array1, Array2, Array3, ArrayView1, ArrayView2};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyString;

/// What every robot of a walker shares: body, terrain rule, episode settings.
#[derive(Clone)]
struct Setup {
    body: Body,
    /// Whether the terrain is drawn from the reset seed (`"rugged"`), or fixed.
    seeded: bool,
    terrain: Terrain,
    spec: EpisodeSpec,
    control_every: usize,
    actuators: usize,
}

impl Setup {
    fn new(
        py: Python<'_>,
        body: &Bound<'_, PyAny>,
        terrain: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
        goal: &str,
        sensor: bool,
        steps: i64,
        control_every: i64,
    ) -> PyResult<Setup> {
        let seeded = terrain
            .and_then(|t| t.cast::<PyString>().ok())
            .is_some_and(|s| s.to_str().is_ok_and(|s| s == "rugged"));
        let (body, terrain, spec) = robot(py, body, terrain, seed, goal, sensor, steps)?;
        let control_every = args::control_every(control_every)?;
        let actuators = body.actuators().len();
        Ok(Setup {
            body,
            seeded,
            terrain,
            spec,
            control_every,
            actuators,
        })
    }

    fn inputs(&self) -> usize {
        self.spec.inputs()
    }

    /// The terrain of an episode reset with `seed`: a `"rugged"` walker draws its profile
    /// from the seed as `evaluate(terrain="rugged", seed=...)` does; a flat or given terrain,
    /// or a reset without a seed, keeps `current`.
    fn terrain_for(&self, seed: Option<u64>, current: &Terrain) -> Terrain {
        match seed {
            Some(s) if self.seeded => Terrain::Rugged(RuggedProfile::from_seed(s)),
            _ => current.clone(),
        }
    }
}

/// One robot's episode with what the last call observed.
struct Robot {
    episode: Episode,
    terrain: Terrain,
    obs: Vec<f32>,
    actions: Vec<f32>,
}

impl Robot {
    fn new(setup: &Setup, terrain: Terrain) -> Robot {
        let episode = Episode::new(&setup.body, &terrain, &setup.spec);
        let mut obs = vec![0.0; setup.actuators * setup.inputs()];
        episode.observe(&mut obs);
        Robot {
            episode,
            terrain,
            obs,
            actions: vec![0.0; setup.actuators],
        }
    }

    /// Holds `a` (already checked to lie in [0, 1]) for one control step; returns the reward
    /// (the change in progress, voxels). A diverged world is not observed again: the last
    /// observation stands, as in `episode::run`.
    fn step(&mut self, a: ArrayView1<'_, f32>, control_every: usize) -> f64 {
        for (u, &a) in self.actions.iter_mut().zip(a.iter()) {
            *u = ACTION_MIN + a;
        }
        let before = self.episode.progress();
        self.episode.set_actions(&self.actions);
        for _ in 0..control_every {
            if !self.episode.step() {
                break;
            }
        }
        if !self.episode.diverged() {
            self.episode.observe(&mut self.obs);
        }
        self.episode.progress() - before
    }

    fn terminated(&self) -> bool {
        self.episode.diverged()
    }

    fn truncated(&self) -> bool {
        !self.episode.diverged() && self.episode.is_over()
    }
}

/// Checks one robot's actions: finite, each in [0, 1].
fn check_actions(a: ArrayView1<'_, f32>, n: usize, which: Option<usize>) -> PyResult<()> {
    let whose = which.map(|i| format!(" of robot {i}")).unwrap_or_default();
    if a.len() != n {
        return Err(PyValueError::new_err(format!(
            "action{whose} has {} values; this body has {n} actuators, so an action is {n} \
             values in [0, 1] (u = 0.6 + a)",
            a.len()
        )));
    }
    if let Some((i, v)) = a
        .iter()
        .enumerate()
        .find(|(_, v)| !(0.0..=ACTION_MAX - ACTION_MIN).contains(*v))
    {
        return Err(PyValueError::new_err(format!(
            "action{whose} value {i} is {v}; every value must be a number in [0, 1] (u = 0.6 + a)"
        )));
    }
    Ok(())
}

/// An action as float32: an array of float32 as it is, anything else converted (float64
/// arrays and sequences).
fn action_1d<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArray1<'py, f32>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray1<'py, f32>>() {
        return Ok(a);
    }
    let v: Vec<f64> = obj.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "action must be a 1-D array of numbers in [0, 1], one per actuator, not {}",
            args::type_name(obj)
        ))
    })?;
    Ok(Array1::from_iter(v.into_iter().map(|x| x as f32))
        .into_pyarray(py)
        .readonly())
}

fn action_2d<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArray2<'py, f32>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'py, f32>>() {
        return Ok(a);
    }
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'py, f64>>() {
        return Ok(a.as_array().mapv(|x| x as f32).into_pyarray(py).readonly());
    }
    let v: Vec<Vec<f64>> = obj.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "actions must be a 2-D array (robots, actuators) of numbers in [0, 1], not {}",
            args::type_name(obj)
        ))
    })?;
    let cols = v.first().map_or(0, Vec::len);
    if let Some((i, row)) = v.iter().enumerate().find(|(_, r)| r.len() != cols) {
        return Err(PyValueError::new_err(format!(
            "actions: row {i} has {} values, row 0 has {cols}",
            row.len()
        )));
    }
    let flat: Vec<f32> = v.into_iter().flatten().map(|x| x as f32).collect();
    Ok(
        Array2::from_shape_vec((flat.len().checked_div(cols).unwrap_or(0), cols), flat)
            .expect("rows of equal length")
            .into_pyarray(py)
            .readonly(),
    )
}

/// One walker robot (the engine of `lamarck.WalkerEnv`): `reset` builds the world at step 0,
/// each `step` holds one action for `control_every` simulation steps.
#[pyclass(module = "lamarck._lamarck")]
pub struct Walker {
    setup: Setup,
    robot: Robot,
}

#[pymethods]
impl Walker {
    #[new]
    #[pyo3(signature = (body, terrain = None, seed = None, goal = "right", sensor = false, steps = 500, control_every = 5))]
    fn new(
        py: Python<'_>,
        body: &Bound<'_, PyAny>,
        terrain: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
        goal: &str,
        sensor: bool,
        steps: i64,
        control_every: i64,
    ) -> PyResult<Walker> {
        let setup = Setup::new(py, body, terrain, seed, goal, sensor, steps, control_every)?;
        let robot = Robot::new(&setup, setup.terrain.clone());
        Ok(Walker { setup, robot })
    }

    /// Back to step 0; with a seed, a `"rugged"` walker walks the profile of that seed,
    /// without one it keeps the current episode's ground.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let seed = seed.map(args::seed).transpose()?;
        let terrain = self.setup.terrain_for(seed, &self.robot.terrain);
        self.robot = py.detach(|| Robot::new(&self.setup, terrain));
        Ok(self.observation(py))
    }

    /// Holds `action` (actuators values in [0, 1]) for one control step. Returns
    /// (observation, reward, terminated, truncated): terminated when the simulation diverged
    /// (scored at the state before), truncated when the episode's steps are done.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, f64, bool, bool)> {
        if self.robot.episode.is_over() {
            return Err(PyRuntimeError::new_err(
                "the episode is over (terminated or truncated): call reset() first",
            ));
        }
        let a = action_1d(py, action)?;
        let a = a.as_array();
        check_actions(a, self.setup.actuators, None)?;
        let reward = self.robot.step(a, self.setup.control_every);
        Ok((
            self.observation(py),
            reward,
            self.robot.terminated(),
            self.robot.truncated(),
        ))
    }

    /// The last observation, (actuators, inputs) float32 (SPEC §3's inputs per actuator).
    fn observation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        observation(
            py,
            &self.robot.obs,
            self.setup.actuators,
            self.setup.inputs(),
        )
    }

    /// Goal-signed displacement of the mean corner x since step 0, in voxels: the fitness so
    /// far (the episode's fitness once it is over).
    #[getter]
    fn progress(&self) -> f64 {
        self.robot.episode.progress()
    }

    /// Simulation steps taken in this episode.
    #[getter]
    fn step_index(&self) -> usize {
        self.robot.episode.step_index()
    }

    #[getter]
    fn actuators(&self) -> usize {
        self.setup.actuators
    }

    #[getter]
    fn inputs(&self) -> usize {
        self.setup.inputs()
    }

    #[getter]
    fn steps(&self) -> usize {
        self.setup.spec.steps
    }

    #[getter]
    fn control_every(&self) -> usize {
        self.setup.control_every
    }

    /// The body's canonical text form.
    #[getter]
    fn body(&self) -> String {
        self.setup.body.to_string()
    }

    /// The current episode's terrain: "flat" or the rugged profile's steps.
    #[getter]
    fn terrain<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        terrain_value(py, &self.robot.terrain)
    }

    /// Corner positions now, (corners, 2) metres.
    fn corner_positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        corners(py, self.robot.episode.world().corner_positions())
    }

    /// Column heights of the current terrain in voxels, and the x (voxels) of column 0.
    fn terrain_columns(&self) -> (Vec<i32>, i32) {
        self.robot.terrain.columns()
    }
}

/// N walker robots of one body stepped together, each call in Rust threads with the GIL
/// released (the engine of `lamarck.WalkerVecEnv`). A robot whose episode ended at the last
/// call is reset at this one (gymnasium's next-step autoreset): its action is ignored, its
/// reward is 0 and its observation is the new episode's first.
#[pyclass(module = "lamarck._lamarck")]
pub struct VecWalker {
    setup: Setup,
    robots: Vec<Robot>,
    /// Reset seeds of each robot's next autoreset (the last seed + 1 after a seeded reset).
    next_seed: Vec<Option<u64>>,
    needs_reset: Vec<bool>,
    threads: usize,
}

#[pymethods]
impl VecWalker {
    #[new]
    #[pyo3(signature = (num_envs, body, terrain = None, seed = None, goal = "right", sensor = false, steps = 500, control_every = 5, threads = None))]
    fn new(
        py: Python<'_>,
        num_envs: i64,
        body: &Bound<'_, PyAny>,
        terrain: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
        goal: &str,
        sensor: bool,
        steps: i64,
        control_every: i64,
        threads: Option<i64>,
    ) -> PyResult<VecWalker> {
        if num_envs < 1 {
            return Err(PyValueError::new_err(format!(
                "num_envs must be at least 1, not {num_envs}"
            )));
        }
        let n = num_envs as usize;
        let setup = Setup::new(py, body, terrain, seed, goal, sensor, steps, control_every)?;
        let threads = args::threads(threads)?;
        let robots = (0..n)
            .map(|_| Robot::new(&setup, setup.terrain.clone()))
            .collect();
        Ok(VecWalker {
            setup,
            robots,
            next_seed: vec![None; n],
            needs_reset: vec![false; n],
            threads,
        })
    }

    /// Every robot back to step 0; with a seed, robot i of a `"rugged"` walker walks the
    /// profile of seed + i (or of seed[i], given one per robot); without one each robot
    /// keeps its ground. Returns the observations (robots, actuators, inputs).
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let n = self.robots.len();
        let seeds: Vec<Option<u64>> = match seed {
            None => vec![None; n],
            Some(s) if s.extract::<u64>().is_ok() || s.cast::<pyo3::types::PyInt>().is_ok() => {
                let s = args::seed(s)?;
                (0..n).map(|i| Some(s.wrapping_add(i as u64))).collect()
            }
            Some(list) => {
                let seeds: Vec<Option<Bound<'py, PyAny>>> = list.extract().map_err(|_| {
                    PyValueError::new_err(format!(
                        "seed must be an integer, a sequence of {n} integers (or None), or None, not {}",
                        args::type_name(list)
                    ))
                })?;
                if seeds.len() != n {
                    return Err(PyValueError::new_err(format!(
                        "{} seeds for {n} robots: give one seed, or one per robot",
                        seeds.len()
                    )));
                }
                seeds
                    .iter()
                    .map(|s| s.as_ref().map(args::seed).transpose())
                    .collect::<PyResult<_>>()?
            }
        };
        let setup = &self.setup;
        let threads = self.threads;
        let current: Vec<Terrain> = self.robots.iter().map(|r| r.terrain.clone()).collect();
        self.robots = py.detach(|| {
            parallel_map(n, threads, |i| {
                Robot::new(setup, setup.terrain_for(seeds[i], &current[i]))
            })
        });
        // Later autoresets keep drawing fresh profiles: robot i's next is seed + i + n, ...
        self.next_seed = seeds
            .iter()
            .map(|s| s.map(|s| s.wrapping_add(n as u64)))
            .collect();
        self.needs_reset = vec![false; n];
        Ok(self.observations(py))
    }

    /// Holds each robot's action (robots × actuators, values in [0, 1]) for one control step.
    /// Returns (observations, rewards, terminated, truncated, progress).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyArray3<f32>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<f64>>,
    )> {
        let n = self.robots.len();
        let a = action_2d(py, actions)?;
        let a: ArrayView2<'_, f32> = a.as_array();
        if a.nrows() != n {
            return Err(PyValueError::new_err(format!(
                "actions has {} rows; this vector environment has {n} robots, so actions is ({n}, {})",
                a.nrows(),
                self.setup.actuators
            )));
        }
        for (i, row) in a.rows().into_iter().enumerate() {
            if !self.needs_reset[i] {
                check_actions(row, self.setup.actuators, Some(i))?;
            }
        }
        let setup = &self.setup;
        let needs_reset = &self.needs_reset;
        let next_seed = &self.next_seed;
        let threads = self.threads;
        let mut robots = std::mem::take(&mut self.robots);
        let rewards: Vec<f64> = py.detach(|| {
            let cells: Vec<std::sync::Mutex<&mut Robot>> =
                robots.iter_mut().map(std::sync::Mutex::new).collect();
            parallel_map(n, threads, |i| {
                let mut r = cells[i].lock().expect("each robot is locked by one thread");
                if needs_reset[i] {
                    let terrain = setup.terrain_for(next_seed[i], &r.terrain);
                    **r = Robot::new(setup, terrain);
                    0.0
                } else {
                    r.step(a.row(i), setup.control_every)
                }
            })
        });
        self.robots = robots;
        for i in 0..n {
            if self.needs_reset[i] {
                self.next_seed[i] = self.next_seed[i].map(|s| s.wrapping_add(n as u64));
            }
        }
        let terminated: Vec<bool> = self.robots.iter().map(Robot::terminated).collect();
        let truncated: Vec<bool> = self.robots.iter().map(Robot::truncated).collect();
        self.needs_reset = self.robots.iter().map(|r| r.episode.is_over()).collect();
        let progress: Vec<f64> = self.robots.iter().map(|r| r.episode.progress()).collect();
        Ok((
            self.observations(py),
            Array1::from(rewards).into_pyarray(py),
            Array1::from(terminated).into_pyarray(py),
            Array1::from(truncated).into_pyarray(py),
            Array1::from(progress).into_pyarray(py),
        ))
    }

    /// The last observations, (robots, actuators, inputs) float32.
    fn observations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f32>> {
        let (n, k, m) = (self.robots.len(), self.setup.actuators, self.setup.inputs());
        let mut flat = Vec::with_capacity(n * k * m);
        for r in &self.robots {
            flat.extend_from_slice(&r.obs);
        }
        Array3::from_shape_vec((n, k, m), flat)
            .expect("one observation per robot")
            .into_pyarray(py)
    }

    /// Each robot's progress (voxels towards the goal since its episode's step 0).
    #[getter]
    fn progress<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_iter(self.robots.iter().map(|r| r.episode.progress())).into_pyarray(py)
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.robots.len()
    }

    #[getter]
    fn actuators(&self) -> usize {
        self.setup.actuators
    }

    #[getter]
    fn inputs(&self) -> usize {
        self.setup.inputs()
    }

    #[getter]
    fn steps(&self) -> usize {
        self.setup.spec.steps
    }

    #[getter]
    fn control_every(&self) -> usize {
        self.setup.control_every
    }

    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }
}

fn observation<'py>(
    py: Python<'py>,
    obs: &[f32],
    rows: usize,
    cols: usize,
) -> Bound<'py, PyArray2<f32>> {
    Array2::from_shape_vec((rows, cols), obs.to_vec())
        .expect("actuators × inputs")
        .into_pyarray(py)
}

fn corners<'py>(py: Python<'py>, pos: &[[f32; 2]]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec(
        (pos.len(), 2),
        pos.iter()
            .flat_map(|p| [f64::from(p[0]), f64::from(p[1])])
            .collect(),
    )
    .expect("two coordinates per corner")
    .into_pyarray(py)
}

/// A terrain as Python sees it: "flat", or the rugged profile's steps.
pub fn terrain_value<'py>(py: Python<'py>, t: &Terrain) -> PyResult<Bound<'py, PyAny>> {
    Ok(match t {
        Terrain::Flat => PyString::new(py, "flat").into_any(),
        Terrain::Rugged(p) => p
            .steps()
            .iter()
            .map(|&s| i64::from(s))
            .collect::<Vec<_>>()
            .into_pyobject(py)?
            .into_any(),
    })
}
