"""Bad input raises a Python exception that says what was wrong and what would be valid;
never a Rust panic (pyo3's PanicException) or a crash."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

import lamarck

from conftest import TINY, WALKER

G = np.zeros(321)


@pytest.mark.parametrize(
    "body, match",
    [
        ("00000/00000/03330/01010", "has 4 rows"),
        ("00000/00000/03330/01010/0101", "row 4 has 4 characters"),
        ("00000/00000/03390/01010/01010", "row 2, column 3 is '9'"),
        ("00000/00000/00000/00010/00030", "2 voxels, a valid body has 5 to 25"),
        ("11000/00000/00000/00111/00111", "disconnected"),
        ("00000/00000/01110/01010/01010", "no actuator"),
        (np.zeros((5, 4)), "5 rows of 5"),
        (np.full((5, 5), 7), "row 0, column 0 is 7, expected a cell code 0-4"),
    ],
)
def test_a_bad_body_is_a_value_error(body, match):
    with pytest.raises(ValueError, match=match):
        lamarck.evaluate(body, G)
    with pytest.raises(ValueError, match=match):
        lamarck.WalkerEnv(body=body)


def test_a_body_of_the_wrong_kind_is_a_type_error():
    with pytest.raises(TypeError, match="body must be a string"):
        lamarck.evaluate(5, G)


@pytest.mark.parametrize(
    "genome, sensor, match",
    [
        (np.zeros(320), False, r"genome has 320 values, expected 321 .*331 with sensor=True"),
        (np.zeros(321), True, r"genome has 321 values, expected 331 .*321 with sensor=False"),
        (np.full(321, 1.5), False, r"genome value 0 is 1.5, every value must be a number in \[-1, 1\]"),
        (np.r_[np.zeros(10), np.nan, np.zeros(310)], False, "genome value 10 is NaN"),
    ],
)
def test_a_bad_genome_is_a_value_error(genome, sensor, match):
    with pytest.raises(ValueError, match=match):
        lamarck.evaluate(WALKER, genome, sensor=sensor)
    with pytest.raises(ValueError, match=r"genomes\[1\]: " + match):
        lamarck.evaluate_many(WALKER, [np.zeros(331 if sensor else 321), genome], sensor=sensor)
    with pytest.raises(ValueError, match=match):
        lamarck.Brain(genome, sensor=sensor)


def test_genomes_of_the_wrong_kind_are_type_errors():
    with pytest.raises(TypeError, match="genome must be a 1-D array"):
        lamarck.evaluate(WALKER, "0.1, 0.2")
    with pytest.raises(TypeError, match="genomes must be a 2-D array"):
        lamarck.evaluate_many(WALKER, 3)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(terrain="hilly"), r'unknown terrain "hilly": valid are "flat", "rugged"'),
        (dict(terrain=[0] * 99), "a rugged profile has 100 steps, found 99"),
        (dict(terrain=[0] * 10 + [2] + [0] * 89), "terrain step 10 is 2; each step"),
        (dict(terrain=[1] + [0] * 99), "column 0: the first 10 columns are flat"),
        (dict(goal="up"), r'unknown goal "up": valid are "right" \(\+x\) and "left"'),
        (dict(steps=0), "steps must be 1 to 1000000, not 0"),
        (dict(steps=1000001), "steps must be 1 to 1000000, not 1000001"),
        (dict(seed=-1), r"seed must be an integer in \[0, 2\*\*64\), not -1"),
    ],
)
def test_bad_episode_settings_are_value_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        lamarck.evaluate(WALKER, G, **kw)


def test_bad_counts_are_value_errors():
    with pytest.raises(ValueError, match="threads must be 1 to 4096"):
        lamarck.evaluate_many(WALKER, [G], threads=0)
    with pytest.raises(ValueError, match="threads must be 1 to 4096 .*, not 5000"):
        lamarck.evaluate_many(WALKER, [G], threads=5000)
    with pytest.raises(ValueError, match="3 bodies for 2 genomes"):
        lamarck.evaluate_many([WALKER] * 3, [G, G])
    with pytest.raises(ValueError, match=r"bodies\[1\]: body `x`"):
        lamarck.evaluate_many([WALKER, "x"], [G, G])
    with pytest.raises(ValueError, match="control_every must be at least 1"):
        lamarck.WalkerEnv(control_every=0)
    with pytest.raises(ValueError, match="num_envs must be at least 1"):
        lamarck.WalkerVecEnv(0)


@pytest.mark.parametrize(
    "action, match",
    [
        (np.zeros(2), "action has 2 values; this body has 3 actuators"),
        (np.array([0.5, 1.2, 0.0]), r"action value 1 is 1.2; every value must be a number in \[0, 1\]"),
        (np.array([0.5, np.nan, 0.0]), "action value 1 is NaN"),
        (np.array([-0.1, 0.0, 0.0], np.float32), "action value 0 is -0.1"),
        ("go", "action must be a 1-D array of numbers"),
    ],
)
def test_a_bad_action_is_a_value_error(action, match):
    env = lamarck.WalkerEnv()
    env.reset()
    with pytest.raises(ValueError, match=match):
        env.step(action)
    # The episode is untouched and goes on.
    assert env.step(np.zeros(3))[0].shape == (3, 30)


def test_bad_vector_actions_are_value_errors():
    vec = lamarck.WalkerVecEnv(2)
    vec.reset()
    with pytest.raises(ValueError, match=r"actions has 3 rows; this vector environment has 2 robots"):
        vec.step(np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"action of robot 1 value 2 is 5"):
        vec.step(np.array([[0, 0, 0], [0, 0, 5]], float))
    with pytest.raises(ValueError, match="action of robot 0 has 2 values"):
        vec.step(np.zeros((2, 2)))


def test_a_missing_database_is_file_not_found_and_creates_nothing(tmp_path):
    path = tmp_path / "none.db"
    with pytest.raises(FileNotFoundError, match="no such database file"):
        lamarck.open(path)
    assert not path.exists()


def test_files_that_are_not_lamarck_databases_are_database_errors(tmp_path):
    text = tmp_path / "notes.db"
    text.write_text("hello")
    with pytest.raises(lamarck.DatabaseError, match="not an SQLite database"):
        lamarck.open(text)
    assert text.read_text() == "hello"
    other = tmp_path / "other.db"
    con = sqlite3.connect(other)
    con.execute("CREATE TABLE t (x)")
    con.commit()
    con.close()
    with pytest.raises(lamarck.DatabaseError, match="not a lamarck lineage store"):
        lamarck.open(other)
    with pytest.raises(lamarck.DatabaseError, match="is a directory"):
        lamarck.open(tmp_path)
    assert issubclass(lamarck.DatabaseError, Exception)


def test_database_queries_say_what_is_wrong(tiny_db):
    with lamarck.open(tiny_db) as db:
        with pytest.raises(lamarck.DatabaseError, match="no such column: nonsense"):
            db.sql("SELECT nonsense FROM robots")
        with pytest.raises(lamarck.DatabaseError, match="readonly|read-only|cannot create or write"):
            db.sql("DELETE FROM robots")
        assert len(db.robots()) == 48
        with pytest.raises(ValueError, match="robot 12345 is not stored"):
            db.genome(robot_id=12345)
        with pytest.raises(ValueError, match="exactly one of robot_id"):
            db.genome()
        with pytest.raises(ValueError, match="robot 999999 does not exist"):
            db.ancestry(999999)
        with pytest.raises(ValueError, match="no robot with id 12345"):
            db.replay(12345)
        with pytest.raises(ValueError, match="generation 7 of run 1 is not stored"):
            db.terrain(1, 7)


def test_run_reports_bad_scenarios_and_databases(tmp_path, tiny_db):
    with pytest.raises(FileNotFoundError, match="cannot read scenario file"):
        lamarck.run(tmp_path / "missing.toml", tmp_path / "x.db")
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.read_text().replace("population = 4", "population = 0"))
    with pytest.raises(ValueError, match="population"):
        lamarck.run(bad, tmp_path / "x.db")
    assert not (tmp_path / "x.db").exists()
    with pytest.raises(ValueError, match="task_index 9 is out of range"):
        lamarck.run(TINY, tmp_path / "x.db", task_index=9)
    other = tmp_path / "other.toml"
    other.write_text(TINY.read_text().replace('name = "tiny"', 'name = "other"'))
    # The message names both scenarios (not merely the path, which holds "tiny" too).
    with pytest.raises(lamarck.DatabaseError, match=r"another scenario \('tiny'.*this one is 'other'"):
        lamarck.run(other, tiny_db)
    with pytest.raises(lamarck.DatabaseError, match="does not exist"):
        lamarck.run(TINY, tmp_path / "no" / "dir.db")
