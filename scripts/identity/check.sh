#!/usr/bin/env bash
# Canonical dumps for "results bit-identical" checks between two builds:
#   scripts/identity/check.sh BINARY OUTDIR
# runs tests/fixtures/tiny.toml and a 2-generation cut of the replication's bidirectional-sensor
# file (plus a rugged BO condition) on 2 threads and writes OUTDIR/{tiny,bid}.dump: every column
# of runs, generations, robots and trials except runs.created_at, genomes as hex. Compare two
# builds with `cmp A/tiny.dump B/tiny.dump && cmp A/bid.dump B/bid.dump`.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
bin=$1; out=$2; mkdir -p "$out"; rm -f "$out"/*.db*
"$bin" run "$root/tests/fixtures/tiny.toml" --db "$out/tiny.db" --threads 2 >/dev/null 2>&1
"$bin" run "$here/bidirectional-sensor-2g.toml" --db "$out/bid.db" --threads 2 >/dev/null 2>&1
for n in tiny bid; do
  for t in runs generations robots trials; do
    cols=$(sqlite3 "$out/$n.db" "SELECT group_concat(CASE WHEN name = 'genome' THEN 'quote(genome)' ELSE name END, ',') FROM pragma_table_info('$t') WHERE name <> 'created_at'")
    echo "== $t"; sqlite3 "$out/$n.db" "SELECT $cols FROM $t ORDER BY 1"
  done > "$out/$n.dump"
  sha256sum "$out/$n.dump"
done
