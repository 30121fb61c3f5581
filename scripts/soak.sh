#!/usr/bin/env bash
# Memory soak: runs a scenario with `lamarck run` for a while and samples the process's
# resident memory from /proc every INTERVAL seconds into a CSV, then stops the run with SIGINT
# (as Ctrl-C: it is left resumable) and prints RSS at 10 minutes, at the end, and their ratio.
#
#   scripts/soak.sh [-m MINUTES] [-i INTERVAL_S] [-t THREADS] [-o OUT_DIR] [-b BINARY] SCENARIO
#
# Defaults: 30 minutes, every 30 s, 2 threads, OUT_DIR=/tmp/soak-$$, BINARY=target/release/lamarck.
# The run is started under `nice -n 10` (a soak shares the machine). Extra environment for the
# run (e.g. MALLOC_ARENA_MAX=2) is passed through. Writes OUT_DIR/rss.csv with
#   elapsed_s,vm_rss_kb,rss_anon_kb,rss_file_kb,vm_hwm_kb,threads,robots_stored,db_bytes
# (robots_stored is `count(*) FROM robots`, read-only, so memory can be set against progress),
# OUT_DIR/run.log (the run's stderr: its periodic progress lines) and OUT_DIR/soak.db.
#
# Why a script and not `lamarck bench --only soak`: it measures the real `lamarck run` process
# a user starts, allocator and all, from outside, without code in the binary that only a soak
# uses; /proc and sqlite3 are all it needs.
set -euo pipefail
cd "$(dirname "$0")/.."
minutes=30 interval=30 threads=2 out=/tmp/soak-$$ bin=target/release/lamarck
while getopts "m:i:t:o:b:" opt; do
    case $opt in
        m) minutes=$OPTARG ;; i) interval=$OPTARG ;; t) threads=$OPTARG ;;
        o) out=$OPTARG ;; b) bin=$OPTARG ;;
        *) echo "usage: $0 [-m MINUTES] [-i INTERVAL_S] [-t THREADS] [-o OUT_DIR] [-b BINARY] SCENARIO" >&2; exit 2 ;;
    esac
done
shift $((OPTIND - 1))
scenario=${1:?usage: $0 [-m MINUTES] [-i INTERVAL_S] [-t THREADS] [-o OUT_DIR] [-b BINARY] SCENARIO}
[ -f "$scenario" ] || { echo "soak: scenario $scenario: no such file" >&2; exit 2; }
[ -x "$bin" ] || { echo "soak: binary $bin: not an executable (cargo build --release?)" >&2; exit 2; }
mkdir -p "$out"
rm -f "$out"/soak.db "$out"/soak.db-* "$out"/soak.db.lock
csv=$out/rss.csv
echo "elapsed_s,vm_rss_kb,rss_anon_kb,rss_file_kb,vm_hwm_kb,threads,robots_stored,db_bytes" >"$csv"

nice -n 10 "$bin" run "$scenario" --db "$out/soak.db" --threads "$threads" 2>"$out/run.log" >/dev/null &
pid=$!
trap 'kill -INT "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true' EXIT

field() { awk -v k="$1:" '$1 == k { print $2 }' "/proc/$pid/status"; }
start=$(date +%s)
end=$((start + minutes * 60))
while kill -0 "$pid" 2>/dev/null; do
    now=$(date +%s)
    robots=$(sqlite3 -readonly "$out/soak.db" "SELECT count(*) FROM robots" 2>/dev/null || echo "")
    bytes=$(stat -c %s "$out/soak.db" 2>/dev/null || echo 0)
    echo "$((now - start)),$(field VmRSS),$(field RssAnon),$(field RssFile),$(field VmHWM),$(field Threads),$robots,$bytes" >>"$csv" || true
    [ "$now" -ge "$end" ] && break
    sleep $((interval - ($(date +%s) - now) > 0 ? interval - ($(date +%s) - now) : 1))
done
if ! kill -0 "$pid" 2>/dev/null; then
    wait "$pid" && rc=0 || rc=$?
    echo "soak: the run ended before the soak did (exit $rc); see $out/run.log" >&2
fi
kill -INT "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
trap - EXIT

# RSS at the sample nearest 10 minutes and at the last sample, and their ratio.
awk -F, 'NR > 1 && $2 != "" {
    d = $1 - 600; if (d < 0) d = -d
    if (best == "" || d < best) { best = d; at10 = $2; t10 = $1 }
    last = $2; tl = $1; robots = $7
}
END {
    if (last == "") { print "soak: no samples"; exit 1 }
    printf "RSS at %d s: %.1f MiB; at %d s: %.1f MiB; ratio %.3f; robots stored %s\n",
        t10, at10 / 1024, tl, last / 1024, last / at10, robots
}' "$csv"
echo "samples: $csv"
