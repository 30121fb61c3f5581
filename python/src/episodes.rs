//! Episodes of fixed genomes: `evaluate`, `rollout`, `evaluate_many`, and the brain itself.

use crate::args;
use lamarck::body::Body;
use lamarck::brain::{ACTION_MIN, param_count};
use lamarck::episode::{self, ControlStep, Controller, EpisodeSpec};
use lamarck::terrain::Terrain;
use lamarck::world::World;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// Fitness of one episode of a fixed genome, bit for bit what `lamarck evaluate` prints for
/// the same arguments: the goal-signed displacement of the mean corner x, in voxels.
///
/// body: text form ("00000/00000/03330/01010/01010") or a 5×5 array of EvoGym cell codes.
/// genome: 321 numbers in [-1, 1] (331 with sensor=True).
/// terrain: "flat", "rugged" (drawn from seed, as the CLI), or a rugged profile's 100 steps.
/// goal: "right" (+x) or "left" (-x). steps: simulation steps of 0.01 s.
/// The GIL is released while the episode runs.
#[pyfunction]
#[pyo3(
    signature = (body, genome, terrain = None, seed = None, goal = "right", sensor = false, steps = 500),
    text_signature = "(body, genome, terrain='flat', seed=1, goal='right', sensor=False, steps=500)"
)]
pub fn evaluate(
    py: Python<'_>,
    body: &Bound<'_, PyAny>,
    genome: &Bound<'_, PyAny>,
    terrain: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    goal: &str,
    sensor: bool,
    steps: i64,
) -> PyResult<f64> {
    let (body, terrain, spec) = robot(py, body, terrain, seed, goal, sensor, steps)?;
    let genome = args::genome(genome, spec.inputs())?;
    py.detach(|| episode::evaluate_genome(&body, &terrain, &spec, &genome))
        .map_err(crate::errors::value)
}

/// One episode of a fixed genome, recorded: a dict with `fitness` (as `evaluate`),
/// `corners` (steps + 1, corners, 2) positions in metres after building and after every
/// step, `observations` (control steps,
/// actuators, inputs) and `actions` (control steps, actuators) in the environment's
/// convention a ∈ [0, 1] (u = 0.6 + a), `grid_points` (corners, 2) each corner's (row, col)
/// on the body grid, `steps_run` and `diverged`. If the simulation diverges, the rows after
/// the last valid step are NaN.
#[pyfunction]
#[pyo3(
    signature = (body, genome, terrain = None, seed = None, goal = "right", sensor = false, steps = 500),
    text_signature = "(body, genome, terrain='flat', seed=1, goal='right', sensor=False, steps=500)"
)]
pub fn rollout<'py>(
    py: Python<'py>,
    body: &Bound<'py, PyAny>,
    genome: &Bound<'py, PyAny>,
    terrain: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    goal: &str,
    sensor: bool,
    steps: i64,
) -> PyResult<Bound<'py, PyDict>> {
    let (body, terrain, spec) = robot(py, body, terrain, seed, goal, sensor, steps)?;
    let genome = args::genome(genome, spec.inputs())?;
    let brain =
        lamarck::brain::Brain::decode(&genome, spec.inputs()).map_err(crate::errors::value)?;
    let rec = py.detach(|| record(&body, &terrain, &spec, brain));
    let out = PyDict::new(py);
    out.set_item("fitness", rec.fitness)?;
    out.set_item("corners", rec.corners.into_pyarray(py))?;
    out.set_item("observations", rec.observations.into_pyarray(py))?;
    out.set_item("actions", rec.actions.into_pyarray(py))?;
    out.set_item("grid_points", rec.grid_points.into_pyarray(py))?;
    out.set_item("steps_run", rec.steps_run)?;
    out.set_item("diverged", rec.steps_run < spec.steps)?;
    Ok(out)
}

