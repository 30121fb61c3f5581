"""Shared fixtures: the lamarck CLI binary (for bit-for-bit comparisons) and a small lineage
database written by `lamarck.run` from the engine tests' tiny scenario."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
TINY = REPO / "tests" / "fixtures" / "tiny.toml"
WALKER = "00000/00000/03330/01010/01010"


@pytest.fixture(scope="session")
def lamarck_bin() -> Path:
    """The CLI of this checkout: $LAMARCK_BIN, else target/release/lamarck, built with cargo if
    missing (so the comparison is with the same library source the package was built from)."""
    given = os.environ.get("LAMARCK_BIN")
    if given:
        return Path(given)
    path = REPO / "target" / "release" / "lamarck"
    if not path.exists():
        cargo = shutil.which("cargo")
        if cargo is None:
            pytest.fail("the lamarck CLI is needed: set LAMARCK_BIN or install cargo")
        subprocess.run([cargo, "build", "--release", "--bin", "lamarck"], cwd=REPO, check=True)
    return path


@pytest.fixture(scope="session")
def tiny_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny scenario (BO and RL, Lamarckian and Darwinian, rugged and bidirectional with
    the sensor) run by lamarck.run into a fresh database."""
    import lamarck

    path = tmp_path_factory.mktemp("db") / "tiny.db"
    summary = lamarck.run(TINY, path, threads=2)
    assert summary["finished"]
    return path
