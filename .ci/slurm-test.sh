#!/usr/bin/env bash
# A job-array run on a real SLURM: a one-node cluster on localhost (munged, slurmctld, slurmd
# from Debian's packages), the 4 tasks of tests/fixtures/tiny.toml submitted with
# scripts/slurm/lamarck-array.sbatch, then `lamarck merge` and checks of the merged database
# in the sqlite3 shell. A second job pre-empts a task with SIGTERM (as --signal does) and
# checks that its database was copied back resumable, then that resubmitting finishes it.
#
# Run as root on a Debian-like machine (CI does: `.ci/run` calls it). It installs what is
# missing, starts the daemons itself (package installs do not start services here) and stops
# exactly the processes it started, on success and on failure. Set LAMARCK_SKIP_SLURM=1 to skip.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
t0=$(date +%s)
say() { echo "slurm-test [$(($(date +%s) - t0)) s]: $*"; }

if [ "${LAMARCK_SKIP_SLURM:-0}" = 1 ]; then
    say "skipped (LAMARCK_SKIP_SLURM=1)"
    exit 0
fi
if [ "$(id -u)" != 0 ]; then
    echo "slurm-test: must run as root (it installs packages and starts munged, slurmctld, slurmd)" >&2
    exit 1
fi

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null \
    || ! command -v munged >/dev/null || ! command -v sqlite3 >/dev/null; then
    say "installing slurmctld slurmd slurm-client munge sqlite3"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null
    apt-get install -y -q slurmctld slurmd slurm-client munge sqlite3 >/dev/null
fi

say "building the release binary"
cargo build --release --quiet
lamarck=$repo/target/release/lamarck

