//! Library errors as Python exceptions.

use lamarck::evolve::EvolveError;
use lamarck::report::ReportError;
use lamarck::store::StoreError;
use pyo3::exceptions::{PyException, PyFileNotFoundError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    lamarck,
    DatabaseError,
    PyException,
    "A lineage database cannot be read or written as asked: not a lamarck database, written \
     by a newer lamarck, corrupted, locked by a running writer, or a query SQLite refused. \
     The message starts with the database's path."
);

/// A store error: a missing file is `FileNotFoundError`, a row asked for that is not stored
/// (`db.ancestry` of an unknown robot) `ValueError`, as every other lookup of a missing
/// robot, trial or generation is, anything else `DatabaseError`.
pub fn store(e: StoreError) -> PyErr {
    match e {
        StoreError::Missing { .. } => PyFileNotFoundError::new_err(e.to_string()),
        StoreError::NotFound { .. } => PyValueError::new_err(e.to_string()),
        e => DatabaseError::new_err(e.to_string()),
    }
}

/// A run's error: the store's as [`store`], a database holding another scenario or world
/// `DatabaseError`, a failed robot actor `RuntimeError`.
pub fn evolve(e: EvolveError) -> PyErr {
    match e {
        EvolveError::Store(e) => store(e),
        e @ (EvolveError::Mismatch(_) | EvolveError::OtherWorld { .. }) => {
            DatabaseError::new_err(e.to_string())
        }
        e @ EvolveError::Actor(_) => PyRuntimeError::new_err(e.to_string()),
    }
}

/// A replay's error: the store's as [`store`], a trial that does not exist `ValueError`,
/// stored data that cannot be replayed `DatabaseError`.
pub fn report(e: ReportError) -> PyErr {
    match e {
        ReportError::Open(e) | ReportError::Store(e) => store(e),
        ReportError::Usage(m) => PyValueError::new_err(m),
        e => DatabaseError::new_err(e.to_string()),
    }
}

/// `ValueError` with the error's message.
pub fn value(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}
