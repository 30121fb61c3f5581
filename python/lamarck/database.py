"""A lineage database (the SQLite file `lamarck run` writes) as pandas DataFrames.

`lamarck.open(path)` opens it read-only with the store's own read-only open, the one the
CLI's readers (`status`, `lineage`, `export`, `report`) use: nothing is ever written or
created, and reading while a run writes is safe (each query reads one consistent snapshot).
docs/schema.md describes every table and column.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import pandas as pd

from . import _lamarck


def _frame(columns: dict[str, Any]) -> pd.DataFrame:
    """Columns from the native module: arrays and lists as they are, ("nullable", values,
    mask) as pandas' nullable Int64."""
    out = {}
    for name, col in columns.items():
        if isinstance(col, tuple) and len(col) == 3 and col[0] == "nullable":
            out[name] = pd.arrays.IntegerArray(col[1], col[2])
        else:
            out[name] = col
    return pd.DataFrame(out)


class Database:
    """A lineage database opened read-only (see `lamarck.open`)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self._db = _lamarck.Database(os.fspath(path))

    @property
    def path(self) -> str:
        """The database file."""
        return os.fspath(self._db.path)

    @property
    def world_version(self) -> int:
        """The world version its runs were simulated in (see lamarck.WORLD_VERSION)."""
        return self._db.world_version

    def runs(self) -> pd.DataFrame:
        """One row per run: run_id, scenario, condition (and its learner, inheritance,
        environment, change, sensor), repetition, seed (uint64), status as `lamarck status`
        shows it (running while a process holds the database's writer lock, stopped when
        stored as running but its writer is gone — `lamarck resume --db` continues it —,
        interrupted, finished), stored_status (`runs.status` itself), generations_done,
        generations (planned), robots stored, best_fitness and best_robot, created_at."""
        return _frame(self._db.runs_columns())

    def generations(self, run_id: int | None = None) -> pd.DataFrame:
        """One row per started generation (of one run, or all): run_id, generation,
        terrain_kind, terrain ("flat" or the rugged profile's steps, usable as `evaluate`'s
        terrain), goal, sensor, finished, the stored mean/best/mean-before fitness (NaN
        until the generation finishes), and robots stored so far with their median."""
        return _frame(self._db.generations_columns(run_id))

    def robots(self, run_id: int | None = None) -> pd.DataFrame:
        """One row per stored robot (of one run, or all), in id order: robot_id, run_id,
        condition, repetition, generation, slot, parent_id (<NA> in generation 0), body,
        fitness, before_fitness, seed (uint64), own_genome (False for Lamarckian offspring,
        which start from inherited trials instead). Genomes: `genome`."""
        robots = _frame(self._db.robots_columns(run_id))
        runs = self.runs()[["run_id", "condition", "repetition"]]
        robots = robots.merge(runs, on="run_id", how="left", sort=False)
        order = ["robot_id", "run_id", "condition", "repetition", "generation", "slot"]
        return robots[order + [c for c in robots.columns if c not in order]]

    def trials(self, run_id: int | None = None, robot_id: int | None = None) -> pd.DataFrame:
        """One row per stored trial (of one robot, one run, or all), in id order: trial_id,
        robot_id, idx, kind (initial, inherited, suggested, episode), source_trial_id (the
        parent's trial an inherited trial copies, else <NA>), fitness. Genomes: `genome`."""
        trials = _frame(self._db.trials_columns(run_id, robot_id))
        trials["kind"] = pd.Categorical(
            trials["kind"], categories=["initial", "inherited", "suggested", "episode"]
        )
        return trials

    def ancestry(self, robot_id: int) -> pd.DataFrame:
        """A robot's ancestry, the robot first (depth 0), then its parent, back to generation
        0: depth, robot_id, run_id, generation, slot, body, fitness, before_fitness,
        inherited_trials and inherited_improved (as `lamarck lineage` prints)."""
        return _frame(self._db.ancestry_columns(robot_id))

    def genome(self, robot_id: int | None = None, trial_id: int | None = None) -> np.ndarray:
        """A stored genome as float64, exactly as stored: a trial's, or a robot's best
        trial's (the one its fitness is). Usable with `lamarck.evaluate` with the
        generation's terrain, goal and sensor; for BO trials that gives the stored fitness
        when the run's scenario keeps SPEC's episode settings (`replay` re-simulates with
        the run's own settings). RL trials hold the actor at the episode's start, which then
        learned during it."""
        return self._db.genome(robot_id, trial_id)

    def terrain(self, run_id: int, generation: int) -> Any:
        """A generation's terrain for `lamarck.evaluate`: "flat" or its profile's steps."""
        return self._db.terrain(run_id, generation)

    def replay(self, robot_id: int, trial: int | None = None) -> dict[str, Any]:
        """Re-simulates a stored trial with its run's own settings, as `lamarck replay`
        does: the robot's best trial, or the trial with index `trial`. Returns fitness (the
        re-simulated one), stored_fitness and how it was re-simulated; the two fitnesses are
        equal bit for bit unless the database was written by another build."""
        fitness, stored, how = self._db.replay(robot_id, trial)
        return {"fitness": fitness, "stored_fitness": stored, "method": how}

    def sql(self, query: str) -> pd.DataFrame:
        """Any SQL query, over a read-only connection (SQLite refuses every write), as a
        DataFrame; integer columns with NULLs are nullable Int64, BLOBs bytes (a genome BLOB
        is little-endian float64: np.frombuffer(b, "<f8"))."""
        names, columns = self._db.sql_columns(query)
        # By position: a query may name two columns alike (SELECT a.id, b.id ...).
        frame = _frame(dict(enumerate(columns)))
        frame.columns = names
        return frame

    def close(self) -> None:
        """Closes the connections."""
        self._db.close()

    def __enter__(self) -> Database:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"lamarck.Database({self.path!r})"


def open(path: str | os.PathLike[str]) -> Database:
    """Opens a lineage database read-only: FileNotFoundError if it does not exist (nothing
    is created), lamarck.DatabaseError if it is not a lamarck database, was written by a
    newer lamarck, or cannot be read."""
    return Database(path)
