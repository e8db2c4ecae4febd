#!/usr/bin/env bash
# Instructions per belief update (examples/belief_instructions.rs under valgrind's
# callgrind): each case run with N and 2N updates, the difference divided by N, so
# that start-up and set-up cancel. Needs valgrind (Debian: `apt-get install valgrind`).
#
#   benches/belief_instructions.sh [N]      # N = 500 by default; ≈ 2 minutes
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-500}
cargo build --release --example belief_instructions
bin=target/release/examples/belief_instructions
count() {
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" "$@" 2>&1 \
        | awk '/Collected :/ {print $NF}'
}
echo "| model | |Φ| | instructions per update |"
echo "| --- | ---: | ---: |"
for model in features idm; do
    for phi in 30 900; do
        one=$(count "$model" "$phi" "$n")
        two=$(count "$model" "$phi" $((2 * n)))
        echo "| \`$model\` | $phi | $(( (two - one) / n )) |"
    done
done
