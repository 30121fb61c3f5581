"""lamarck.open's DataFrames on the tiny scenario's database, checked against each other,
against the CLI's readers and against re-simulation."""

from __future__ import annotations

import subprocess

import numpy as np
import pandas as pd
import pytest

import lamarck


@pytest.fixture(scope="module")
def db(tiny_db):
    with lamarck.open(tiny_db) as d:
        yield d


def test_runs_say_what_lamarck_status_says(db, tiny_db, lamarck_bin):
    runs = db.runs()
    assert list(runs.run_id) == [1, 2, 3, 4]
    assert set(runs.condition) == {
        "bo-lamarckian-rugged-c10",
        "bo-darwinian-bidirectional",
        "rl-lamarckian-bidirectional-sensor",
        "rl-darwinian-rugged-c20",
    }
    assert (runs.status == "finished").all()
    assert (runs.generations_done == 3).all() and (runs.generations == 3).all()
    assert (runs.robots == 12).all()
    assert runs.seed.dtype == np.uint64
    assert list(runs.sensor) == [c.endswith("sensor") for c in runs.condition]
    assert set(runs.learner) == {"bo", "rl"} and set(runs.inheritance) == {"lamarckian", "darwinian"}
    status = subprocess.run(
        [str(lamarck_bin), "status", "--db", str(tiny_db)], capture_output=True, text=True, check=True
    ).stdout
    for r in runs.itertuples():
        line = next(l for l in status.splitlines() if l.split()[:2] == [str(r.run_id), r.condition])
        assert r.status in line.split() and f"{r.best_fitness:.3f}" in line
    robots = db.robots().set_index("robot_id")
    assert list(robots.fitness.loc[runs.best_robot.astype("int64")]) == list(runs.best_fitness)
    assert (runs.stored_status == "finished").all()
    assert db.world_version == lamarck.WORLD_VERSION


def test_robots_trials_and_generations_agree(db):
    robots = db.robots()
    trials = db.trials()
    gens = db.generations()
    assert len(robots) == 48 and robots.robot_id.is_monotonic_increasing
    assert list(robots.columns[:6]) == ["robot_id", "run_id", "condition", "repetition", "generation", "slot"]
    assert robots.parent_id.dtype == "Int64"
    assert robots.loc[robots.generation == 0, "parent_id"].isna().all()
    later = robots[robots.generation > 0]
    parents = robots.set_index("robot_id").loc[later.parent_id.astype("int64")]
    assert (parents.generation.values == later.generation.values - 1).all()
    assert (parents.run_id.values == later.run_id.values).all()
    # Fitness is the best trial's.
    best = trials.groupby("robot_id").fitness.max()
    assert (robots.set_index("robot_id").fitness == best.loc[robots.robot_id].values).all()
    assert set(trials.kind.cat.categories) == {"initial", "inherited", "suggested", "episode"}
    inherited = trials[trials.kind == "inherited"]
    assert len(inherited) > 0 and inherited.source_trial_id.notna().all()
    assert trials[trials.kind != "inherited"].source_trial_id.isna().all()
    # An inherited trial's source is one of the robot's parent's trials.
    parent_of = robots.set_index("robot_id").parent_id
    source_robot = trials.set_index("trial_id").robot_id.loc[inherited.source_trial_id.astype("int64")]
    assert (source_robot.values == parent_of.loc[inherited.robot_id].astype("int64").values).all()
    # Filters select the same rows.
    one = robots.robot_id.iloc[-1]
    assert db.trials(robot_id=one).equals(trials[trials.robot_id == one].reset_index(drop=True))
    assert db.trials(run_id=2).trial_id.tolist() == trials[trials.robot_id.isin(robots[robots.run_id == 2].robot_id)].trial_id.tolist()
    assert db.robots(run_id=3).robot_id.tolist() == robots[robots.run_id == 3].robot_id.tolist()
    # Generations: 3 per run, finished, with the stored statistics of their robots.
    assert len(gens) == 12 and gens.finished.all() and (gens.robots == 4).all()
    for g in gens.itertuples():
        f = robots[(robots.run_id == g.run_id) & (robots.generation == g.generation)].fitness
        assert g.best_fitness == f.max() and g.median_fitness == f.median()
        assert g.mean_fitness == pytest.approx(f.mean(), rel=1e-12)
    assert set(gens.terrain_kind) == {"flat", "rugged"}
    assert set(gens[gens.terrain_kind == "rugged"].terrain.map(len)) == {100}
    assert set(gens.goal) == {"right", "left"}


