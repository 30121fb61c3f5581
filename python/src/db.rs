//! A lineage database opened read-only, its tables as columns (`lamarck.Database` turns them
//! into pandas DataFrames). The open is the store's own read-only open, the one `status`,
//! `lineage`, `export` and `report` use: it never writes, never creates a file, and reads a
//! consistent snapshot per query while a run writes (WAL).

use crate::errors;
use crate::walker::terrain_value;
use lamarck::learn::best_of;
use lamarck::report::replay::{TrialChoice, load_trial, resimulate};
use lamarck::store::{Activity, Store, TrialRow, Values};
use numpy::IntoPyArray;
use numpy::ndarray::Array1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// An open lineage database (read-only).
#[pyclass(module = "lamarck._lamarck", frozen)]
pub struct Database {
    store: Store,
    path: PathBuf,
    rt: tokio::runtime::Runtime,
}

impl Database {
    /// Runs a store query with the GIL released.
    fn block<T: Send>(
        &self,
        py: Python<'_>,
        f: impl std::future::Future<Output = Result<T, lamarck::store::StoreError>> + Send,
    ) -> PyResult<T> {
        py.detach(|| self.rt.block_on(f)).map_err(errors::store)
    }
}

/// The tokio runtime a database's queries run on: one worker (SQLite does the work).
fn runtime() -> PyResult<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| {
            errors::DatabaseError::new_err(format!("cannot start the database runtime: {e}"))
        })
}

#[pymethods]
impl Database {
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Database> {
        let rt = runtime()?;
        let store = py
            .detach(|| rt.block_on(Store::open_read_only(&path)))
            .map_err(errors::store)?;
        Ok(Database { store, path, rt })
    }

    /// The database file.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The world version its runs were simulated in.
    #[getter]
    fn world_version(&self, py: Python<'_>) -> PyResult<u32> {
        self.block(py, self.store.world_version())
    }

    /// Closes its connections (reading afterwards is an error).
    fn close(&self, py: Python<'_>) {
        py.detach(|| self.rt.block_on(self.store.close()));
    }