work=$(mktemp -d /tmp/lamarck-slurm.XXXXXX)
export SLURM_CONF=$work/etc/slurm.conf
pids=()
cleanup() {
    code=$?
    # Stop only what this script started, by process id, then wait for them.
    for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
    for pid in "${pids[@]}"; do
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
    done
    if [ "$code" != 0 ]; then
        echo "slurm-test: FAILED (exit $code); logs:" >&2
        for f in "$work"/log/* "$work"/out/*; do
            [ -f "$f" ] || continue
            echo "----- $f" >&2
            tail -n 30 "$f" >&2
        done
    fi
    rm -rf "$work"
    exit "$code"
}
trap cleanup EXIT

mkdir -p "$work"/{etc,log,spool/ctld,spool/d,run,out,results,local,munge}
chmod 755 "$work"

# munge: its own key, socket and state in the temp dir; it refuses to run as root, so it runs
# as the munge user the package created. /run/munge must exist for the client library's default.
install -d -o munge -g munge -m 0755 /run/munge
install -d -o munge -g munge -m 0700 "$work/munge/etc" "$work/munge/lib" "$work/munge/log"
dd if=/dev/urandom of="$work/munge/etc/munge.key" bs=1024 count=1 status=none
chown munge:munge "$work/munge/etc/munge.key"
chmod 0400 "$work/munge/etc/munge.key"
socket=$work/munge/munge.socket
chown munge:munge "$work/munge"
runuser -u munge -- munged --foreground --key-file="$work/munge/etc/munge.key" \
    --socket="$socket" --pid-file="$work/munge/munged.pid" \
    --seed-file="$work/munge/lib/munged.seed" --log-file="$work/munge/log/munged.log" \
    >"$work/log/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$socket" ] && break; sleep 0.1; done
[ -S "$socket" ] || { echo "munged did not start" >&2; exit 1; }
# munged itself (runuser's child) is stopped by its own pid too, not only through runuser.
for _ in $(seq 50); do [ -s "$work/munge/munged.pid" ] && break; sleep 0.1; done
if [ -s "$work/munge/munged.pid" ]; then pids+=("$(cat "$work/munge/munged.pid")"); fi

cpus=$(nproc)
mem=$(awk '/MemTotal/ { print int($2 / 1024 / 2) }' /proc/meminfo)
cat >"$SLURM_CONF" <<EOF
ClusterName=lamarcktest
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobContainerType=job_container/none
SwitchType=switch/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
KillWait=10
StateSaveLocation=$work/spool/ctld
SlurmdSpoolDir=$work/spool/d
SlurmctldPidFile=$work/run/slurmctld.pid
SlurmdPidFile=$work/run/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
# Old controller state (another cluster name) stops slurmctld: start from empty spools.
rm -rf "$work"/spool/ctld/* "$work"/spool/d/*

say "starting slurmctld and slurmd (CPUs=$cpus)"
slurmctld -D -i >"$work/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N localhost >"$work/log/slurmd.out" 2>&1 &
pids+=($!)
state=
for _ in $(seq 100); do
    state=$(sinfo -h -n localhost -o %T 2>/dev/null || true)
    [ "$state" = idle ] && break
    sleep 0.2
done
[ "$state" = idle ] || { echo "the node did not become idle (state: '$state')" >&2; exit 1; }
say "cluster up"

# Poll squeue (accounting is off, so there is no sacct) until the job has left the queue.
wait_job() {
    local job=$1 limit=$2
    for _ in $(seq $((limit * 5))); do
        [ -z "$(squeue -h -j "$job" -o %i 2>/dev/null)" ] && return 0
        sleep 0.2
    done
    echo "job $job still queued or running after $limit s:" >&2
    squeue -j "$job" >&2 || true
    return 1
}

submit() {
    # The sbatch header asks for a production-sized task; a test task needs 1 CPU and little
    # memory, so two tasks run at once on this node.
    LAMARCK=$lamarck RESULTS=${results:-$work/results} LOCAL=$work/local \
        sbatch --parsable --chdir="$work" --output="$work/out/%x-%A_%a.out" \
        --cpus-per-task=1 --mem=500M --time=10 "$@"
}

say "submitting the 4-task array of tests/fixtures/tiny.toml"
"$lamarck" tasks tests/fixtures/tiny.toml | tail -n 1
job=$(submit --job-name=tiny --array=0-3 scripts/slurm/lamarck-array.sbatch "$repo/tests/fixtures/tiny.toml")
wait_job "$job" 120
for i in 0 1 2 3; do
    out=$work/out/tiny-${job}_$i.out
    grep -q "exited with 0" "$out" || { echo "task $i did not exit 0:" >&2; cat "$out" >&2; exit 1; }
    [ -f "$work/results/run-$i.db" ] || { echo "task $i left no results/run-$i.db" >&2; exit 1; }
done
[ -z "$(ls -A "$work/local")" ] || { echo "node-local scratch was not cleaned: $(ls "$work/local")" >&2; exit 1; }
say "array done; merging"

"$lamarck" merge "$work/all.db" "$work"/results/run-*.db
"$lamarck" status --db "$work/all.db"
q() { sqlite3 -batch -noheader "$work/all.db" "$1"; }
expect() {
    local got
    got=$(q "$2")
    [ "$got" = "$3" ] || { echo "merged database: $1: got '$got', want '$3'" >&2; exit 1; }
    echo "  ok: $1 = $3"
}
expect "integrity" "PRAGMA integrity_check" ok
expect "finished runs" "SELECT count(*) FROM runs WHERE status = 'finished'" 4
expect "run ids" "SELECT group_concat(id) FROM (SELECT id FROM runs ORDER BY id)" "1,2,3,4"
# tiny.toml: 4 runs x 3 generations x 4 robots; BO robots 10 trials, RL robots 3 episodes.
expect "robots" "SELECT count(*) FROM robots" 48
expect "trials" "SELECT count(*) FROM trials" $((2 * 12 * 10 + 2 * 12 * 3))
expect "finished generations" "SELECT count(*) FROM generations WHERE mean_fitness IS NOT NULL" 12
expect "parents in the previous generation" \
    "SELECT count(*) FROM robots c JOIN robots p ON p.id = c.parent_id WHERE p.run_id = c.run_id AND p.generation = c.generation - 1" $((4 * 2 * 4))
"$lamarck" export --db "$work/all.db" --out "$work/stats.csv"
[ "$(wc -l <"$work/stats.csv")" = 13 ] || { echo "export: expected a header and 12 rows" >&2; exit 1; }
# The array gives the statistics of one local process running the whole scenario.
"$lamarck" run tests/fixtures/tiny.toml --db "$work/local-reference.db" >/dev/null
"$lamarck" export --db "$work/local-reference.db" --out "$work/reference.csv"
cmp -s "$work/stats.csv" "$work/reference.csv" || { echo "the array's statistics differ from a local run's" >&2; diff "$work/stats.csv" "$work/reference.csv" >&2; exit 1; }
echo "  ok: statistics equal a local run's"
# Merging again changes nothing.
before=$(sha256sum "$work/all.db")
"$lamarck" merge "$work/all.db" "$work"/results/run-*.db | tail -n 1
[ "$(sha256sum "$work/all.db")" = "$before" ] || { echo "a second merge changed all.db" >&2; exit 1; }

# Pre-emption: SIGTERM to the batch script (what --signal=B:TERM@120 sends before the time
# limit) while lamarck runs; the script forwards it, lamarck stops between trials (exit 130)
# and the database is copied back; resubmitting the task finishes it.
say "pre-emption: SIGTERM to a running task"
sed -e 's/^generations = 3/generations = 40/' tests/fixtures/tiny.toml >"$work/long.toml"
results=$work/results-long
job=$(SNAPSHOT_EVERY=1 submit --job-name=long --array=0 scripts/slurm/lamarck-array.sbatch "$work/long.toml")
out=$work/out/long-${job}_0.out
for _ in $(seq 300); do
    [ -n "$(squeue -h -j "$job" -o %i 2>/dev/null)" ] || { echo "the task ended early:" >&2; cat "$out" >&2; exit 1; }
    # Wait until the task has stored a generation, so the copy back has something to keep.
    [ -n "$(ls "$work"/local/*/run-0.db 2>/dev/null)" ] && [ -s "$out" ] \
        && [ "$(sqlite3 "file:$(ls "$work"/local/*/run-0.db)?mode=ro" \
            "SELECT count(*) FROM generations WHERE mean_fitness IS NOT NULL" 2>/dev/null || echo 0)" -ge 1 ] \
        && break
    sleep 0.1
