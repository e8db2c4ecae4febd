#!/usr/bin/env bash
# The measurements in loadtests/README.md: the release `coax` server and the load
# generator as two processes on loopback, a fresh server per run, each run ≤ 60 s.
#
#   loadtests/measure.sh paced|unpaced|held|knee|streams|all
#
# Reports (JSON + Markdown) go to $OUT (default loadtests/results). Build first:
#   cargo build --release -j1 -p coax -p coax-loadtests --bins
set -euo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-loadtests/results}
mkdir -p "$out"
server=""
addr=""

start_server() {
    local log="$out/server.log"
    # No per-request log lines (tower_http at INFO), but the "listening" line.
    RUST_LOG=warn,coax=info "${server_bin:-target/release/coax}" --bind 127.0.0.1:0 --log-format json "$@" >"$log" 2>&1 &
    server=$!
    addr=""
    for _ in $(seq 1 100); do
        addr=$(grep -o '"addr":"127\.0\.0\.1:[0-9]*"' "$log" | head -n1 | cut -d'"' -f4 || true)
        [ -n "$addr" ] && return 0
        sleep 0.1
    done
    echo "the server did not start"; cat "$log"; exit 1
}

stop_server() {
    if [ -n "$server" ] && kill -0 "$server" 2>/dev/null; then
        kill -TERM "$server"
        wait "$server" || true
    fi
    server=""
}
trap stop_server EXIT

# Runs the load generator against the current server; a failed check is recorded in
# the report and does not stop the remaining runs.
load() {
    target/release/coax-loadtests --host "http://$addr" --server-pid "$server" \
        --report "$out" "$@" | tail -n 20 || true
}

# GET /healthz with wrk: 1 thread, $1 connections, $2 s.
healthz() {
    wrk -t1 -c"$1" -d"$2"s --latency "http://$addr/healthz"
}

paced() {
    start_server
    load --label paced-1000 --users 1000 --ramp-up 10 --run-time 30
    stop_server
    # The fleet target: the same fleet plus 100 probe plans/s (K = 2, hold 5).
    start_server
    load --label paced-1000-plans-100 --users 1000 --ramp-up 10 --run-time 30 \
        --plans-per-s 100 --probe-share 1
    stop_server
    # The same with K = 3: more planning than the machine has beside the fleet.
    start_server
    load --label paced-1000-plans-100-k3 --users 1000 --ramp-up 10 --run-time 30 \
        --plans-per-s 100 --probe-share 1 --plan-horizon 3
    stop_server
}

unpaced() {
    start_server
    healthz 16 10 >"$out/healthz-alone.txt"
    for users in 4 16 64; do
        load --label "unpaced-$users" --users "$users" --pacing unpaced --ramp-up 1 --run-time 15
    done
    # The saturating load again, with /healthz measured beside it.
    healthz 4 15 >"$out/healthz-beside-unpaced-16.txt" &
    local wrk=$!
    load --label unpaced-16-with-healthz --users 16 --pacing unpaced --ramp-up 1 --run-time 15
    wait "$wrk"
    stop_server
}

held() {
    start_server
    # 10 000 sessions (the default --max-sessions), each stepping at 0.5 Hz.
    load --label held-10000 --users 10000 --step-hz 0.5 --read-every 0 --ramp-up 25 --run-time 20
    stop_server
}

knee() {
    for users in ${KNEE_USERS:-250 500 750 1000 1500}; do
        start_server
        load --label "knee-$users" --users "$users" --ramp-up 10 --run-time 20
        stop_server
    done
}

# The cost of the event streams to the observation path: the same fleet without and
# with one stream reader per session (--streams), interleaved A B A B in one run so
# the machine's other load falls on both alike. Unpaced (the observation rate the
# server reaches; STREAMS_ROUNDS rounds, default 2) and, unless
# STREAMS_UNPACED_ONLY=1, the paced fleet of 1000 (alone with STREAMS_PACED_ONLY=1;
# STREAMS_PACED_ROUNDS rounds, default 1). STREAMS_SERVERS="old/coax new/coax"
# interleaves several server binaries too (before/after a change; the labels then
# name each binary's parent folder). Ratios: python3 loadtests/streams_ratios.py $OUT
streams() {
    local limits=(--max-streams 4096 --max-streams-per-tenant 4096)
    local servers=(${STREAMS_SERVERS:-target/release/coax})
    local rounds paced_rounds
    rounds=$(seq 1 "${STREAMS_ROUNDS:-2}")
    paced_rounds=$(seq 1 "${STREAMS_PACED_ROUNDS:-1}")
    [ "${STREAMS_PACED_ONLY:-0}" = 1 ] && rounds=""
    [ "${STREAMS_UNPACED_ONLY:-0}" = 1 ] && paced_rounds=""
    local fleet
    for fleet in unpaced paced; do
        local these=$rounds
        [ "$fleet" = paced ] && these=$paced_rounds
        for round in $these; do
            for server_bin in "${servers[@]}"; do
                local tag=""
                [ "${#servers[@]}" -gt 1 ] && tag="-$(basename "$(dirname "$server_bin")")"
                for mode in without with; do
                    local flag=()
                    [ "$mode" = with ] && flag=(--streams)
                    start_server "${limits[@]}"
                    if [ "$fleet" = unpaced ]; then
                        load --label "streams-unpaced-64$tag-$mode-$round" --users 64 \
                            --pacing unpaced --ramp-up 2 --run-time 15 "${flag[@]}"
                    else
                        load --label "streams-paced-1000$tag-$mode-$round" --users 1000 \
                            --ramp-up 10 --run-time 20 "${flag[@]}"
                    fi
                    stop_server
                done
            done
        done
    done
    server_bin=""
}

case "${1:-all}" in
    paced) paced ;;
    unpaced) unpaced ;;
    held) held ;;
    knee) knee ;;
    streams) streams ;;
    all) paced; unpaced; held; knee ;;
    *) echo "usage: $0 paced|unpaced|held|knee|streams|all"; exit 2 ;;
esac
