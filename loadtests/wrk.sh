#!/usr/bin/env bash
# An HTTP comparison: the observation endpoint against GET /healthz, both
# measured with wrk over HTTP/1.1 keep-alive against one fresh release server, in the
# same run (one connection per wrk thread, each thread on its own session).
#   cargo build --release -p coax && loadtests/wrk.sh [CONNECTIONS] [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
conns=${1:-4}
secs=${2:-10}
log=$(mktemp)
target/release/coax --bind 127.0.0.1:0 --log-format json >"$log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null || true; rm -f "$log" "$log.observe"' EXIT
addr=""
for _ in $(seq 1 100); do
    addr=$(grep -o '"addr":"127\.0\.0\.1:[0-9]*"' "$log" | head -n1 | cut -d'"' -f4 || true)
    [ -n "$addr" ] && break
    sleep 0.1
done
[ -n "$addr" ] || { echo "the server did not start"; cat "$log"; exit 1; }
ids=()
for _ in $(seq 1 "$conns"); do
    ids+=("$(curl -sf "http://$addr/v1/sessions" -H 'content-type: application/json' \
        -d '{"parameters":[{"name":"desired_velocity","min":0,"max":36,"count":30}]}' |
        python3 -c 'import sys, json; print(json.load(sys.stdin)["id"])')")
done
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== GET /healthz, $conns connections, $secs s"
wrk -t"$conns" -c"$conns" -d"${secs}s" --latency "http://$addr/healthz"
echo "== POST /v1/sessions/{id}/observations (|Φ| = 30, |U^H| = 25), $conns connections, $secs s"
SESSIONS=$(IFS=,; echo "${ids[*]}") wrk -t"$conns" -c"$conns" -d"${secs}s" --latency \
    -s loadtests/wrk/observe.lua "http://$addr" | tee "$log.observe"
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
# Every observation must have been answered 200 (wrk counts the others).
if grep -q "Non-2xx" "$log.observe"; then
    echo "some observations were refused"; exit 1
fi
for id in "${ids[@]}"; do
    curl -sf "http://$addr/v1/sessions/$id" >/dev/null || { echo "session $id lost"; exit 1; }
done