done
# SNAPSHOT_EVERY=1: a consistent snapshot reaches the shared directory while the task runs.
for _ in $(seq 100); do
    [ -f "$results/run-0.db" ] && break
    sleep 0.1
done
[ -f "$results/run-0.db" ] || { echo "no snapshot reached $results while the task ran" >&2; cat "$out" >&2; exit 1; }
[ -n "$(squeue -h -j "$job" -o %i)" ] || { echo "the task ended before it was pre-empted" >&2; cat "$out" >&2; exit 1; }
sqlite3 "$results/run-0.db" "PRAGMA integrity_check" | grep -qx ok
say "snapshot while running: $(sqlite3 "$results/run-0.db" "SELECT count(*) FROM robots") robots"
scancel --batch --signal=TERM "$job"
wait_job "$job" 60
grep -q "exited with 130" "$out" || { echo "the pre-empted task did not exit 130:" >&2; cat "$out" >&2; exit 1; }
grep -q "lamarck resume --db" "$out" || { echo "no resume hint in the task output" >&2; exit 1; }
sqlite3 "$results/run-0.db" "PRAGMA integrity_check" | grep -qx ok
status=$(sqlite3 "$results/run-0.db" "SELECT status FROM runs")
[ "$status" = interrupted ] || { echo "pre-empted run: status '$status', want interrupted" >&2; exit 1; }
kept=$(sqlite3 "$results/run-0.db" "SELECT count(*) FROM robots")
say "pre-empted task exited 130 with $kept robots copied back; resubmitting it"
job=$(submit --job-name=long2 --array=0 scripts/slurm/lamarck-array.sbatch "$work/long.toml")
wait_job "$job" 300
grep -q "exited with 0" "$work/out/long2-${job}_0.out" || { cat "$work/out/long2-${job}_0.out" >&2; exit 1; }
[ "$(sqlite3 "$results/run-0.db" "SELECT status FROM runs")" = finished ]
[ "$(sqlite3 "$results/run-0.db" "SELECT count(*) FROM robots")" = $((40 * 4)) ]

# A hard kill of lamarck alone (the OOM killer, a crash): the script still copies the database
# back, with the -wal that holds the committed robots, and a stale partial log of an earlier
# failed copy is not mixed in. Run without SLURM: the script only needs the task variables.
say "hard kill of lamarck inside the script"
sed -e 's/^generations = 3/generations = 12/' tests/fixtures/tiny.toml >"$work/kill.toml"
kill_env=(env LAMARCK="$lamarck" RESULTS="$work/results-kill" LOCAL="$work/local"
    SLURM_ARRAY_TASK_ID=1 SLURM_CPUS_PER_TASK=2 SLURM_JOB_ID=kill)
"${kill_env[@]}" bash scripts/slurm/lamarck-array.sbatch "$work/kill.toml" >"$work/out/kill-1.out" 2>&1 &
script=$!
# Killed once it has committed a robot (an event, not a time), so the -wal holds rows to copy.
child=
killdb="$work/local/lamarck-kill-1/run-1.db"
for _ in $(seq 1200); do
    child=$(pgrep -P "$script" || true)
    if [ -n "$child" ] && [ -f "$killdb-wal" ] &&
        [ "$(sqlite3 "file:$killdb?mode=ro" 'SELECT count(*) FROM robots' 2>/dev/null || echo 0)" -ge 1 ]; then
        break
    fi
    child=
    sleep 0.05
done
[ -n "$child" ] || { echo "lamarck stored no robot within 60 s in the kill section" >&2; cat "$work/out/kill-1.out" >&2; exit 1; }
kill -KILL "$child"
set +e
wait "$script"
code=$?
set -e
[ "$code" = 137 ] || { echo "the script exited $code after lamarck was killed, want 137" >&2; cat "$work/out/kill-1.out" >&2; exit 1; }
[ -f "$work/results-kill/run-1.db" ] || { echo "nothing was copied back after the kill" >&2; exit 1; }
touch "$work/results-kill/.run-1.db-wal.partial"
"${kill_env[@]}" bash scripts/slurm/lamarck-array.sbatch "$work/kill.toml" >"$work/out/kill-2.out" 2>&1
"$lamarck" run "$work/kill.toml" --task-index 1 --db "$work/kill-reference.db" >/dev/null
"$lamarck" export --db "$work/kill-reference.db" --out "$work/kill-reference.csv"
"$lamarck" export --db "$work/results-kill/run-1.db" --out "$work/kill.csv"
cmp -s "$work/kill.csv" "$work/kill-reference.csv" || { echo "the killed and resumed task differs from an uninterrupted one" >&2; exit 1; }
sqlite3 "$work/results-kill/run-1.db" "PRAGMA integrity_check" | grep -qx ok
echo "  ok: killed, copied back with its log, resumed: equal to an uninterrupted run"
say "passed"
