"""The gymnasium environments: check_env, the episode they step is evaluate's, and the
vectorised form is N of the single one."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lamarck

from conftest import WALKER

BODY = "00300/01330/11111/01010/01010"


# Areas (inputs 0-8) have no upper bound (≈1 at rest): the checker's advice on infinite
# bounds is expected.
@pytest.mark.filterwarnings("ignore:.*infinity.*")
@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(body=BODY, terrain="rugged", seed=3, goal="left", sensor=True),
        dict(body=BODY, control_every=1, steps=40),
    ],
    ids=["walker", "rugged-left-sensor", "control-every-step"],
)
def test_check_env_passes(kw):
    # gym.make wraps the environment in gymnasium's own passive checker too.
    env = gym.make("lamarck/Walker-v0", **kw)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    env.close()


def drive(env: gym.Env, brain: lamarck.Brain, seed: int | None = None):
    obs, info = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(brain.act(obs))
        total += reward
        steps += 1
        if terminated or truncated:
            return info, total, steps, terminated, truncated


@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(terrain="rugged", goal="left"),
        dict(terrain="rugged", sensor=True, steps=333),
    ],
)
def test_driven_by_the_brain_the_environment_scores_as_evaluate(kw):
    sensor = kw.get("sensor", False)
    genome = np.random.default_rng(9).uniform(-1, 1, lamarck.genome_size(sensor))
    env = gym.make("lamarck/Walker-v0", body=BODY, **kw)
    info, total, steps, terminated, truncated = drive(env, lamarck.Brain(genome, sensor), seed=7)
    evaluate_kw = {k: v for k, v in kw.items()}
    evaluate_kw.setdefault("terrain", "flat")
    fitness = lamarck.evaluate(BODY, genome, seed=7, **evaluate_kw)
    assert info["progress"] == fitness
    assert total == pytest.approx(fitness, rel=1e-9, abs=1e-12)
    assert truncated and not terminated
    assert steps == -(-kw.get("steps", 500) // 5)
    assert info["step"] == kw.get("steps", 500)


def test_reset_with_a_seed_is_reproducible_and_picks_the_ground():
    env = lamarck.WalkerEnv(body=BODY, terrain="rugged")
    rng = np.random.default_rng(0)
    actions = rng.uniform(0, 1, (20, 3)).astype(np.float32)

    def episode(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            out.append(env.step(a)[0])
        return np.stack(out), env.progress, env.terrain

    a, pa, ta = episode(5)
    b, pb, tb = episode(5)
    c, pc, tc = episode(6)
    assert (a == b).all() and pa == pb and ta == tb
    assert ta != tc
    assert ta == lamarck.WalkerEnv(terrain="rugged", seed=5).terrain
    # Without a seed the current ground stays.
    env.reset()
    assert env.terrain == tc


def test_stepping_past_the_end_needs_a_reset():
    env = lamarck.WalkerEnv(steps=10)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(3, np.float32))
    env.reset()
    assert env.step(np.zeros(3))[3] is False
    assert env.step(np.ones(3))[3] is True
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(3, np.float32))


def test_acting_every_step_is_evogyms_cadence():
    env = lamarck.WalkerEnv(control_every=1, steps=30)
    env.reset()
    n = 0
    while not env.step(env.action_space.sample())[3]:
        n += 1
    assert n + 1 == 30


def test_make_vec_gives_the_vector_environment():
    envs = gym.make_vec("lamarck/Walker-v0", num_envs=3, vectorization_mode="vector_entry_point", body=BODY)
    assert isinstance(envs, lamarck.WalkerVecEnv)
    assert envs.observation_space.shape == (3, 3, 30)
    assert envs.action_space.shape == (3, 3)
    obs, _ = envs.reset(seed=0)
    assert envs.observation_space.contains(obs)
    obs, rewards, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert rewards.shape == (3,) and terminated.dtype == bool and info["progress"].shape == (3,)
    envs.close()


@pytest.mark.parametrize("threads", [1, 2])
def test_the_vector_environment_steps_n_single_ones(threads):
    n, steps = 4, 60
    vec = lamarck.WalkerVecEnv(n, body=BODY, terrain="rugged", steps=steps, threads=threads)
    singles = [lamarck.WalkerEnv(body=BODY, terrain="rugged", steps=steps) for _ in range(n)]
    rng = np.random.default_rng(1)
    obs, _ = vec.reset(seed=10)
    single_obs = [e.reset(seed=10 + i)[0] for i, e in enumerate(singles)]
    assert (obs == np.stack(single_obs)).all()
    for _ in range(steps // 5):
        a = rng.uniform(0, 1, (n, 3)).astype(np.float32)
        obs, rewards, terminated, truncated, info = vec.step(a)
        outs = [e.step(a[i]) for i, e in enumerate(singles)]
        assert (obs == np.stack([o[0] for o in outs])).all()
        assert list(rewards) == [o[1] for o in outs]
        assert list(truncated) == [o[3] for o in outs]
        assert list(info["progress"]) == [e.progress for e in singles]
    assert truncated.all()
    # Next-step autoreset: the action is ignored, reward 0, a new first observation, and the
    # ground moves on by num_envs seeds (robot i: 10 + i + n).
    obs, rewards, terminated, truncated, info = vec.step(np.full((n, 3), 2.0))
    assert (rewards == 0).all() and not truncated.any() and (info["progress"] == 0).all()
    fresh = [lamarck.WalkerEnv(body=BODY, terrain="rugged").reset(seed=10 + i + n)[0] for i in range(n)]
    assert (obs == np.stack(fresh)).all()


def test_the_vector_environment_takes_one_seed_per_robot():
    vec = lamarck.WalkerVecEnv(2, body=BODY, terrain="rugged")
    obs, _ = vec.reset(seed=[3, 9])
    assert (obs[1] == lamarck.WalkerEnv(body=BODY, terrain="rugged").reset(seed=9)[0]).all()
    with pytest.raises(ValueError, match="3 seeds for 2 robots"):
        vec.reset(seed=[1, 2, 3])


def test_the_module_prefix_imports_lamarck_for_gymnasium():
    env = gym.make("lamarck:lamarck/Walker-v0", body=BODY)
    assert env.spec.id == "lamarck/Walker-v0" and env.observation_space.shape == (3, 30)
