#!/bin/sh
# One summary line per knob setting (each argument is a space-separated list of LMK_*=value),
# from the ignored print_worst_creep test: how many episodes travel, still move, creep late.
# The LMK_* knobs existed only in the uncommitted measurement build (docs/WORLD.md lists them);
# on the committed code every setting prints the same figures.
T=${T:?set T to the integration test binary, target/release/deps/integration-*}
N=${N:-100}
for kv in "$@"; do
  printf '%-36s ' "$kv"
  env N=$N TOP=0 $kv $T --ignored --nocapture print_worst_creep 2>&1 | grep -E 'episodes|late' | tr '\n' ' '
  echo
done
