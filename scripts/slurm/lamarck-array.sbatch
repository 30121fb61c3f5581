#!/usr/bin/env bash
# One lamarck run per array task. One scenario file per array job; submit with the array size
# `lamarck tasks` prints, e.g. for a paper scenario (80 tasks):
#
#   lamarck tasks scenarios/paper/rugged-c10.toml | tail -n 1     # "... sbatch --array=0-79 ..."
#   sbatch --array=0-79 scripts/slurm/lamarck-array.sbatch scenarios/paper/rugged-c10.toml
#
# Environment (exported to the job by sbatch; or edit the defaults below):
#   LAMARCK      path to the lamarck binary                 (default: lamarck on PATH)
#   RESULTS      shared directory for the run databases, one per scenario
#                (default: $SLURM_SUBMIT_DIR/results/SCENARIO, SCENARIO = file name without .toml)
#   LOCAL        node-local scratch                         (default: $TMPDIR, else /tmp)
#   SNAPSHOT_EVERY  also copy a consistent snapshot back every this many seconds, so a node
#                crash loses at most that much (needs sqlite3 on the node; default 0: only at
#                the end). E.g. SNAPSHOT_EVERY=1800 for long tasks.
#
# The database lives on node-local disk while the task runs (task I writes run-I.db there) and
# is copied back to $RESULTS/run-I.db when the task ends, whatever the reason, and when SLURM
# pre-empts it: --signal=B:TERM@120 makes SLURM send SIGTERM to this script 120 s before the
# time limit; the script forwards it to lamarck, which stops between trials, stores what it
# finished and exits 130, and then the script copies the database back. SQLite is never opened
# on the network filesystem: only finished, closed files (or sqlite3 .backup snapshots) travel.
#
# Submitting the same task again resumes it from $RESULTS/run-I.db, or reports it finished
# (exit 0), so after pre-emptions or time-outs simply resubmit the same --array range.
# Exit codes: lamarck's (0 done, 130 interrupted and resumable, 1 runtime error, 2 bad
# scenario or database), or 3 when the copy back failed (the local copy is kept; see the log).
#
#SBATCH --job-name=lamarck
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=24:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --output=lamarck-%A_%a.out
set -euo pipefail

scenario=${1:?usage: sbatch --array=0-N lamarck-array.sbatch SCENARIO.toml}
task=${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=0-N}
lamarck=${LAMARCK:-lamarck}
# One directory per scenario: task I of every scenario writes run-I.db.
results=${RESULTS:-${SLURM_SUBMIT_DIR:-$PWD}/results/$(basename "$scenario" .toml)}
local_dir=${LOCAL:-${TMPDIR:-/tmp}}/lamarck-${SLURM_JOB_ID:-$$}-$task
snapshot_every=${SNAPSHOT_EVERY:-0}
mkdir -p "$results" "$local_dir"
db_name=run-$task.db
local_db=$local_dir/$db_name
shared_db=$results/$db_name
echo "lamarck task $task on $(hostname): $scenario, database $local_db, results $shared_db"

# Replaces the shared copy atomically: a half-copied file on shared storage must never replace
# a good one, and a main file must never sit beside another copy's -wal (SQLite would apply the
# stale log to it). lamarck has exited when this runs: after a clean exit (0, 130, 1) it has
# folded its write-ahead log into the main file; after a hard kill the -wal still holds
# committed robots, so it travels with the database.
copy_back() {
    [ -f "$local_db" ] || return 0
    # A log left by an earlier failed copy must not be moved in beside this database.
    rm -f "$results/.$db_name-wal.partial" || return 1
    cp "$local_db" "$results/.$db_name.partial" || return 1
    if [ -f "$local_db-wal" ]; then
        cp "$local_db-wal" "$results/.$db_name-wal.partial" || return 1
    fi
    rm -f "$shared_db-wal" "$shared_db-shm" || return 1
    mv -f "$results/.$db_name.partial" "$shared_db" || return 1
    if [ -f "$results/.$db_name-wal.partial" ]; then
        mv -f "$results/.$db_name-wal.partial" "$shared_db-wal" || return 1
    fi
}

# A consistent copy of the live database: sqlite3's online backup reads a snapshot of it into
# a local file (SQLite never writes on the shared filesystem), which is then copied across and
# renamed into place, so $RESULTS always holds a complete database.
snapshot() {
    rm -f "$local_dir/snapshot.db"
    sqlite3 -readonly "$local_db" ".backup '$local_dir/snapshot.db'" 2>/dev/null || return 0
    cp "$local_dir/snapshot.db" "$results/.$db_name.snapshot" || return 0
    rm -f "$shared_db-wal" "$shared_db-shm"
    mv -f "$results/.$db_name.snapshot" "$shared_db"
    echo "lamarck task $task: snapshot copied to $shared_db"
}

child=
stopping=
on_term() {
    echo "lamarck task $task: SIGTERM (pre-emption or time limit), stopping the run"
    stopping=1
    if [ -n "$child" ]; then kill -TERM "$child" 2>/dev/null || true; fi
}
trap on_term TERM INT

# Start from the shared copy if an earlier attempt left one (pre-empted, timed out, failed).
if [ -f "$shared_db" ]; then
    cp "$shared_db" "$local_db"
    if [ -f "$shared_db-wal" ]; then cp "$shared_db-wal" "$local_db-wal"; fi
    echo "lamarck task $task: continuing from $shared_db"
fi
if [ -n "$stopping" ]; then
    # Signalled before lamarck started: nothing new to copy back.
    rm -rf "$local_dir"
    echo "lamarck task $task exited with 130"
    exit 130
fi

set +e
"$lamarck" run "$scenario" --task-index "$task" --db "$local_db" \
    --threads "${SLURM_CPUS_PER_TASK:-2}" &
child=$!
snapshotter=
if [ "$snapshot_every" -gt 0 ]; then
    if command -v sqlite3 >/dev/null; then
        (
            trap - TERM INT
            while sleep "$snapshot_every"; do snapshot; done
        ) &
        snapshotter=$!
    else
        echo "lamarck task $task: SNAPSHOT_EVERY is set but sqlite3 is not on this node: no snapshots" >&2
    fi
fi
wait "$child"
code=$?
# `wait` returns early (128 + signal) when a trapped signal arrives; wait again until lamarck
# itself has exited (it is still storing), which gives its own exit code.
while kill -0 "$child" 2>/dev/null; do
    wait "$child"
    code=$?
done
if [ -n "$snapshotter" ]; then
    kill "$snapshotter" 2>/dev/null
    wait "$snapshotter" 2>/dev/null
    rm -f "$results/.$db_name.snapshot"
fi
copy_back
copied=$?
set -e
if [ "$copied" != 0 ]; then
    echo "lamarck task $task: copying $local_db back to $shared_db FAILED; the database is kept in $local_dir" >&2
    exit 3
fi
rm -rf "$local_dir"
echo "lamarck task $task exited with $code"
# 130 = interrupted and resumable: resubmit the task to continue it.
exit "$code"