    /// One row per run: its condition decoded, its status as `lamarck status` shows it.
    fn runs_columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let store = self.store.clone();
        let (runs, status) = self.block(py, async move {
            Ok((store.decoded_runs().await?, store.status().await?))
        })?;
        let status: BTreeMap<i64, _> = status.into_iter().map(|s| (s.run_id, s)).collect();
        let name = |v: serde_json::Result<serde_json::Value>| {
            v.ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default()
        };
        let out = PyDict::new(py);
        out.set_item("run_id", ints(py, runs.iter().map(|r| r.id())))?;
        out.set_item(
            "scenario",
            strs(py, runs.iter().map(|r| r.row.run.scenario_name.clone()))?,
        )?;
        out.set_item(
            "condition",
            strs(py, runs.iter().map(|r| r.row.run.condition.clone()))?,
        )?;
        out.set_item(
            "learner",
            strs(
                py,
                runs.iter()
                    .map(|r| name(serde_json::to_value(r.condition.learner))),
            )?,
        )?;
        out.set_item(
            "inheritance",
            strs(
                py,
                runs.iter()
                    .map(|r| name(serde_json::to_value(r.condition.inheritance))),
            )?,
        )?;
        out.set_item(
            "environment",
            strs(
                py,
                runs.iter()
                    .map(|r| name(serde_json::to_value(r.condition.environment))),
            )?,
        )?;
        out.set_item(
            "change",
            floats(py, runs.iter().map(|r| r.condition.change)),
        )?;
        out.set_item(
            "sensor",
            Array1::from_iter(runs.iter().map(|r| r.condition.sensor())).into_pyarray(py),
        )?;
        out.set_item(
            "repetition",
            ints(py, runs.iter().map(|r| i64::from(r.row.run.repetition))),
        )?;
        out.set_item(
            "seed",
            Array1::from_iter(runs.iter().map(|r| r.row.run.seed)).into_pyarray(py),
        )?;
        out.set_item(
            "status",
            strs(
                py,
                runs.iter().map(|r| {
                    // As `lamarck status` says it: stored as running with no writer holding
                    // the lock is "stopped" (the store's liveness).
                    status.get(&r.id()).map_or_else(
                        || Activity::of(r.row.status, false).as_str().to_string(),
                        |s| s.activity.as_str().to_string(),
                    )
                }),
            )?,
        )?;
        out.set_item(
            "stored_status",
            strs(py, runs.iter().map(|r| r.row.status.as_str().to_string()))?,
        )?;
        out.set_item(
            "generations_done",
            ints(
                py,
                runs.iter().map(|r| {
                    status
                        .get(&r.id())
                        .map_or(0, |s| i64::from(s.generations_done))
                }),
            ),
        )?;
        out.set_item(
            "generations",
            ints(py, runs.iter().map(|r| i64::from(r.row.run.generations))),
        )?;
        out.set_item(
            "robots",
            ints(
                py,
                runs.iter()
                    .map(|r| status.get(&r.id()).map_or(0, |s| s.robots as i64)),
            ),
        )?;
        out.set_item(
            "best_fitness",
            floats(
                py,
                runs.iter().map(|r| {
                    status
                        .get(&r.id())
                        .and_then(|s| s.best_fitness)
                        .unwrap_or(f64::NAN)
                }),
            ),
        )?;
        out.set_item(
            "best_robot",
            nullable_ints(
                py,
                &runs
                    .iter()
                    .map(|r| status.get(&r.id()).and_then(|s| s.best_robot))
                    .collect::<Vec<_>>(),
            )?,
        )?;
        out.set_item(
            "created_at",
            strs(py, runs.iter().map(|r| r.row.created_at.clone()))?,
        )?;
        Ok(out)
    }

    /// One row per started generation: terrain, goal, sensor, the stored statistics (NaN
    /// until it finishes) and the robots stored so far with their median fitness.
    #[pyo3(signature = (run_id = None))]
    fn generations_columns<'py>(
        &self,
        py: Python<'py>,
        run_id: Option<i64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let store = self.store.clone();
        let (gens, stats) = self.block(py, async move {
            Ok((
                store.generations(run_id).await?,
                store.generation_stats(run_id).await?,
            ))
        })?;
        let stats: BTreeMap<(i64, u32), _> = stats
            .into_iter()
            .map(|s| ((s.run_id, s.generation), s))
            .collect();
        let terrains = gens
            .iter()
            .map(|g| self.store.terrain(g))
            .collect::<Result<Vec<_>, _>>()
            .map_err(errors::store)?;
        let out = PyDict::new(py);
        out.set_item("run_id", ints(py, gens.iter().map(|g| g.run_id)))?;
        out.set_item(
            "generation",
            ints(py, gens.iter().map(|g| i64::from(g.generation))),
        )?;
        out.set_item(
            "terrain_kind",
            strs(
                py,
                terrains.iter().map(|t| match t {
                    lamarck::terrain::Terrain::Flat => "flat".to_string(),
                    lamarck::terrain::Terrain::Rugged(_) => "rugged".to_string(),
                }),
            )?,
        )?;
        out.set_item(
            "terrain",
            PyList::new(
                py,
                terrains
                    .iter()
                    .map(|t| terrain_value(py, t))
                    .collect::<PyResult<Vec<_>>>()?,
            )?,
        )?;
        out.set_item(
            "goal",
            strs(
                py,
                gens.iter().map(|g| match g.goal {
                    lamarck::episode::Goal::Right => "right".to_string(),
                    lamarck::episode::Goal::Left => "left".to_string(),
                }),
            )?,
        )?;
        out.set_item(
            "sensor",
            Array1::from_iter(gens.iter().map(|g| g.sensor)).into_pyarray(py),
        )?;
        out.set_item(
            "finished",
            Array1::from_iter(gens.iter().map(|g| g.is_finished())).into_pyarray(py),
        )?;
        out.set_item(
            "mean_fitness",
            floats(
                py,
                gens.iter()
                    .map(|g| g.stats.as_ref().map_or(f64::NAN, |s| s.mean)),
            ),
        )?;
        out.set_item(
            "best_fitness",
            floats(
                py,
                gens.iter()
                    .map(|g| g.stats.as_ref().map_or(f64::NAN, |s| s.best)),
            ),
        )?;
        out.set_item(
            "mean_before_fitness",
            floats(
                py,
                gens.iter().map(|g| {
                    g.stats
                        .as_ref()
                        .and_then(|s| s.mean_before)
                        .unwrap_or(f64::NAN)
                }),
            ),
        )?;
        let stat = |g: &lamarck::store::GenerationRow| stats.get(&(g.run_id, g.generation));
        out.set_item(
            "robots",
            ints(
                py,
                gens.iter()
                    .map(|g| stat(g).map_or(0, |s| i64::from(s.robots))),
            ),
        )?;
        out.set_item(
            "median_fitness",
            floats(
                py,
                gens.iter().map(|g| stat(g).map_or(f64::NAN, |s| s.median)),
            ),
        )?;
        Ok(out)
    }

    /// One row per stored robot, without genomes.
    #[pyo3(signature = (run_id = None))]
    fn robots_columns<'py>(
        &self,
        py: Python<'py>,
        run_id: Option<i64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let store = self.store.clone();
        let c = self.block(py, async move { store.robot_columns(run_id).await })?;
        let out = PyDict::new(py);
        out.set_item("robot_id", c.id.into_pyarray(py))?;
        out.set_item("run_id", c.run_id.into_pyarray(py))?;
        out.set_item(
            "generation",
            ints(py, c.generation.iter().map(|&g| i64::from(g))),
        )?;
        out.set_item("slot", ints(py, c.slot.iter().map(|&s| i64::from(s))))?;
        out.set_item("parent_id", nullable_ints(py, &c.parent_id)?)?;
        out.set_item("body", PyList::new(py, &c.body)?)?;
        out.set_item("fitness", c.fitness.into_pyarray(py))?;
        out.set_item(
            "before_fitness",
            floats(py, c.before_fitness.iter().map(|f| f.unwrap_or(f64::NAN))),
        )?;
        out.set_item("seed", c.seed.into_pyarray(py))?;
        out.set_item("own_genome", c.own_genome.into_pyarray(py))?;
        Ok(out)
    }

    /// One row per stored trial, without genomes.
    #[pyo3(signature = (run_id = None, robot_id = None))]
    fn trials_columns<'py>(
        &self,
        py: Python<'py>,
        run_id: Option<i64>,
        robot_id: Option<i64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let store = self.store.clone();
        let c = self.block(
            py,
            async move { store.trial_columns(run_id, robot_id).await },
        )?;
        let out = PyDict::new(py);
        out.set_item("trial_id", c.id.into_pyarray(py))?;
        out.set_item("robot_id", c.robot_id.into_pyarray(py))?;
        out.set_item("idx", ints(py, c.idx.iter().map(|&i| i64::from(i))))?;
        out.set_item(
            "kind",
            strs(py, c.kind.iter().map(|k| k.as_str().to_string()))?,
        )?;
        out.set_item("source_trial_id", nullable_ints(py, &c.source_trial_id)?)?;
        out.set_item("fitness", c.fitness.into_pyarray(py))?;
        Ok(out)
    }

    /// A robot's ancestry: the robot, then its parent, back to generation 0.
    fn ancestry_columns<'py>(
        &self,
        py: Python<'py>,
        robot_id: i64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let store = self.store.clone();
        let steps = self.block(py, async move { store.lineage(robot_id).await })?;
        let out = PyDict::new(py);
        out.set_item("depth", ints(py, 0..steps.len() as i64))?;
        out.set_item("robot_id", ints(py, steps.iter().map(|s| s.robot_id)))?;
        out.set_item("run_id", ints(py, steps.iter().map(|s| s.run_id)))?;
        out.set_item(
            "generation",
            ints(py, steps.iter().map(|s| i64::from(s.generation))),
        )?;
        out.set_item("slot", ints(py, steps.iter().map(|s| i64::from(s.slot))))?;
        out.set_item("body", strs(py, steps.iter().map(|s| s.body.clone()))?)?;
        out.set_item("fitness", floats(py, steps.iter().map(|s| s.fitness)))?;
        out.set_item(
            "before_fitness",
            floats(
                py,
                steps.iter().map(|s| s.before_fitness.unwrap_or(f64::NAN)),
            ),
        )?;
        out.set_item(
            "inherited_trials",
            ints(py, steps.iter().map(|s| i64::from(s.inherited_trials))),
        )?;
        out.set_item(
            "inherited_improved",
            ints(py, steps.iter().map(|s| i64::from(s.inherited_improved))),
        )?;
        Ok(out)
    }

    /// The genome of a trial, or of a robot's best trial (the one its fitness is).
    #[pyo3(signature = (robot_id = None, trial_id = None))]
    fn genome<'py>(
        &self,
        py: Python<'py>,
        robot_id: Option<i64>,
        trial_id: Option<i64>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let store = self.store.clone();
        let trial: TrialRow = match (robot_id, trial_id) {
            (Some(_), Some(_)) | (None, None) => {
                return Err(PyValueError::new_err(
                    "give exactly one of robot_id (its best trial's genome) and trial_id",
                ));
            }
            (None, Some(t)) => {
                // Trial ids are derived: (robot id << 14) | index (docs/schema.md).
                let (robot, idx) = (t >> lamarck::ids::TRIAL_BITS, lamarck::ids::trial_index(t));
                let genome = self
                    .block(py, async move { store.trial_genome(robot, idx).await })?
                    .ok_or_else(|| not_stored(&self.path, format!("trial {t}")))?;
                return Ok(genome.into_pyarray(py));
            }
            (Some(r), None) => {
                let robot = self
                    .block(py, async move { store.stored_robot(r).await })?
                    .ok_or_else(|| not_stored(&self.path, format!("robot {r}")))?;
                let trials: Vec<_> = robot.trials.iter().map(TrialRow::to_trial).collect();
                let best = best_of(&trials)
                    .ok_or_else(|| {
                        errors::DatabaseError::new_err(format!("robot {r} has no trials"))
                    })?
                    .index;
                robot.trials[best].clone()
            }
        };
        Ok(trial.trial.genome.into_pyarray(py))
    }

    /// A generation's terrain: "flat" or its rugged profile's 100 steps (for `evaluate`).
    fn terrain<'py>(
        &self,
        py: Python<'py>,
        run_id: i64,
        generation: u32,
    ) -> PyResult<Bound<'py, PyAny>> {
        let store = self.store.clone();
        let g = self
            .block(
                py,
                async move { store.generation(run_id, generation).await },
            )?
            .ok_or_else(|| {
                not_stored(
                    &self.path,
                    format!("generation {generation} of run {run_id}"),
                )
            })?;
        terrain_value(py, &self.store.terrain(&g).map_err(errors::store)?)
    }

    /// Re-simulates a stored trial with its run's own settings (as `lamarck replay`): the
    /// robot's best trial, or trial `trial` of it. Returns (fitness, stored fitness, how).
    #[pyo3(signature = (robot_id, trial = None))]
    fn replay(
        &self,
        py: Python<'_>,
        robot_id: i64,
        trial: Option<u32>,
    ) -> PyResult<(f64, f64, String)> {
        let choice = trial.map_or(TrialChoice::Best, TrialChoice::Index);
        let path = self.path.clone();
        py.detach(|| {
            self.rt.block_on(async move {
                let t = load_trial(&path, robot_id, choice).await?;
                if t.world != lamarck::world::WORLD_VERSION {
                    return Err(lamarck::report::ReportError::OtherWorld {
                        what: format!("robot {robot_id}"),
                        stored: t.world,
                        current: lamarck::world::WORLD_VERSION,
                    });
                }
                let (fitness, how) = resimulate(&t, &mut |_| {})?;
                Ok((fitness, t.trial().trial.fitness, how))
            })
        })
        .map_err(errors::report)
    }

    /// Any SQL query over the read-only connection, as (column names, columns).
    fn sql_columns<'py>(
        &self,
        py: Python<'py>,
        query: &str,
    ) -> PyResult<(Vec<String>, Bound<'py, PyList>)> {
        let store = self.store.clone();
        let q = query.to_string();
        let table = self.block(py, async move { store.select(&q).await })?;
        let mut names = Vec::new();
        let cols = PyList::empty(py);
        for (name, values) in table.columns {
            names.push(name);
            let v: Bound<'py, PyAny> = match values {
                Values::Int(v) => nullable_ints(py, &v)?,
                Values::Real(v) => floats(py, v.iter().map(|x| x.unwrap_or(f64::NAN))).into_any(),
                Values::Text(v) => PyList::new(py, v)?.into_any(),
                Values::Blob(v) => PyList::new(
                    py,
                    v.iter().map(|b| b.as_ref().map(|b| PyBytes::new(py, b))),
                )?
                .into_any(),
            };
            cols.append(v)?;
        }
        Ok((names, cols))
    }
}

