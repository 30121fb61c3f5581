"""Type stubs of the native module (python/src/); lamarck/__init__.py documents the API."""

from typing import Any, Sequence

import numpy as np

__version__: str
WORLD_VERSION: int
VOXEL: float
DT: float
INPUTS: int
INPUTS_WITH_SENSOR: int

class DatabaseError(Exception): ...

def evaluate(
    body: Any,
    genome: Any,
    terrain: str | Sequence[int] = "flat",
    seed: int = 1,
    goal: str = "right",
    sensor: bool = False,
    steps: int = 500,
) -> float: ...
def rollout(
    body: Any,
    genome: Any,
    terrain: str | Sequence[int] = "flat",
    seed: int = 1,
    goal: str = "right",
    sensor: bool = False,
    steps: int = 500,
) -> dict[str, Any]: ...
def evaluate_many(
    bodies: Any,
    genomes: Any,
    terrain: str | Sequence[int] = "flat",
    seed: int = 1,
    goal: str = "right",
    sensor: bool = False,
    steps: int = 500,
    threads: int | None = None,
) -> np.ndarray: ...
def genome_size(sensor: bool = False) -> int: ...
def check_body(body: Any) -> str: ...
def run(
    scenario: str,
    db: str,
    threads: int | None = None,
    seed: int | None = None,
    task_index: int | None = None,
) -> dict[str, Any]: ...

class Brain:
    inputs: int
    def __init__(self, genome: Any, sensor: bool = False) -> None: ...
    def act(self, observation: np.ndarray) -> np.ndarray: ...
    def __call__(self, observation: np.ndarray) -> np.ndarray: ...

class Walker:
    progress: float
    step_index: int
    actuators: int
    inputs: int
    steps: int
    control_every: int
    body: str
    terrain: Any
    def __init__(
        self,
        body: Any,
        terrain: Any = None,
        seed: int | None = None,
        goal: str = "right",
        sensor: bool = False,
        steps: int = 500,
        control_every: int = 5,
    ) -> None: ...
    def reset(self, seed: int | None = None) -> np.ndarray: ...
    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool]: ...
    def observation(self) -> np.ndarray: ...
    def corner_positions(self) -> np.ndarray: ...
    def terrain_columns(self) -> tuple[list[int], int]: ...

class VecWalker:
    progress: np.ndarray
    num_envs: int
    actuators: int
    inputs: int
    steps: int
    control_every: int
    threads: int
    def __init__(
        self,
        num_envs: int,
        body: Any,
        terrain: Any = None,
        seed: int | None = None,
        goal: str = "right",
        sensor: bool = False,
        steps: int = 500,
        control_every: int = 5,
        threads: int | None = None,
    ) -> None: ...
    def reset(self, seed: int | Sequence[int | None] | None = None) -> np.ndarray: ...
    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]: ...
    def observations(self) -> np.ndarray: ...

class Database:
    path: str
    world_version: int
    def __init__(self, path: str) -> None: ...
    def close(self) -> None: ...
    def runs_columns(self) -> dict[str, Any]: ...
    def generations_columns(self, run_id: int | None = None) -> dict[str, Any]: ...
    def robots_columns(self, run_id: int | None = None) -> dict[str, Any]: ...
    def trials_columns(self, run_id: int | None = None, robot_id: int | None = None) -> dict[str, Any]: ...
    def ancestry_columns(self, robot_id: int) -> dict[str, Any]: ...
    def genome(self, robot_id: int | None = None, trial_id: int | None = None) -> np.ndarray: ...
    def terrain(self, run_id: int, generation: int) -> Any: ...
    def replay(self, robot_id: int, trial: int | None = None) -> tuple[float, float, str]: ...
    def sql_columns(self, query: str) -> tuple[list[str], list[Any]]: ...
