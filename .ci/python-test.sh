#!/usr/bin/env bash
# The Python package (python/) as a user installs it: a fresh virtual environment, the
# README's install command (`pip install ./python`: pip fetches maturin from the package
# index as the build backend and builds the binding crate from source, into the workspace's
# target/ so the library's compiled dependencies are reused), then its pytest suite, which
# includes gymnasium's check_env and compares evaluate with target/release/lamarck (built
# by `cargo test --release` before this runs, or by the tests themselves).
#
# Needs Python >= 3.10 with venv (PYTHON, default python3). Any failure fails CI; so does a
# pytest run that collected no test (its exit code 5), since nothing here masks exit codes.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$(date +%s)
say() { echo "python-test [$(($(date +%s) - t0)) s]: $*"; }

python=${PYTHON:-python3}
venv=$(mktemp -d)/venv
trap 'rm -rf "$(dirname "$venv")"' EXIT
say "fresh virtual environment with $($python --version) in $venv"
"$python" -m venv "$venv"
"$venv/bin/python" -m pip install -q --upgrade pip
say "pip install ./python"
"$venv/bin/python" -m pip install -q ./python
"$venv/bin/python" -m pip install -q pytest
# The tests must import the installed package, not python/lamarck/ (which has no extension
# module): run from the repository's root, where no `lamarck` folder is on the path.
where=$("$venv/bin/python" -c 'import lamarck; print(lamarck.__file__)')
case "$where" in
    "$venv"/*) say "imports $where" ;;
    *) echo "python-test: imported lamarck from $where, not from the fresh environment" >&2; exit 1 ;;
esac
say "pytest python/tests"
"$venv/bin/python" -m pytest -p no:cacheprovider python/tests
say "done"
