#!/usr/bin/env bash
# Instructions per belief update and per whole `Session::observe` (the update plus the
# predictive residual, evidence and fingerprint; examples/belief_instructions.rs under
# valgrind's callgrind): each case run with N and 2N updates, the difference divided by N, so
# that start-up and set-up cancel. Needs valgrind (Debian: `apt-get install valgrind`).
#
#   benches/belief_instructions.sh [N]      # N = 500 by default; ≈ 4 minutes
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-500}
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
for model in features idm; do
    for phi in 30 900; do
        update=$(mode='' per "$model" "$phi")
        observe=$(mode=observe per "$model" "$phi")
        echo "| \`$model\` | $phi | $update | $observe |"
    done
done