fn not_stored(path: &std::path::Path, what: String) -> PyErr {
    PyValueError::new_err(format!("{}: {what} is not stored", path.display()))
}

fn ints<'py>(py: Python<'py>, v: impl Iterator<Item = i64>) -> Bound<'py, numpy::PyArray1<i64>> {
    Array1::from_iter(v).into_pyarray(py)
}

fn floats<'py>(py: Python<'py>, v: impl Iterator<Item = f64>) -> Bound<'py, numpy::PyArray1<f64>> {
    Array1::from_iter(v).into_pyarray(py)
}

fn strs<'py>(py: Python<'py>, v: impl Iterator<Item = String>) -> PyResult<Bound<'py, PyList>> {
    PyList::new(py, v)
}

/// Integers that may be NULL: an int64 array if none is, else ("nullable", values, mask),
/// which the Python side makes a pandas `Int64` column.
fn nullable_ints<'py>(py: Python<'py>, v: &[Option<i64>]) -> PyResult<Bound<'py, PyAny>> {
    if v.iter().all(Option::is_some) {
        return Ok(ints(py, v.iter().map(|x| x.unwrap_or_default())).into_any());
    }
    let values = ints(py, v.iter().map(|x| x.unwrap_or_default()));
    let mask = Array1::from_iter(v.iter().map(Option::is_none)).into_pyarray(py);
    Ok(("nullable", values, mask).into_pyobject(py)?.into_any())
}