/// Fitness of many episodes at once, in Rust threads with the GIL released; results in the
/// input order, each bit for bit what `evaluate` gives for that body and genome.
///
/// bodies: one body for every genome, or a sequence of bodies, one per genome.
/// genomes: a 2-D array (one genome per row) or a sequence of genomes.
/// threads: None for every core. Every other argument is `evaluate`'s, shared by all.
#[pyfunction]
#[pyo3(
    signature = (bodies, genomes, terrain = None, seed = None, goal = "right", sensor = false, steps = 500, threads = None),
    text_signature = "(bodies, genomes, terrain='flat', seed=1, goal='right', sensor=False, steps=500, threads=None)"
)]
pub fn evaluate_many<'py>(
    py: Python<'py>,
    bodies: &Bound<'py, PyAny>,
    genomes: &Bound<'py, PyAny>,
    terrain: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    goal: &str,
    sensor: bool,
    steps: i64,
    threads: Option<i64>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let spec = args::spec(goal, sensor, steps)?;
    let terrain = terrain_or_flat(py, terrain, seed)?;
    let threads = args::threads(threads)?;
    let genomes = args::genomes(genomes, spec.inputs())?;
    let bodies = body_list(bodies)?;
    if bodies.len() != 1 && bodies.len() != genomes.len() {
        return Err(PyValueError::new_err(format!(
            "{} bodies for {} genomes: give one body for all, or one per genome",
            bodies.len(),
            genomes.len()
        )));
    }
    let fitness = py.detach(|| {
        parallel_map(genomes.len(), threads, |i| {
            let body = &bodies[if bodies.len() == 1 { 0 } else { i }];
            episode::evaluate_genome(body, &terrain, &spec, &genomes[i])
                .expect("genomes were checked against the box")
        })
    });
    Ok(Array1::from(fitness).into_pyarray(py))
}

/// Genome length P = 10·I + 21: 321 without the sensor, 331 with it.
#[pyfunction]
#[pyo3(signature = (sensor = false))]
pub fn genome_size(sensor: bool) -> usize {
    param_count(inputs(sensor))
}

/// Checks a body and returns its canonical text form; `ValueError` says what is wrong.
#[pyfunction]
pub fn check_body(body: &Bound<'_, PyAny>) -> PyResult<String> {
    Ok(args::body(body)?.to_string())
}

/// The modular brain of a genome (SPEC §3): the same network runs on every actuator's
/// inputs. `act(observation)` takes the (actuators, inputs) float32 array the environment
/// observes and returns one action a ∈ [0, 1] per actuator (u = 0.6 + a), exactly the actions
/// `evaluate`'s episode takes, so a `Walker-v0` driven by it scores as `evaluate` does.
#[pyclass(module = "lamarck._lamarck", frozen)]
pub struct Brain {
    brain: lamarck::brain::Brain,
    inputs: usize,
}

#[pymethods]
impl Brain {
    #[new]
    #[pyo3(signature = (genome, sensor = false))]
    fn new(genome: &Bound<'_, PyAny>, sensor: bool) -> PyResult<Brain> {
        let inputs = inputs(sensor);
        let genome = args::genome(genome, inputs)?;
        let brain = lamarck::brain::Brain::decode(&genome, inputs).map_err(crate::errors::value)?;
        Ok(Brain { brain, inputs })
    }

    /// Inputs per actuator (30, or 31 with the sensor).
    #[getter]
    fn inputs(&self) -> usize {
        self.inputs
    }

    /// Actions a ∈ [0, 1], one per row of `observation` (actuators × inputs).
    fn act<'py>(
        &self,
        py: Python<'py>,
        observation: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f32>>> {
        let obs = observation.as_array();
        if obs.ncols() != self.inputs {
            return Err(PyValueError::new_err(format!(
                "observation has {} inputs per actuator, this brain takes {} (shape must be \
                 (actuators, {}))",
                obs.ncols(),
                self.inputs,
                self.inputs
            )));
        }
        let flat: Vec<f32> = obs.iter().copied().collect();
        let mut u = vec![0.0f32; obs.nrows()];
        self.brain.act(&flat, &mut u);
        // u − 0.6 is exact for every u in [0.6, 1.6] (Sterbenz, or a shared exponent), and so
        // is 0.6 + a back in the environment: the world gets this brain's u bit for bit.
        Ok(Array1::from_iter(u.into_iter().map(|u| u - ACTION_MIN)).into_pyarray(py))
    }

    fn __call__<'py>(
        &self,
        py: Python<'py>,
        observation: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f32>>> {
        self.act(py, observation)
    }
}

/// Inputs per actuator with or without the sensor.
pub fn inputs(sensor: bool) -> usize {
    if sensor {
        lamarck::brain::INPUTS_WITH_SENSOR
    } else {
        lamarck::brain::INPUTS
    }
}

/// Body, terrain and episode settings of one robot, from `evaluate`'s arguments.
pub fn robot(
    py: Python<'_>,
    body: &Bound<'_, PyAny>,
    terrain: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    goal: &str,
    sensor: bool,
    steps: i64,
) -> PyResult<(Body, Terrain, EpisodeSpec)> {
    let body = args::body(body)?;
    let terrain = terrain_or_flat(py, terrain, seed)?;
    Ok((body, terrain, args::spec(goal, sensor, steps)?))
}

