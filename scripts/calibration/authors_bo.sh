#!/bin/bash
# The authors' BO (their learn.py via ../shared/calibration/bo_lifetime.py), 5 seeds x 4 bodies
# (the two calibration bodies and two evolved ones from docs/replication*/fixed/), the paper's
# length scale 10, 50 trials of 500 steps. Skips lifetimes already written, so it resumes.
#   AUTHORS=/work/authors VENV=/work/authors-venv OUT=docs/calibration/authors-bo scripts/calibration/authors_bo.sh
#   python3 scripts/calibration/authors_bo_table.py docs/calibration/authors-bo   # the table
set -euo pipefail
OUT=${OUT:-docs/calibration/authors-bo}
mkdir -p "$OUT"
OUT=$(realpath "$OUT")
cd "$(dirname "$0")/../../../shared/calibration"
for spec in "00000/00000/03330/01010/01010:4 5 1 2 3" "00300/01330/11111/01010/01010:3 4 5 1 2" "44300/43330/30100/43120/04430:1 2 3 4 5" "41230/40400/33143/04224/01001:1 2 3 4 5"; do
  body=${spec%%:*}; seeds=${spec#*:}
  for s in $seeds; do
    out=$OUT/$(echo $body | tr / _)-s$s.json
    [ -s $out ] && continue
    echo "$(date +%T) $body seed $s"
    nice -n 10 "${VENV:-/work/authors-venv}/bin/python" bo_lifetime.py --authors "${AUTHORS:-/work/authors}" --body $body --seed $s --length-scale 10 --out $out > $out.log 2>&1
  done
done
echo "$(date +%T) done"
