//! Python arguments into the library's types, with messages that say what would be valid.
//! The same names and defaults as `lamarck evaluate` (body text, `flat`/`rugged` from a
//! seed, `right`/`left`, the sensor, steps), so a call and a command line mean one episode.

use crate::errors;
use lamarck::body::{Body, GRID};
use lamarck::episode::{EpisodeSpec, Goal};
use lamarck::terrain::{RuggedProfile, Terrain};
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyString;

/// A body: its text form (`00000/00000/03330/01010/01010`), or a 5×5 array of cell codes
/// as EvoGym writes bodies (row 0 at the top; 0 empty, 1 rigid, 2 soft, 3 horizontal, 4
/// vertical actuator: EvoGym's codes are lamarck's).
pub fn body(obj: &Bound<'_, PyAny>) -> PyResult<Body> {
    if let Ok(s) = obj.cast::<PyString>() {
        return Body::parse(s.to_str()?).map_err(errors::value);
    }
    // Integers, or floats with integral values (EvoGym's arrays are often float).
    let rows: Vec<Vec<f64>> = obj.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "body must be a string like 00300/01330/11111/01010/01010 or a 5×5 array of cell \
             codes 0-4, not {}",
            type_name(obj)
        ))
    })?;
    if rows.len() != GRID || rows.iter().any(|r| r.len() != GRID) {
        return Err(PyValueError::new_err(format!(
            "body array has {} rows of lengths {:?}; a body is 5 rows of 5 cell codes 0-4",
            rows.len(),
            rows.iter().map(Vec::len).collect::<Vec<_>>()
        )));
    }
    let mut text = String::with_capacity(GRID * (GRID + 1));
    for (r, row) in rows.iter().enumerate() {
        if r > 0 {
            text.push('/');
        }
        for (c, &v) in row.iter().enumerate() {
            let digit = (v.fract() == 0.0 && (0.0..=4.0).contains(&v))
                .then_some(v as u8)
                .ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "body array: row {r}, column {c} is {v}, expected a cell code 0-4 (0 \
                         empty, 1 rigid, 2 soft, 3 horizontal actuator, 4 vertical actuator)"
                    ))
                })?;
            text.push(char::from(b'0' + digit));
        }
    }
    Body::parse(&text).map_err(errors::value)
}

/// A terrain: `"flat"`, `"rugged"` (the profile `lamarck evaluate --terrain rugged --seed S`
/// draws from `seed`), or a rugged profile's 100 steps as stored in a generation's
/// `environment_json` (what `Database.terrain` returns).
pub fn terrain(obj: &Bound<'_, PyAny>, seed: u64) -> PyResult<Terrain> {
    if let Ok(s) = obj.cast::<PyString>() {
        return match s.to_str()? {
            "flat" => Ok(Terrain::Flat),
            "rugged" => Ok(Terrain::Rugged(RuggedProfile::from_seed(seed))),
            other => Err(PyValueError::new_err(format!(
                "unknown terrain {other:?}: valid are \"flat\", \"rugged\" (drawn from seed), or \
                 a rugged profile's {} steps",
                lamarck::terrain::COLUMNS
            ))),
        };
    }
    let steps: Vec<i64> = obj.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "terrain must be \"flat\", \"rugged\" or a sequence of {} integer steps, not {}",
            lamarck::terrain::COLUMNS,
            type_name(obj)
        ))
    })?;
    let steps = steps
        .iter()
        .enumerate()
        .map(|(i, &s)| {
            i8::try_from(s)
                .ok()
                .filter(|s| (-1..=1).contains(s))
                .ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "terrain step {i} is {s}; each step of a rugged profile is -1, 0 or 1"
                    ))
                })
        })
        .collect::<PyResult<Vec<i8>>>()?;
    RuggedProfile::from_steps(steps)
        .map(Terrain::Rugged)
        .map_err(|e| PyValueError::new_err(format!("terrain profile: {e}")))
}

