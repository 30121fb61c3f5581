#!/usr/bin/env bash
# Runs every declared long experiment that has not finished, in its declared order, each by
# the one binary its declaration names (docs/REPLICATION.md), building that binary from its
# commit first if this machine does not have it. One command resumes them all on a fresh
# machine, where /work/exp (databases and binaries, out of git) may be gone: a set's finished
# tasks are skipped (their values are committed under docs/<set>/tasks/), an unfinished task
# database is resumed, a lost one is run again and checked against its committed values
# (scripts/replicate-tasks.sh), and a set is done when docs/<set>/finished.txt exists.
#
#   EXP=/work/exp scripts/background.sh        # then commit docs/<set>/tasks/ as tasks finish
#
# A binary built again is the same commit, not necessarily the same machine code: the
# toolchain that built it is written beside it ($bin.rustc), and the check above of every
# rerun task's values against the committed ones is what shows a rebuilt binary is faithful.
set -euo pipefail
# Without it a failing step inside $(binary ...) would not stop the script.
shopt -s inherit_errexit
cd "$(dirname "$0")/.."
exp=${EXP:-/work/exp}
# The declared order: experiment 7, then experiment 9. Full commit hashes.
experiments=(
    # set                      binary commit                             nice
    "replication4-crossover    980df2200d1731556cd56f859645eb7180e63884  10"
    "replication6-rl-lifetime  4644b37021a933139f06e562af752685bbfb84a1  0"
)

# The path of commit $1's binary, built (and its toolchain recorded) if it is not there.
binary() {
    local commit=$1 short=${1:0:7}
    local bin=$exp/bin/lamarck-$short src=$exp/src-$short
    if [ ! -x "$bin" ]; then
        echo "== building $bin from $commit $(date -u +%T)" >&2
        if [ ! -d "$src" ]; then
            # A worktree whose folder went with an earlier machine is still registered.
            git worktree prune
            git worktree add --detach "$src" "$commit" >&2
        fi
        (cd "$src" && nice -n 10 cargo build --release --target-dir "$src/target" >&2)
        mkdir -p "$exp/bin"
        cp "$src/target/release/lamarck" "$bin.tmp"
        rustc -V > "$bin.rustc"
        mv "$bin.tmp" "$bin"
    fi
    echo "$bin"
}

# Two passes. The first runs every set's tasks that have no committed values yet, so each
# set's declared tests (which read only those values) are known as early as the machine
# allows; the second makes again the task databases an earlier machine lost, merges and draws
# each set. Added 2026-12-25, when experiment 7 had 30 new tasks left and 32 lost databases to
# remake: without it experiment 9 would have waited about 4 hours for figures of values
# already committed.
for values_only in 1 ""; do
    for line in "${experiments[@]}"; do
        read -r set commit nice <<< "$line"
        [ -f "docs/$set/finished.txt" ] && continue
        bin=$(binary "$commit")
        echo "== $set with $bin${values_only:+, new tasks only} $(date -u +%T)"
        SET=$set BIN=$bin OUT=$exp/$set NICE=$nice THREADS=${THREADS:-2} LAST=4 \
            VALUES_ONLY=$values_only scripts/replicate-tasks.sh
    done
done
echo "== every declared experiment has finished $(date -u +%T)"
