#!/usr/bin/env bash
# Smoke load test: the release `coax` server as its own process on a free
# loopback port, and a few dozen simulated robots for a few seconds against it.
# Fails on any request error, wrong acknowledgement or lost/doubled update.
#
#   .ci/loadtests.sh                 # 40 robots, 2 s ramp-up, 6 s run
#   SMOKE_USERS=80 .ci/loadtests.sh  # more robots
#
# Then the same fleet through the deployed topology as processes (loadtests/stack.sh
# smoke: nginx + 3 replicas + Redis, 40 robots, 8 s; STACK_SMOKE=0 skips it), which
# fails on any error or on an update lost or doubled across replicas.
#
# The reports go to target/loadtests/{smoke,stack-smoke}.{json,md}.
set -euo pipefail
cd "$(dirname "$0")/.."

users=${SMOKE_USERS:-40}
run_time=${SMOKE_RUN_TIME:-6}
jobs=${CARGO_BUILD_JOBS:-1}
out=target/loadtests
mkdir -p "$out"

echo "== loadtests: building (release, -j$jobs)"
cargo build --release -j"$jobs" -p coax -p coax-loadtests --bins

log="$out/smoke-server.log"
# Port 0: the server picks a free port and logs it ("listening", addr=…).
RUST_LOG=warn,coax=info target/release/coax --bind 127.0.0.1:0 --log-format json >"$log" 2>&1 &
server=$!
stop_server() {
    if kill -0 "$server" 2>/dev/null; then
        kill -TERM "$server"
        wait "$server" || true
    fi
}
trap stop_server EXIT

addr=""
for _ in $(seq 1 100); do
    addr=$(grep -o '"addr":"127\.0\.0\.1:[0-9]*"' "$log" | head -n1 | cut -d'"' -f4 || true)
    [ -n "$addr" ] && break
    kill -0 "$server" 2>/dev/null || { echo "the server exited:"; cat "$log"; exit 1; }
    sleep 0.1
done
[ -n "$addr" ] || { echo "the server did not report its address:"; cat "$log"; exit 1; }
echo "== loadtests: server pid $server on $addr"

# Paced at 10 Hz, a belief read every 20 steps; plans stay at 0/s until the plan
# endpoint is merged (then add: --plans-per-s 5).
target/release/coax-loadtests \
    --host "http://$addr" --server-pid "$server" \
    --users "$users" --ramp-up 2 --run-time "$run_time" \
    --pacing paced --read-every 20 \
    --label smoke --report "$out"
echo "== loadtests: smoke passed"
stop_server

if [ "${STACK_SMOKE:-1}" != 0 ]; then
    echo "== loadtests: stack smoke (nginx + 3 replicas + Redis, loadtests/stack.sh)"
    OUT="$out" loadtests/stack.sh smoke
    echo "== loadtests: stack smoke passed"
fi