/// A goal: `"right"` (+x) or `"left"` (−x).
pub fn goal(s: &str) -> PyResult<Goal> {
    match s {
        "right" => Ok(Goal::Right),
        "left" => Ok(Goal::Left),
        other => Err(PyValueError::new_err(format!(
            "unknown goal {other:?}: valid are \"right\" (+x) and \"left\" (-x)"
        ))),
    }
}

/// A seed: an integer in [0, 2^64).
pub fn seed(obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    obj.extract::<u64>().map_err(|_| {
        PyValueError::new_err(format!(
            "seed must be an integer in [0, 2**64), not {}",
            obj.repr().map(|r| r.to_string()).unwrap_or_default()
        ))
    })
}

/// The episode settings of `lamarck evaluate`: SPEC's defaults with goal, sensor and steps.
pub fn spec(goal_name: &str, sensor: bool, steps: i64) -> PyResult<EpisodeSpec> {
    let max = lamarck::scenario::MAX_STEPS;
    if !(1..=max as i64).contains(&steps) {
        return Err(PyValueError::new_err(format!(
            "steps must be 1 to {max}, not {steps}"
        )));
    }
    Ok(EpisodeSpec {
        steps: steps as usize,
        goal: goal(goal_name)?,
        sensor,
        ..EpisodeSpec::default()
    })
}

/// How often the controller acts, in simulation steps: at least 1.
pub fn control_every(n: i64) -> PyResult<usize> {
    if n < 1 {
        return Err(PyValueError::new_err(format!(
            "control_every must be at least 1 simulation step, not {n}"
        )));
    }
    Ok(n as usize)
}

/// A genome: a 1-D array or sequence of numbers, checked against the box and the length the
/// sensor asks for.
pub fn genome(obj: &Bound<'_, PyAny>, inputs: usize) -> PyResult<Vec<f64>> {
    let genes: Vec<f64> = match obj.extract::<PyReadonlyArray1<'_, f64>>() {
        Ok(a) => a.as_array().to_vec(),
        Err(_) => obj.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "genome must be a 1-D array or sequence of {} numbers in [-1, 1], not {}",
                lamarck::brain::param_count(inputs),
                type_name(obj)
            ))
        })?,
    };
    check_genome(&genes, inputs, None)?;
    Ok(genes)
}

/// Many genomes: a 2-D array (one genome per row) or a sequence of genomes.
pub fn genomes(obj: &Bound<'_, PyAny>, inputs: usize) -> PyResult<Vec<Vec<f64>>> {
    let all: Vec<Vec<f64>> = match obj.extract::<PyReadonlyArray2<'_, f64>>() {
        Ok(a) => a
            .as_array()
            .rows()
            .into_iter()
            .map(|r| r.to_vec())
            .collect(),
        Err(_) => obj.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "genomes must be a 2-D array (one genome of {} numbers per row) or a sequence \
                 of genomes, not {}",
                lamarck::brain::param_count(inputs),
                type_name(obj)
            ))
        })?,
    };
    for (i, g) in all.iter().enumerate() {
        check_genome(g, inputs, Some(i))?;
    }
    Ok(all)
}

fn check_genome(genes: &[f64], inputs: usize, which: Option<usize>) -> PyResult<()> {
    lamarck::brain::check_genome(genes, inputs).map_err(|e| {
        let sensor = if inputs == lamarck::brain::INPUTS {
            "without the sensor; 331 with sensor=True"
        } else {
            "with the sensor; 321 with sensor=False"
        };
        let which = which.map(|i| format!("genomes[{i}]: ")).unwrap_or_default();
        PyValueError::new_err(format!("{which}{e} ({sensor})"))
    })
}

/// Threads for parallel work: `None` is every core.
pub fn threads(n: Option<i64>) -> PyResult<usize> {
    match n {
        None => Ok(std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)),
        Some(n) if (1..=lamarck::evolve::MAX_THREADS as i64).contains(&n) => Ok(n as usize),
        Some(n) => Err(PyValueError::new_err(format!(
            "threads must be 1 to {} (or None for every core), not {n}",
            lamarck::evolve::MAX_THREADS
        ))),
    }
}

/// The Python type's name, for messages.
pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}
