"""evaluate, rollout and evaluate_many against the CLI and against each other: every
fitness is compared bit for bit (==), never with a stored number, so a change of the world's
physics changes both sides alike."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

import lamarck

from conftest import WALKER

BODIES = [
    WALKER,
    "00300/01330/11111/01010/01010",
    "44444/22222/11111/33333/44444",
    "00000/03000/23400/01210/00010",
]


def cli_evaluate(lamarck_bin, tmp_path, body, genome, **kw) -> float:
    """`lamarck evaluate` with the genome written as JSON (17 significant digits: exact)."""
    path = tmp_path / "genome.json"
    path.write_text(json.dumps([float(g) for g in genome]))
    cmd = [str(lamarck_bin), "evaluate", "--body", body, "--genome", str(path)]
    for flag in ("terrain", "seed", "goal", "steps"):
        if flag in kw:
            cmd += [f"--{flag}", str(kw[flag])]
    if kw.get("sensor"):
        cmd.append("--sensor")
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return float(out.strip())


CASES = [
    dict(),
    dict(terrain="rugged", seed=3),
    dict(terrain="rugged", seed=11, goal="left"),
    dict(goal="left", sensor=True),
    dict(terrain="rugged", seed=5, sensor=True, steps=321),
    dict(terrain="flat", seed=9, steps=77),
]


@pytest.mark.parametrize("body", BODIES)
@pytest.mark.parametrize("case", CASES, ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()) or "defaults")
def test_evaluate_equals_the_cli_bit_for_bit(lamarck_bin, tmp_path, body, case):
    rng = np.random.default_rng(abs(hash((body, json.dumps(case)))) % 2**32)
    genome = rng.uniform(-1, 1, lamarck.genome_size(case.get("sensor", False)))
    mine = lamarck.evaluate(body, genome, **case)
    theirs = cli_evaluate(lamarck_bin, tmp_path, body, genome, **case)
    assert mine == theirs, (mine, theirs)


def test_defaults_are_the_clis(lamarck_bin, tmp_path):
    # No terrain, seed, goal, sensor or steps: flat, seed 1, right, no sensor, 500 steps.
    genome = np.random.default_rng(2).uniform(-1, 1, 321)
    assert lamarck.evaluate(WALKER, genome) == cli_evaluate(lamarck_bin, tmp_path, WALKER, genome)
    # A rugged profile drawn from seed 1 is the CLI's default seed's.
    assert lamarck.evaluate(WALKER, genome, terrain="rugged") == cli_evaluate(
        lamarck_bin, tmp_path, WALKER, genome, terrain="rugged"
    )


def test_a_body_array_and_a_list_genome_mean_the_same_episode():
    genome = np.random.default_rng(4).uniform(-1, 1, 321)
    array = np.array([[int(c) for c in row] for row in BODIES[1].split("/")])
    assert lamarck.check_body(array) == BODIES[1]
    assert lamarck.check_body(array.astype(float)) == BODIES[1]
    f = lamarck.evaluate(BODIES[1], genome, terrain="rugged", seed=2)
    assert lamarck.evaluate(array, list(genome), terrain="rugged", seed=2) == f
    # The profile of seed 2 given as its steps is the same ground.
    profile = lamarck.WalkerEnv(terrain="rugged", seed=2).terrain
    assert len(profile) == 100
    assert lamarck.evaluate(BODIES[1], genome, terrain=profile) == f


def test_seeds_draw_different_rugged_ground():
    profiles = {tuple(lamarck.WalkerEnv(terrain="rugged", seed=s).terrain) for s in range(4)}
    assert len(profiles) == 4
    assert lamarck.WalkerEnv(terrain="flat", seed=3).terrain == "flat"


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_evaluate_many_is_one_by_one_in_input_order(threads):
    rng = np.random.default_rng(6)
    genomes = rng.uniform(-1, 1, (7, 331))
    bodies = [BODIES[i % len(BODIES)] for i in range(7)]
    kw = dict(terrain="rugged", seed=4, goal="left", sensor=True, steps=200)
    many = lamarck.evaluate_many(bodies, genomes, threads=threads, **kw)
    assert many.dtype == np.float64 and many.shape == (7,)
    one = [lamarck.evaluate(b, g, **kw) for b, g in zip(bodies, genomes)]
    assert list(many) == one
    # One body for all, and genomes as a list of lists.
    shared = lamarck.evaluate_many(WALKER, [list(g) for g in genomes], threads=threads, **kw)
    assert list(shared) == [lamarck.evaluate(WALKER, g, **kw) for g in genomes]


def test_evaluate_many_of_nothing_is_empty():
    assert lamarck.evaluate_many(WALKER, np.zeros((0, 321))).shape == (0,)


def test_rollout_records_the_episode_evaluate_scores():
    genome = np.random.default_rng(7).uniform(-1, 1, 331)
    kw = dict(terrain="rugged", seed=8, goal="left", sensor=True, steps=150)
    r = lamarck.rollout(BODIES[1], genome, **kw)
    assert r.fitness == lamarck.evaluate(BODIES[1], genome, **kw)
    corners = len(r.grid_points)
    assert r.corners.shape == (151, corners, 2)
    assert r.steps_run == 150 and not r.diverged
    assert not np.isnan(r.corners).any()
    # 150 steps, acting every 5: 30 decisions of the 7 actuators, 31 inputs each.
    actuators = BODIES[1].count("3") + BODIES[1].count("4")
    assert r.actions.shape == (30, actuators)
    assert r.observations.shape == (30, actuators, 31)
    assert ((0 <= r.actions) & (r.actions <= 1)).all()
    # The mean corner x gives the fitness (numpy sums in another order: not bit for bit).
    fitness = (r.mean_x[-1] - r.mean_x[0]) / lamarck.VOXEL * -1
    assert fitness == pytest.approx(r.fitness, rel=1e-9, abs=1e-12)
    # The first observation is the world as built: the clock's sin 0, cos 1, the goal -1.
    assert (r.observations[0, :, -2:] == [0.0, 1.0]).all()
    assert (r.observations[0, :, 28] == -1.0).all()


def test_the_brain_acts_as_in_the_episode():
    genome = np.random.default_rng(8).uniform(-1, 1, 321)
    r = lamarck.rollout(WALKER, genome, steps=50)
    brain = lamarck.Brain(genome)
    for obs, act in zip(r.observations, r.actions):
        assert (brain.act(obs) == act).all()
    assert brain.inputs == 30
