#!/usr/bin/env bash
# One lamarck run per array task. Submit with the array size `lamarck tasks` prints, e.g.
#
#   sbatch --array=0-479 scripts/slurm/lamarck-array.sbatch scenarios/paper/*.toml   # one file
#
# Environment (or edit the defaults below):
#   LAMARCK      path to the lamarck binary            (default: lamarck on PATH)
#   RESULTS      shared directory for the run databases (default: $SLURM_SUBMIT_DIR/results)
#   LOCAL        node-local scratch                     (default: $TMPDIR or /tmp)
#
# The database lives on node-local disk while the task runs and is copied back to $RESULTS when
# the task ends and when SLURM pre-empts it: --signal=B:TERM@120 makes SLURM send SIGTERM to this
# script 120 s before the time limit; the script forwards it to lamarck, which stops between
# trials and leaves a resumable database, and then copies it back. SQLite is never opened on the
# network filesystem. Submitting the same task again resumes it (or reports it finished).
#
#SBATCH --job-name=lamarck
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=24:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --output=lamarck-%A_%a.out
set -euo pipefail

scenario=${1:?usage: sbatch --array=0-N lamarck-array.sbatch SCENARIO.toml}
task=${SLURM_ARRAY_TASK_ID:?not an array task}
lamarck=${LAMARCK:-lamarck}
results=${RESULTS:-${SLURM_SUBMIT_DIR:-$PWD}/results}
local_dir=${LOCAL:-${TMPDIR:-/tmp}}/lamarck-${SLURM_JOB_ID:-$$}-$task
mkdir -p "$results" "$local_dir"
db_name=run-$task.db
local_db=$local_dir/$db_name

# Copy back atomically: a half-copied file on shared storage must never replace a good one.
# lamarck has exited by the time this runs; after a clean exit it has folded its write-ahead
# log into the main file, after a hard kill the log (-wal) still holds committed robots, so it
# travels with the database.
copy_back() {
    if [ -f "$local_db" ]; then
        rm -f "$results/$db_name-wal"
        [ -f "$local_db-wal" ] && cp "$local_db-wal" "$results/.$db_name-wal.partial"
        cp "$local_db" "$results/.$db_name.partial"
        mv "$results/.$db_name.partial" "$results/$db_name"
        [ -f "$results/.$db_name-wal.partial" ] && mv "$results/.$db_name-wal.partial" "$results/$db_name-wal"
    fi
    return 0
}

# Start from the shared copy if an earlier attempt left one (pre-empted or failed task).
if [ -f "$results/$db_name" ]; then
    cp "$results/$db_name" "$local_db"
    [ -f "$results/$db_name-wal" ] && cp "$results/$db_name-wal" "$local_db-wal"
fi

child=
on_term() {
    echo "lamarck task $task: SIGTERM (pre-emption or time limit), stopping the run"
    [ -n "$child" ] && kill -TERM "$child" 2>/dev/null || true
}
trap on_term TERM

set +e
"$lamarck" run "$scenario" --task-index "$task" --db "$local_db" --threads "${SLURM_CPUS_PER_TASK:-2}" &
child=$!
wait "$child"; code=$?
# wait returns early when a trapped signal arrives; wait again for lamarck to finish storing.
while kill -0 "$child" 2>/dev/null; do wait "$child"; code=$?; done
set -e
copy_back
rm -rf "$local_dir"
echo "lamarck task $task exited with $code"
# 130 = interrupted and resumable: requeue-able, not a failure of the experiment.
exit "$code"
