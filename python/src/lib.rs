//! `lamarck._lamarck`: the native half of the Python package. The Python half
//! (`python/lamarck/`) wraps it: the gymnasium environments, the DataFrames and the
//! docstrings users read live there; this crate only turns Python values into the library's
//! types, runs the library with the GIL released, and turns results and errors back.
//!
//! Errors: every bad argument is a `ValueError` (or `TypeError` for a value of the wrong
//! kind) whose message names the argument, what was given and what would be valid; database
//! problems are `lamarck.DatabaseError` (`FileNotFoundError` for a missing file). Nothing a
//! caller passes reaches a Rust panic.

// The functions Python calls take the CLI's episode arguments one by one, as keywords.
#![allow(clippy::too_many_arguments)]

use pyo3::prelude::*;

mod args;
mod db;
mod episodes;
mod errors;
mod run;
mod walker;

#[pymodule]
fn _lamarck(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(episodes::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(episodes::rollout, m)?)?;
    m.add_function(wrap_pyfunction!(episodes::evaluate_many, m)?)?;
    m.add_function(wrap_pyfunction!(episodes::genome_size, m)?)?;
    m.add_function(wrap_pyfunction!(episodes::check_body, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_class::<episodes::Brain>()?;
    m.add_class::<walker::Walker>()?;
    m.add_class::<walker::VecWalker>()?;
    m.add_class::<db::Database>()?;
    m.add("DatabaseError", m.py().get_type::<errors::DatabaseError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("WORLD_VERSION", lamarck::world::WORLD_VERSION)?;
    m.add("VOXEL", lamarck::world::VOXEL as f64)?;
    m.add("DT", lamarck::world::DT as f64)?;
    m.add("INPUTS", lamarck::brain::INPUTS)?;
    m.add("INPUTS_WITH_SENSOR", lamarck::brain::INPUTS_WITH_SENSOR)?;
    Ok(())
}