def test_ancestry_follows_parent_ids(db, tiny_db, lamarck_bin):
    robots = db.robots().set_index("robot_id")
    last = robots[robots.generation == 2].index[0]
    chain = db.ancestry(last)
    assert chain.robot_id.iloc[0] == last and list(chain.depth) == [0, 1, 2]
    for a, b in zip(chain.robot_id, chain.robot_id.iloc[1:]):
        assert robots.parent_id.loc[a] == b
    assert list(chain.fitness) == list(robots.fitness.loc[chain.robot_id])
    text = subprocess.run(
        [str(lamarck_bin), "lineage", "--db", str(tiny_db), "--robot", str(last)],
        capture_output=True, text=True, check=True,
    ).stdout
    assert all(str(r) in text for r in chain.robot_id)


def test_a_stored_genome_evaluates_to_its_stored_fitness(db):
    robots = db.robots()
    runs = db.runs().set_index("run_id")
    gens = db.generations().set_index(["run_id", "generation"])
    checked = 0
    for r in robots.itertuples():
        run = runs.loc[r.run_id]
        if run.learner != "bo":
            continue  # RL trials are learning episodes: the genome is only their start
        g = gens.loc[(r.run_id, r.generation)]
        genome = db.genome(robot_id=r.robot_id)
        assert genome.dtype == np.float64 and genome.shape == (lamarck.genome_size(run.sensor),)
        f = lamarck.evaluate(r.body, genome, terrain=db.terrain(r.run_id, r.generation),
                             goal=g.goal, sensor=bool(g.sensor), steps=40)
        assert f == r.fitness
        checked += 1
    assert checked == 24
    # A trial's genome, by trial id, and the robot's best trial's is one of them.
    robot = robots.robot_id.iloc[5]
    trials = db.trials(robot_id=robot)
    best = trials.loc[trials.fitness.idxmax(), "trial_id"]
    assert (db.genome(trial_id=best) == db.genome(robot_id=robot)).all()


def test_replay_reproduces_stored_fitness_for_both_learners(db):
    robots = db.robots()
    for run_id in (1, 3):
        r = robots[robots.run_id == run_id].iloc[-1]
        out = db.replay(int(r.robot_id))
        assert out["fitness"] == out["stored_fitness"] == r.fitness
        first = db.replay(int(r.robot_id), trial=0)
        assert first["fitness"] == first["stored_fitness"]


def test_sql_gives_typed_columns(db):
    df = db.sql(
        "SELECT id, parent_id, fitness, body, genome, id AS id FROM robots ORDER BY id LIMIT 6"
    )
    assert list(df.columns) == ["id", "parent_id", "fitness", "body", "genome", "id"]
    assert df.iloc[:, 0].dtype == np.int64 and df.parent_id.dtype == "Int64"
    assert df.fitness.dtype == np.float64
    # Robot 0 of a BO run: its own genome is its trial 0 (kind initial).
    genome = np.frombuffer(df.genome.iloc[0], "<f8")
    trial0 = db.trials(robot_id=int(df.iloc[0, 0])).iloc[0]
    assert trial0.kind == "initial"
    assert (genome == db.genome(trial_id=int(trial0.trial_id))).all()
    empty = db.sql("SELECT id FROM robots WHERE id < 0")
    assert list(empty.columns) == ["id"] and len(empty) == 0
