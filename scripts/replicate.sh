#!/usr/bin/env bash
# Runs a reduced-scale replication set, one database per environment, then draws its report.
#   scripts/replicate.sh                        scenarios/replication/ (all 24 conditions, 5 runs each)
#   SET=replication-bo20 scripts/replicate.sh   scenarios/replication-bo20/ (BO only, 20 runs each)
#   SET=replication2-paper | replication2-authors | replication2-lifetime   the second round
#   SET=replication3-paper | replication3-authors | replication3-bo20 | replication3-confirm   world version 3
# Databases go to ${OUT:-$SET}/, figures, CSV and the compare and audit tables to
# ${DOCS:-docs/$SET}/ (PNG and text committed, SVG ignored).
# BIN=path runs a fixed binary instead of building this checkout (so every database of a set
# comes from one binary, as docs/REPLICATION.md records); NICE=n runs it under nice; THREADS=n;
# LAST=n the final generations the runs CSVs average (default 3; the third round declares 4).
# Interrupt it at any time: running it again resumes every unfinished database and skips
# finished ones.
set -euo pipefail
cd "$(dirname "$0")/.."
set_name=${SET:-replication}
out=${OUT:-$set_name}
docs=${DOCS:-docs/$set_name}
mkdir -p "$out"
if [ -z "${BIN:-}" ]; then
    cargo build --release
fi
bin=${BIN:-./target/release/lamarck}
for f in scenarios/"$set_name"/*.toml; do
    name=$(basename "$f" .toml)
    echo "== $name $(date -u +%T)"
    nice -n "${NICE:-0}" "$bin" run "$f" --db "$out/$name.db" ${THREADS:+--threads "$THREADS"}
done
"$bin" report --db "$out"/*.db --out "$docs"
# The declared statistics, kept beside the figures: every pair of conditions over the last 3
# generations, after and before learning, and (binaries that have it) the divergence audit.
"$bin" compare --db "$out"/*.db --last 3 > "$docs/compare.txt"
"$bin" compare --db "$out"/*.db --last 3 --before > "$docs/compare-before.txt"
# The per-run values those tests used (binaries that have `compare --runs`; from the third round
# on), committed so that `lamarck recompute` can recompute every p without the databases.
if "$bin" recompute --help > /dev/null 2>&1; then
    last=${LAST:-3}
    "$bin" compare --db "$out"/*.db --last "$last" --runs "$docs/runs-fitness.csv" > "$docs/compare-last$last.txt"
    "$bin" compare --db "$out"/*.db --last "$last" --by-goal --runs "$docs/runs-fitness-by-goal.csv" > "$docs/compare-by-goal.txt"
    "$bin" compare --db "$out"/*.db --last "$last" --measure before --runs "$docs/runs-before-best-inherited.csv" > /dev/null
    "$bin" compare --db "$out"/*.db --last "$last" --measure before-trial0 --runs "$docs/runs-before-trial0.csv" > "$docs/compare-before-trial0.txt"
fi
if "$bin" audit --help > /dev/null 2>&1; then
    "$bin" audit --db "$out"/*.db --last 3 ${THREADS:+--threads "$THREADS"} > "$docs/audit.txt"
fi
if [ -f "$out/bidirectional-sensor.db" ]; then
    "$bin" fixed-robots --db "$out/bidirectional-sensor.db" --out "$docs/fixed"
fi
