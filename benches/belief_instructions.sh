#!/usr/bin/env bash
# Instructions per belief update and per whole `Session::observe` (the update plus the
# predictive residual, evidence and fingerprint; examples/belief_instructions.rs under
# valgrind's callgrind): each case run with N and 2N updates, the difference divided by N, so
# that start-up and set-up cancel. `two_families` is the β pair of the belief bench:
# both families × 30 v0 (|Φ| 60) and the same × 5 β (|Φ| 300). Needs valgrind
# (Debian: `apt-get install valgrind`).
#
#   benches/belief_instructions.sh [N] [MODEL…]   # N = 500, all models by default; ≈ 6 minutes
#   benches/belief_instructions.sh 500 two_families
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-500}
models=("${@:2}")
[ ${#models[@]} -gt 0 ] || models=(features idm two_families)
cargo build --release --example belief_instructions
bin=target/release/examples/belief_instructions
count() {
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" "$@" 2>&1 \
        | awk '/Collected :/ {print $NF}'
}
per() {
    local one two
    one=$(count "$@" "$n" ${mode:+"$mode"})
    two=$(count "$@" $((2 * n)) ${mode:+"$mode"})
    echo $(( (two - one) / n ))
}
echo "| model | |Φ| | instructions per update | per \`Session::observe\` |"
echo "| --- | ---: | ---: | ---: |"
for model in "${models[@]}"; do
    case $model in two_families) sizes="60 300" ;; *) sizes="30 900" ;; esac
    for phi in $sizes; do
        update=$(mode='' per "$model" "$phi")
        observe=$(mode=observe per "$model" "$phi")
        echo "| \`$model\` | $phi | $update | $observe |"
    done
done
