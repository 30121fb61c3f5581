#!/usr/bin/env bash
# The real-browser check of `lamarck serve`: headless Chromium (Debian's `chromium` package)
# loads every page of a tiny-scenario database (the compare views, the SVG figures and a replay
# GIF included) and must see no console message and a screenshot that is not one colour, the
# replay loaded into the robot page with its controls wired, and the CSV and JSON downloads
# parse (tests/browser.rs, which a plain `cargo test` skips as ignored). About 30 s.
#
# Run as root on a Debian-like machine when Chromium is missing (CI does: `.ci/run` calls it):
# it installs the package. Set LAMARCK_SKIP_BROWSER=1 to skip.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$(date +%s)
say() { echo "browser-test [$(($(date +%s) - t0)) s]: $*"; }

if [ "${LAMARCK_SKIP_BROWSER:-0}" = 1 ]; then
    say "skipped (LAMARCK_SKIP_BROWSER=1)"
    exit 0
fi
if ! command -v chromium >/dev/null; then
    if [ "$(id -u)" != 0 ]; then
        echo "browser-test: chromium is missing and only root can install it (apt-get install chromium)" >&2
        exit 1
    fi
    say "installing chromium"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null
    apt-get install -y -q chromium >/dev/null
fi
say "$(chromium --version 2>/dev/null | head -n 1)"
cargo test --release --test integration browser:: -- --ignored
say "passed"
