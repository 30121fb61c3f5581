#!/usr/bin/env bash
# Runs every declared long experiment that has not finished, in its declared order, each by
# the one binary its declaration names (docs/REPLICATION.md), building that binary from its
# commit first if this machine does not have it. One command resumes them all on a fresh
# machine, where /work/exp (databases and binaries, out of git) may be gone: a set's finished
# tasks are skipped (their values are committed under docs/<set>/tasks/), an unfinished task
# database is resumed, a set is done when docs/<set>/report.csv exists.
#
#   EXP=/work/exp scripts/background.sh        # then commit docs/<set>/tasks/ as tasks finish
#
# The list below is the declared order: experiment 7, then experiment 9.
set -euo pipefail
cd "$(dirname "$0")/.."
exp=${EXP:-/work/exp}
experiments=(
    # set                      binary commit  nice
    "replication4-crossover    980df22        10"
    "replication6-rl-lifetime  4644b37        0"
)

binary() {
    local commit=$1 bin=$exp/bin/lamarck-$1
    if [ ! -x "$bin" ]; then
        echo "== building $bin from $commit $(date -u +%T)" >&2
        local src=$exp/src-$commit
        [ -d "$src" ] || git worktree add --detach "$src" "$commit" >&2
        (cd "$src" && cargo build --release >&2)
        mkdir -p "$exp/bin"
        cp "$src/target/release/lamarck" "$bin"
    fi
    echo "$bin"
}

for line in "${experiments[@]}"; do
    read -r set commit nice <<< "$line"
    [ -f "docs/$set/report.csv" ] && continue
    bin=$(binary "$commit")
    echo "== $set with $bin $(date -u +%T)"
    SET=$set BIN=$bin OUT=$exp/$set NICE=$nice THREADS=${THREADS:-2} LAST=4 scripts/replicate-tasks.sh
done
echo "== every declared experiment has finished $(date -u +%T)"
