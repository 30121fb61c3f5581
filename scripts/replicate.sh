#!/usr/bin/env bash
# Runs a reduced-scale replication set, one database per environment, then draws its report.
#   scripts/replicate.sh                        scenarios/replication/ (all 24 conditions, 5 runs each)
#   SET=replication-bo20 scripts/replicate.sh   scenarios/replication-bo20/ (BO only, 20 runs each)
# Databases go to ${OUT:-$SET}/, figures and CSV to docs/$SET/ (PNG committed, SVG ignored).
# Interrupt it at any time: running it again resumes every unfinished database and skips
# finished ones.
set -euo pipefail
cd "$(dirname "$0")/.."
set_name=${SET:-replication}
out=${OUT:-$set_name}
mkdir -p "$out"
cargo build --release
for f in scenarios/"$set_name"/*.toml; do
    name=$(basename "$f" .toml)
    echo "== $name"
    ./target/release/lamarck run "$f" --db "$out/$name.db" ${THREADS:+--threads "$THREADS"}
done
./target/release/lamarck report --db "$out"/*.db --out "docs/$set_name"
./target/release/lamarck fixed-robots --db "$out/bidirectional-sensor.db" --out "docs/$set_name/fixed"
