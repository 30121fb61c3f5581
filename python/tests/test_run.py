"""lamarck.run: runs a scenario as `lamarck run` does, continues it, stops cleanly on Ctrl-C
(SIGINT), and its database reads while it writes."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

import lamarck

from conftest import TINY

# One BO condition, long enough to be interrupted part-way (a few seconds on 2 cores).
LONG = """
name = "long"
seed = 3
repetitions = 1

[evolution]
population = 4
generations = {generations}

[episode]
steps = 200

[bo]
trials = 8
candidates = 200

[[condition]]
learner = "bo"
inheritance = "lamarckian"
environment = "rugged"
change = 0.1
"""

RUNNER = """
import sys, lamarck
try:
    lamarck.run(sys.argv[1], sys.argv[2], threads=2)
except KeyboardInterrupt:
    sys.exit(42)
"""


def results(path):
    """Everything a run computes (no timestamps): robots, trials, generations."""
    with lamarck.open(path) as db:
        return db.robots(), db.trials(), db.generations()


def test_run_matches_the_cli_and_continues_a_finished_database(tmp_path, lamarck_bin, tiny_db):
    cli_db = tmp_path / "cli.db"
    subprocess.run([str(lamarck_bin), "run", str(TINY), "--db", str(cli_db), "--threads", "1"],
                   check=True, capture_output=True)
    # The same scenario by lamarck.run on 2 threads (tiny_db) and by the CLI on 1.
    for mine, theirs in zip(results(tiny_db), results(cli_db)):
        assert mine.equals(theirs)
    again = lamarck.run(TINY, tiny_db, threads=2)
    assert again["finished"] and again["robots"] == 0 and again["runs"] == 4


def test_ctrl_c_stops_cleanly_and_the_same_call_continues(tmp_path):
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG.format(generations=40))
    db = tmp_path / "long.db"
    proc = subprocess.Popen([sys.executable, "-c", RUNNER, str(scenario), str(db)],
                            stderr=subprocess.PIPE, text=True)
    # Read while it writes: wait for a few robots, never failing.
    seen = 0
    statuses = set()
    deadline = time.time() + 120
    while seen < 12 and time.time() < deadline and proc.poll() is None:
        if db.exists():
            try:
                with lamarck.open(db) as d:
                    n = len(d.robots())
                    d.trials()
                    statuses.update(d.runs().status)
            except lamarck.DatabaseError as e:
                # Only before the schema is in place can a read find no lamarck tables yet.
                assert "no lamarck tables yet" in str(e) or "no such table" in str(e), e
                n = 0
            assert n >= seen
            seen = n
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    assert statuses == {"running"}, statuses
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 42, err
    assert "every finished robot is stored" in err
    robots, trials, gens = results(db)
    with lamarck.open(db) as d:
        assert list(d.runs().status) == ["interrupted"]
    assert 12 <= len(robots) < 160
    # Whole robots only: every stored robot has its 8 trials.
    assert (trials.groupby("robot_id").size() == 8).all() and trials.robot_id.nunique() == len(robots)

    summary = lamarck.run(scenario, db, threads=2)
    # The continuation computes exactly the robots the interrupted call did not store.
    assert summary["finished"] and summary["robots"] == 160 - len(robots)
    straight = tmp_path / "straight.db"
    lamarck.run(scenario, straight, threads=1)
    for resumed, reference in zip(results(db), results(straight)):
        assert resumed.equals(reference)
    with lamarck.open(db) as d:
        assert list(d.runs().status) == ["finished"]


def test_a_killed_run_reads_as_stopped(tmp_path):
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG.format(generations=40))
    db = tmp_path / "killed.db"
    proc = subprocess.Popen([sys.executable, "-c", RUNNER, str(scenario), str(db)])
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        try:
            with lamarck.open(db) as d:
                if len(d.robots()) >= 4:
                    break
        except (FileNotFoundError, lamarck.DatabaseError):
            pass
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be killed"
    proc.kill()
    proc.wait()
    with lamarck.open(db) as d:
        runs = d.runs()
    assert list(runs.status) == ["stopped"] and list(runs.stored_status) == ["running"]
