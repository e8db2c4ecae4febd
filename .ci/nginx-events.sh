#!/usr/bin/env bash
# The event stream behind deploy/nginx.conf: the coax debug binary on a free
# loopback port, nginx (apt-get install nginx-light when missing) with
# deploy/nginx.conf, its upstreams pointed at that server, then through nginx: a
# stream opened, an observation posted, and its event read within 3 s while the
# stream is still open; a delete ends the stream with `end`. About 10 s.
# It shows the events route works through this config (its location, HTTP/1.1 to
# the upstream); it does not show that `proxy_buffering off` is needed: nginx 1.22
# passed the events on just as fast with buffering on (tried by hand), so that
# directive, and the server's `X-Accel-Buffering: no`, are there for setups that do
# hold small answers back (caching, compression modules).
#
# Environment: COAX_BIN (default: target/debug/coax, built here).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if ! command -v nginx >/dev/null; then
    apt-get install -y -q nginx-light >/dev/null
fi
if [[ -z "${COAX_BIN:-}" ]]; then
    cargo build -j"${CARGO_JOBS:-1}" -p coax --bin coax
    COAX_BIN="$root/target/debug/coax"
fi

work="$(mktemp -d "${TMPDIR:-/tmp}/coax-nginx.XXXXXX")"
pids=()
cleanup() {
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
    [[ -f "$work/nginx.pid" ]] && kill "$(cat "$work/nginx.pid")" 2>/dev/null || true
    rm -rf "$work"
}
trap cleanup EXIT

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1]); s.close()'; }
coax_port="$(free_port)"
nginx_port="$(free_port)"

"$COAX_BIN" --bind "127.0.0.1:$coax_port" >"$work/coax.log" 2>&1 &
pids+=($!)

# deploy/nginx.conf with one upstream, this server, and a loopback listener.
sed -e "/server coax-[23]:8080/d" \
    -e "s/server coax-1:8080/server 127.0.0.1:$coax_port/" \
    -e "s/listen 8080;/listen 127.0.0.1:$nginx_port;/" \
    deploy/nginx.conf >"$work/nginx.conf"
nginx -p "$work" -c "$work/nginx.conf" -g "pid $work/nginx.pid; error_log $work/error.log;"

base="http://127.0.0.1:$nginx_port"
for _ in $(seq 1 100); do
    curl -sf "$base/healthz" >/dev/null 2>&1 && break
    sleep 0.1
done

id="$(curl -sf "$base/v1/sessions" -H 'content-type: application/json' \
    -d '{"parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": 5}]}' \
    | python3 -c 'import sys, json; print(json.load(sys.stdin)["id"])')"
curl -sN "$base/v1/sessions/$id/events" >"$work/stream" &
reader=$!
pids+=($reader)
sleep 0.5
curl -sf "$base/v1/sessions/$id/observations" -H 'content-type: application/json' -d '{
  "step": 1,
  "state": {"vehicles": [
    {"id": "av", "role": "robot", "lane": 0, "x": 150, "v": 20},
    {"id": "human", "role": "human", "lane": 0, "x": 100, "v": 21}]},
  "robot_action": 0.0, "human_action": 0.3}' >/dev/null

wait_for() {
    for _ in $(seq 1 30); do
        grep -q "$1" "$work/stream" && return 0
        sleep 0.1
    done
    echo "nginx-events.sh: no '$1' through nginx within 3 s; got:"; cat "$work/stream"
    exit 1
}
wait_for "event: observation"
kill -0 "$reader" || { echo "nginx-events.sh: the stream closed early"; exit 1; }
curl -sf -X DELETE "$base/v1/sessions/$id" >/dev/null
wait_for "event: end"
for _ in $(seq 1 30); do
    kill -0 "$reader" 2>/dev/null || break
    sleep 0.1
done
if kill -0 "$reader" 2>/dev/null; then
    echo "nginx-events.sh: the stream did not close after its end event"
    exit 1
fi
echo "nginx-events.sh: events pass through deploy/nginx.conf as they happen"
