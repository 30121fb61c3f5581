"""The package as a user meets it: its version, its help, the example."""

from __future__ import annotations

import os
import pydoc
import re
import subprocess
import sys

import lamarck

from conftest import REPO


def test_version_is_the_crates():
    cargo = (REPO / "python" / "Cargo.toml").read_text()
    assert lamarck.__version__ == re.search(r'^version = "(.+)"', cargo, re.M).group(1)


def test_help_documents_every_public_name():
    text = pydoc.render_doc(lamarck, renderer=pydoc.plaintext)
    for name in lamarck.__all__:
        assert name in text, name
    for f in (lamarck.evaluate, lamarck.evaluate_many, lamarck.rollout, lamarck.run, lamarck.open,
              lamarck.genome_size, lamarck.Brain, lamarck.WalkerEnv, lamarck.WalkerVecEnv,
              lamarck.Database.robots, lamarck.Database.genome):
        assert f.__doc__ and len(f.__doc__) > 40, f
    assert "terrain='flat', seed=1" in pydoc.render_doc(lamarck.evaluate, renderer=pydoc.plaintext)


def test_the_example_runs_with_or_without_matplotlib(tmp_path):
    out = tmp_path / "walk.png"
    p = subprocess.run(
        [sys.executable, str(REPO / "python" / "examples" / "search_walker.py"),
         "--iterations", "2", "--population", "8", "--out", str(out)],
        capture_output=True, text=True, check=True,
    )
    assert p.stdout.count("iteration") == 2
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert "matplotlib is not installed" in p.stdout
    else:
        assert out.stat().st_size > 1000 and f"wrote {out}" in p.stdout


def test_the_benchmark_script_runs_without_evogym():
    # Only that it runs and prints its figures: speed is read from its output, never asserted.
    p = subprocess.run(
        [sys.executable, str(REPO / "python" / "bench" / "walker_vs_evogym.py"),
         "--rounds", "1", "--lamarck-steps", "500", "--genomes", "2", "--cpu", "-1"],
        capture_output=True, text=True, check=True,
        env={k: v for k, v in os.environ.items() if k != "EVOGYM_PYTHON"},
    )
    assert "EvoGym: not timed" in p.stdout
    assert "control_every=1" in p.stdout and p.stdout.count("speed-up on 2 threads") == 2
