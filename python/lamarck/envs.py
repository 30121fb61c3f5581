"""The gymnasium environments on lamarck's world: `lamarck/Walker-v0` (`WalkerEnv`) and its
vectorised form (`WalkerVecEnv`, also `gymnasium.make_vec("lamarck/Walker-v0", num_envs=N,
vectorization_mode="vector_entry_point", ...)`), which steps N robots in Rust threads per
call.

One `step` is one control step: the action is held for `control_every` simulation steps of
0.01 s (5 by default, as in the paper, so a 500-step episode is 100 environment steps; pass
control_every=1 to act at every simulation step as EvoGym's environments do).

Observation: SPEC §3's inputs of every actuated voxel, stacked, (actuators, 30) float32, or
(actuators, 31) with sensor=True; per actuator, in order: the 9 areas of its 3×3
neighbourhood / L² (≈1 at rest, 0 for an empty cell), 18 mean corner velocities (tanh of
m/s), touch (0 or 1), the direction sensor (±1, sensor only), sin and cos of the 25-step
clock. Action: one value a ∈ [0, 1] per actuator; the actuator's target length is
u = 0.6 + a voxel lengths. Reward: the change in progress (the mean corner x's displacement
towards the goal, in voxels) over the control step, so an episode's rewards sum to its
fitness. `terminated` when the simulation diverged (the episode is scored before the
diverging step), `truncated` when its steps are done. `info["progress"]` is the fitness so
far, exactly as `lamarck.evaluate` computes it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _lamarck

WALKER = "00000/00000/03330/01010/01010"
"""The default body: EvoGym's walker shape (a three-actuator top on two legs)."""

ENV_ID = "lamarck/Walker-v0"


def observation_space(actuators: int, inputs: int) -> spaces.Box:
    """The Box of one robot's observation: areas are unbounded above (≈1 at rest), every
    other input lies in [-1, 1] (touch in [0, 1])."""
    low = np.full((actuators, inputs), -1.0, dtype=np.float32)
    high = np.ones((actuators, inputs), dtype=np.float32)
    low[:, :9] = -np.inf
    high[:, :9] = np.inf
    low[:, 27] = 0.0
    return spaces.Box(low=low, high=high, dtype=np.float32)


def action_space(actuators: int) -> spaces.Box:
    """One value in [0, 1] per actuator (u = 0.6 + a)."""
    return spaces.Box(low=0.0, high=1.0, shape=(actuators,), dtype=np.float32)


class WalkerEnv(gym.Env):
    """One voxel robot walking towards a goal on lamarck's world (see the module's doc).

    body: text form or a 5×5 array of cell codes (default: the walker 00000/00000/03330/
    01010/01010). terrain: "flat", "rugged" (a profile drawn from the reset seed, or from
    `seed` before the first seeded reset; as `lamarck.evaluate(terrain="rugged", seed=S)`),
    or a rugged profile's 100 steps. goal: "right" or "left". sensor: add the direction
    input. steps: simulation steps per episode. control_every: simulation steps per
    environment step.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        body: Any = WALKER,
        terrain: Any = "flat",
        goal: str = "right",
        sensor: bool = False,
        steps: int = 500,
        control_every: int = 5,
        seed: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise ValueError(
                f"render_mode {render_mode!r} is not supported: lamarck's environments do not "
                "render; plot lamarck.rollout(...).corners, or write a GIF with `lamarck replay`"
            )
        self._walker = _lamarck.Walker(body, terrain, seed, goal, sensor, steps, control_every)
        self.render_mode = None
        self.body: str = self._walker.body
        self.goal = goal
        self.sensor = sensor
        self.steps = self._walker.steps
        self.control_every = self._walker.control_every
        self.observation_space = observation_space(self._walker.actuators, self._walker.inputs)
        self.action_space = action_space(self._walker.actuators)
        self._over = True

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Back to step 0. With a seed, a "rugged" environment walks that seed's profile
        (the same ground as `lamarck.evaluate(terrain="rugged", seed=seed)`); without one
        it keeps the current ground. The world itself is deterministic: the same seed and
        actions give the same episode, bit for bit."""
        super().reset(seed=seed)
        obs = self._walker.reset(seed)
        self._over = False
        return obs, {"progress": 0.0, "step": 0}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._over:
            raise gym.error.ResetNeeded(
                "the episode is over (or was never started): call reset() before step()"
            )
        obs, reward, terminated, truncated = self._walker.step(action)
        self._over = terminated or truncated
        info = {"progress": self._walker.progress, "step": self._walker.step_index}
        return obs, reward, terminated, truncated, info

    @property
    def progress(self) -> float:
        """Voxels towards the goal since step 0: the fitness so far."""
        return self._walker.progress

    @property
    def terrain(self) -> Any:
        """The current episode's ground: "flat" or a rugged profile's steps."""
        return self._walker.terrain

    def corner_positions(self) -> np.ndarray:
        """Every corner mass's (x, y) now, metres, (corners, 2)."""
        return self._walker.corner_positions()

    def terrain_columns(self) -> tuple[list[int], int]:
        """The current ground as column heights in voxels (column i spans x from x0 + i to
        x0 + i + 1 voxels) and x0, the x of column 0's left edge, in voxels."""
        return self._walker.terrain_columns()


class WalkerVecEnv(VectorEnv):
    """N robots of one body stepped together in Rust threads (the GIL released), with
    gymnasium's next-step autoreset: a robot whose episode ended at one call is reset at the
    next, which ignores its action and returns its new first observation with reward 0.

    Takes `WalkerEnv`'s arguments, plus num_envs and threads (None: every core). With a
    reset seed s, robot i of a "rugged" environment walks the profile of seed s + i; each
    autoreset then moves it on by num_envs (s + i + num_envs, ...), so the episodes of one
    seeded run are reproducible and every robot's ground is new.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        body: Any = WALKER,
        terrain: Any = "flat",
        goal: str = "right",
        sensor: bool = False,
        steps: int = 500,
        control_every: int = 5,
        seed: int | None = None,
        threads: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r} is not supported (see WalkerEnv)")
        self._vec = _lamarck.VecWalker(
            num_envs, body, terrain, seed, goal, sensor, steps, control_every, threads
        )
        self.num_envs = self._vec.num_envs
        self.render_mode = None
        self.steps = self._vec.steps
        self.control_every = self._vec.control_every
        self.single_observation_space = observation_space(self._vec.actuators, self._vec.inputs)
        self.single_action_space = action_space(self._vec.actuators)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._started = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        # gymnasium seeds the vector's own generator from an int only; per-robot seeds (a
        # list) go to the robots alone.
        super().reset(seed=seed if isinstance(seed, int) else None)
        obs = self._vec.reset(seed)
        self._started = True
        return obs, {"progress": self._vec.progress}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        obs, rewards, terminated, truncated, progress = self._vec.step(actions)
        return obs, rewards, terminated, truncated, {"progress": progress}

    @property
    def threads(self) -> int:
        """Threads each step uses."""
        return self._vec.threads


def register_envs() -> None:
    """Registers `lamarck/Walker-v0` (done when lamarck is imported)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="lamarck.envs:WalkerEnv",
            vector_entry_point="lamarck.envs:WalkerVecEnv",
            disable_env_checker=False,
        )
