#!/usr/bin/env bash
# Runs the reduced-scale replication (scenarios/replication/*.toml), one database per
# environment under ${OUT:-replication}/, then draws the report and the fixed-robot analysis. Interrupt it at any time:
# running it again resumes every unfinished database and skips finished ones.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-replication}
mkdir -p "$out"
cargo build --release
for f in scenarios/replication/*.toml; do
    name=$(basename "$f" .toml)
    echo "== $name"
    ./target/release/lamarck run "$f" --db "$out/$name.db" ${THREADS:+--threads "$THREADS"}
done
./target/release/lamarck report --db "$out"/*.db --out docs/replication
./target/release/lamarck fixed-robots --db "$out/bidirectional-sensor.db" --out docs/replication/fixed
