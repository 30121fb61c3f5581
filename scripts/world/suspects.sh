#!/bin/sh
# Creep under each suspect changed alone (issue 10 item 1). Needs the LMK_* experiment knobs
# of the measurement build; prints one line per setting.
# The LMK_* knobs existed only in the uncommitted measurement build (docs/WORLD.md lists them);
# on the committed code every setting prints the same figures.
T=${T:?set T to the integration test binary, target/release/deps/integration-*}
N=${N:-40}
run() { printf '%-40s ' "$*"; env N=$N "$@" $T --ignored --nocapture print_creep 2>&1 | grep -E '^creep|issue body 500' | tr '\n' ' '; echo; }
run env BASELINE=1
for kv in "$@"; do run env $kv; done