/// `terrain` (default flat) with `seed` (default 1, as the CLI's).
pub fn terrain_or_flat(
    py: Python<'_>,
    terrain: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
) -> PyResult<Terrain> {
    let seed = seed.map(args::seed).transpose()?.unwrap_or(1);
    match terrain {
        Some(t) => args::terrain(t, seed),
        None => args::terrain(PyString::new(py, "flat").as_any(), seed),
    }
}

/// One body, or a sequence of bodies.
fn body_list(obj: &Bound<'_, PyAny>) -> PyResult<Vec<Body>> {
    if obj.cast::<PyString>().is_ok() {
        return Ok(vec![args::body(obj)?]);
    }
    // A 5×5 array is one body; anything else a sequence of them.
    if let Ok(a) = obj.getattr("ndim")
        && a.extract::<usize>().is_ok_and(|n| n == 2)
    {
        return Ok(vec![args::body(obj)?]);
    }
    let items: Vec<Bound<'_, PyAny>> = obj.try_iter()?.collect::<PyResult<_>>()?;
    items
        .iter()
        .enumerate()
        .map(|(i, b)| {
            args::body(b).map_err(|e| {
                PyErr::from_type(
                    e.get_type(obj.py()),
                    format!("bodies[{i}]: {}", e.value(obj.py())),
                )
            })
        })
        .collect()
}

/// `f(0..n)` on `threads` threads of a shared pool; results in index order whatever order
/// they finish in.
pub fn parallel_map<R: Send>(n: usize, threads: usize, f: impl Fn(usize) -> R + Sync) -> Vec<R> {
    if threads <= 1 || n <= 1 {
        return (0..n).map(f).collect();
    }
    pool(threads).install(|| (0..n).into_par_iter().map(&f).collect())
}

/// The pool of `threads` workers, built once per thread count and kept for the process.
fn pool(threads: usize) -> Arc<rayon::ThreadPool> {
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    let mut pools = POOLS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|p| p.into_inner());
    pools
        .entry(threads)
        .or_insert_with(|| {
            Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|i| format!("lamarck-{i}"))
                    .build()
                    .expect("starting the worker threads"),
            )
        })
        .clone()
}

/// What `rollout` recorded.
struct Recording {
    fitness: f64,
    corners: Array3<f64>,
    observations: Array3<f32>,
    actions: Array2<f32>,
    grid_points: Array2<i64>,
    steps_run: usize,
}

/// The brain, recording what it sees and does at each control step.
struct Recorder {
    brain: lamarck::brain::Brain,
    observations: Vec<f32>,
    actions: Vec<f32>,
    decisions: usize,
}

impl Controller for Recorder {
    fn control(&mut self, step: &ControlStep<'_>, actions: &mut [f32]) {
        if !step.last {
            self.brain.act(step.obs, actions);
            self.observations.extend_from_slice(step.obs);
            self.actions.extend(actions.iter().map(|u| u - ACTION_MIN));
            self.decisions += 1;
        }
    }
}

fn record(
    body: &Body,
    terrain: &Terrain,
    spec: &EpisodeSpec,
    brain: lamarck::brain::Brain,
) -> Recording {
    let inputs = spec.inputs();
    let mut rec = Recorder {
        brain,
        observations: Vec::new(),
        actions: Vec::new(),
        decisions: 0,
    };
    let mut frames: Vec<f64> = Vec::new();
    let mut seen = 0;
    let mut n_corners = 0;
    let mut n_act = 0;
    let mut grid = Vec::new();
    let mut watch = |w: &World| {
        let pos = w.corner_positions();
        if seen == 0 {
            n_corners = pos.len();
            n_act = w.actuator_count();
            grid = w.corner_grid_points().to_vec();
        }
        seen += 1;
        frames.extend(pos.iter().flat_map(|p| [f64::from(p[0]), f64::from(p[1])]));
    };
    let fitness = episode::run(body, terrain, spec, &mut rec, Some(&mut watch));
    let steps_run = seen - 1;
    // A diverged episode is padded to the full shape with NaN.
    frames.resize((spec.steps + 1) * n_corners * 2, f64::NAN);
    Recording {
        fitness,
        corners: Array3::from_shape_vec((spec.steps + 1, n_corners, 2), frames)
            .expect("one frame per step"),
        observations: Array3::from_shape_vec((rec.decisions, n_act, inputs), rec.observations)
            .expect("one observation per decision"),
        actions: Array2::from_shape_vec((rec.decisions, n_act), rec.actions)
            .expect("one action per decision"),
        grid_points: Array2::from_shape_vec(
            (n_corners, 2),
            grid.iter()
                .flat_map(|&(r, c)| [r as i64, c as i64])
                .collect(),
        )
        .expect("one grid point per corner"),
        steps_run,
    }
}
