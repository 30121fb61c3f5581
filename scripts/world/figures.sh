#!/bin/sh
# All validity figures of docs/WORLD.md for one knob setting (arguments: LMK_*=value ...):
# creep over 100 bodies x 3 constant actions, its decomposition, the drop-and-settle test,
# mirror and landscape figures. T is the integration test binary. Arguments are passed to
# env (the LMK_* knobs of docs/WORLD.md existed only in the measurement build).
T=${T:?set T to the integration test binary, target/release/deps/integration-*}
echo "== $*"
env "$@" $T --ignored --nocapture print_creep 2>&1 | grep '^creep'
env "$@" TOP=0 $T --ignored --nocapture print_worst_creep 2>&1 | grep -E 'episodes|late'
env "$@" $T --ignored --nocapture print_settle 2>&1 | grep ' dx '
[ -n "$NO_ML" ] || env "$@" $T --ignored --nocapture print_mirror_landscape 2>&1 | grep -E '^mirror|^landscape'
