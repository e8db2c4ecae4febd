#!/usr/bin/env bash
# Instructions per HTTP observation (`POST /v1/sessions/{id}/observations`, the fleet
# load test's session and observations, through the real router without TCP;
# examples/observe_instructions.rs under valgrind's callgrind): 200 and 400
# observations, the difference divided by 200, so that start-up and set-up cancel.
# Needs valgrind (Debian: `apt-get install valgrind`).
#
#   benches/observe_instructions.sh [BINARY] [CALLGRIND OPTIONS...]   # ≈ 30 s
#
# BINARY is the example built elsewhere (another commit's worktree); by default it is
# built here. An option such as `--collect-atstart=no --toggle-collect=FUNCTION`
# counts only the instructions inside FUNCTION (docs/benchmarks.md).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-}
[ $# -gt 0 ] && shift
if [ -z "$bin" ]; then
    cargo build --release --example observe_instructions
    bin=target/release/examples/observe_instructions
fi
count() {
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 \
        | awk '/Collected :/ {print $NF}'
}
one=$(count "$@" "$bin" 200 400)
two=$(count "$@" "$bin" 400 400)
echo "$(( (two - one) / 200 )) instructions per observation"
"$bin" 400 400 digest
