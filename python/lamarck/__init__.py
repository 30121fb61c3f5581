"""lamarck: voxel soft robots on a Rust world, from Python.

The world, episodes and lineage databases of the lamarck tool (this package binds the same
Rust library its CLI runs), for researchers who write their own controllers, learners and
evolutionary loops in Python:

Episodes of a fixed genome (the modular brain of SPEC §3, 321 numbers in [-1, 1], 331 with
the direction sensor):

    >>> import lamarck, numpy as np
    >>> body = "00000/00000/03330/01010/01010"
    >>> g = np.random.default_rng(0).uniform(-1, 1, lamarck.genome_size())
    >>> lamarck.evaluate(body, g)                      # fitness in voxels, as `lamarck evaluate`
    >>> lamarck.evaluate_many(body, np.stack([g, -g]))  # Rust threads, GIL released
    >>> r = lamarck.rollout(body, g); r.corners.shape   # (501, corners, 2) positions

A gymnasium environment, registered on import (observation: the per-actuator inputs,
(actuators, 30 or 31) float32; action: one value in [0, 1] per actuator, u = 0.6 + a;
reward: progress towards the goal per control step, in voxels):

    >>> import gymnasium as gym
    >>> env = gym.make("lamarck/Walker-v0", body=body, terrain="rugged")
    >>> envs = gym.make_vec("lamarck/Walker-v0", num_envs=8, vectorization_mode="vector_entry_point", body=body)

The lineage database of `lamarck run`, read-only, as pandas DataFrames:

    >>> db = lamarck.open("lineage.db")
    >>> db.runs(); db.generations(); db.robots(run_id=1); db.trials(robot_id=268468225)
    >>> db.ancestry(268468225); db.genome(robot_id=268468225); db.sql("SELECT ...")

And the evolution itself: `lamarck.run("scenario.toml", "lineage.db")`.

Bad arguments raise ValueError (TypeError for a value of the wrong kind) naming what was
wrong and what would be valid; database problems raise lamarck.DatabaseError, a missing file
FileNotFoundError.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Sequence, Union

import numpy as np

from . import _lamarck
from ._lamarck import (
    DT,
    INPUTS,
    INPUTS_WITH_SENSOR,
    VOXEL,
    WORLD_VERSION,
    Brain,
    DatabaseError,
    check_body,
    evaluate,
    evaluate_many,
    genome_size,
)
from .database import Database, open
from .envs import WalkerEnv, WalkerVecEnv, register_envs

__version__: str = _lamarck.__version__

Body = Union[str, "np.ndarray", Sequence[Sequence[int]]]
"""A body: its text form ("00300/01330/11111/01010/01010", row 0 at the top) or a 5×5 array
of cell codes (0 empty, 1 rigid, 2 soft, 3 horizontal actuator, 4 vertical actuator: the
codes of EvoGym's body arrays)."""

Terrain = Union[str, Sequence[int]]
"""A terrain: "flat", "rugged" (a profile drawn from the seed, as `lamarck evaluate
--terrain rugged --seed S`), or a rugged profile's 100 steps (`Database.terrain`)."""


@dataclass(frozen=True)
class Rollout:
    """One recorded episode of a fixed genome (see `rollout`)."""

    fitness: float
    """The episode's fitness, equal to `evaluate`'s (voxels towards the goal)."""
    corners: np.ndarray
    """(steps + 1, corners, 2) float64: every corner mass's (x, y) in metres after the world
    is built and after every step; NaN rows after a diverged step."""
    observations: np.ndarray
    """(control steps, actuators, inputs) float32: what the brain saw at each decision."""
    actions: np.ndarray
    """(control steps, actuators) float32: what it did, a ∈ [0, 1] (u = 0.6 + a)."""
    grid_points: np.ndarray
    """(corners, 2) int64: each corner's (row, column) on the body's grid points."""
    steps_run: int
    """Simulation steps taken (fewer than asked only if the simulation diverged)."""
    diverged: bool
    """Whether the simulation diverged (the episode is then scored before that step)."""

    @property
    def mean_x(self) -> np.ndarray:
        """Mean corner x per step, metres (its change / VOXEL is the fitness curve)."""
        return self.corners[:, :, 0].mean(axis=1)


def rollout(
    body: Body,
    genome: Any,
    terrain: Terrain = "flat",
    seed: int = 1,
    goal: str = "right",
    sensor: bool = False,
    steps: int = 500,
) -> Rollout:
    """One episode of a fixed genome, recorded for plotting and analysis.

    Takes `evaluate`'s arguments and returns a `Rollout`: the same fitness, bit for bit,
    with the corner positions per step (shape (steps + 1, corners, 2), metres), the
    observations and the actions (a ∈ [0, 1]) at each control step.
    """
    return Rollout(**_lamarck.rollout(body, genome, terrain, seed, goal, sensor, steps))


def run(
    scenario: str | os.PathLike[str],
    db: str | os.PathLike[str],
    threads: int | None = None,
    seed: int | None = None,
    task_index: int | None = None,
) -> dict:
    """Run, or continue, every run of a scenario file into a lineage database, as `lamarck
    run SCENARIO --db DB` does (the database is created if missing; runs already finished
    are skipped, unfinished ones resume where they stopped).

    threads: compute threads (None: every core). seed: overrides the scenario's master seed.
    task_index: run only this task of `lamarck tasks` (for job arrays).
    The GIL is released while it runs. Ctrl-C stops it cleanly: robots stop between trials,
    every finished robot is stored, and KeyboardInterrupt is raised once the database is
    closed; the same call continues it. Returns a summary: finished, runs, robots and trials
    computed by this call, seconds, threads.
    """
    return _lamarck.run(os.fspath(scenario), os.fspath(db), threads, seed, task_index)


register_envs()

__all__ = [
    "Body",
    "Brain",
    "DT",
    "Database",
    "DatabaseError",
    "INPUTS",
    "INPUTS_WITH_SENSOR",
    "Rollout",
    "Terrain",
    "VOXEL",
    "WORLD_VERSION",
    "WalkerEnv",
    "WalkerVecEnv",
    "__version__",
    "check_body",
    "evaluate",
    "evaluate_many",
    "genome_size",
    "open",
    "rollout",
    "run",
]
