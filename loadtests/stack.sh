#!/usr/bin/env bash
# The fleet against the deployed topology of deploy/compose.yaml, as processes on
# this host instead of containers (no Docker needed): redis-server with the compose
# file's flags, three release `coax` replicas sharing it (`--store redis://…`), and
# nginx with deploy/nginx.conf, its upstreams rewritten to the replicas' loopback
# ports. For comparison the same runs against ONE replica on the same Redis without
# nginx, and against one replica with its sessions in memory (as `measure.sh`),
# interleaved run by run so that the host's other load falls on all alike. A fresh
# topology (and an empty Redis) per run; every process is stopped on exit.
#
#   loadtests/stack.sh paced|unpaced|knee|all ["stack one memory"]
#   loadtests/stack.sh smoke          # 40 paced robots, 10 s, through nginx; exit 1 on
#                                     # any error or lost/doubled update
#
# Reports (JSON + Markdown) go to $OUT (default loadtests/results), named
# stack-… (nginx + 3 replicas + Redis), redis1-… (one replica on Redis) and
# memory1-… (one replica, sessions in memory). The
# report's "server" figures are the sum of every process of the topology (replicas,
# redis-server, nginx master and workers); LABEL.cpu.txt splits the CPU by process
# over the whole run (ramp-up included). Build first:
#   cargo build --release -j1 -p coax -p coax-loadtests --bins
# redis-server and nginx are installed with apt-get when missing (nginx-light).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-loadtests/results}
mkdir -p "$out"
for tool in redis-server:redis-server nginx:nginx-light; do
    command -v "${tool%%:*}" >/dev/null || apt-get install -y -q "${tool#*:}" >/dev/null
done

work="$(mktemp -d "${TMPDIR:-/tmp}/coax-stack.XXXXXX")"
pids=()    # the replicas and redis-server of the current topology
nginx_pid="" # nginx's master, when the topology has one
target=""  # the base URL the fleet is aimed at
failed=()  # labels of runs that failed a check or had errors

stop_topology() {
    if [[ -n "$nginx_pid" ]]; then
        kill -QUIT "$nginx_pid" 2>/dev/null || true
        wait "$nginx_pid" 2>/dev/null || true
        nginx_pid=""
    fi
    for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
    for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
    pids=()
}
cleanup() { stop_topology; rm -rf "$work"; }
trap cleanup EXIT

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1]); s.close()'; }

start_redis() {
    local port
    port="$(free_port)"
    rm -rf "$work/redis" && mkdir -p "$work/redis"
    # compose.yaml's flags; its data volume is a fresh directory here.
    redis-server --port "$port" --bind 127.0.0.1 --dir "$work/redis" \
        --appendonly yes --appendfsync everysec --save "" --maxmemory-policy noeviction \
        >"$work/redis.log" 2>&1 &
    pids+=($!)
    for _ in $(seq 1 100); do
        redis-cli -p "$port" ping 2>/dev/null | grep -q PONG && { redis_url="redis://127.0.0.1:$port/0"; return 0; }
        sleep 0.1
    done
    echo "redis-server did not start"; cat "$work/redis.log"; exit 1
}

# A replica on a free port (it logs the one it got); its address in $replica_addr.
start_replica() {
    local log="$work/coax-$1.log"
    # compose.yaml's settings (COAX_STORE, COAX_MAX_SESSIONS); no per-request log lines.
    RUST_LOG=warn,coax=info target/release/coax --bind 127.0.0.1:0 --log-format json \
        --store "$redis_url" --max-sessions 100000 >"$log" 2>&1 &
    pids+=($!)
    replica_addr=""
    for _ in $(seq 1 100); do
        replica_addr=$(grep -so '"addr":"127\.0\.0\.1:[0-9]*"' "$log" | head -n1 | cut -d'"' -f4 || true)
        [[ -n "$replica_addr" ]] && return 0
        sleep 0.1
    done
    echo "replica $1 did not start"; cat "$log"; exit 1
}

# deploy/nginx.conf with its three upstreams pointed at the replicas ($@) and a
# loopback listener; everything else (round robin, keepalive, timeouts) as deployed.
start_nginx() {
    local port
    port="$(free_port)"
    sed -e "s/server coax-1:8080/server $1/" -e "s/server coax-2:8080/server $2/" \
        -e "s/server coax-3:8080/server $3/" -e "s/listen 8080;/listen 127.0.0.1:$port;/" \
        deploy/nginx.conf >"$work/nginx.conf"
    # In the foreground (daemon off): the master is this script's child, reaped on stop.
    nginx -p "$work" -c "$work/nginx.conf" \
        -g "daemon off; pid $work/nginx.pid; error_log $work/nginx-error.log;" &
    nginx_pid=$!
    target="http://127.0.0.1:$port"
}

# stack: nginx + 3 replicas + Redis; one: one replica on Redis, no nginx; memory:
# one replica, its sessions in memory.
start_topology() {
    case "$1" in
        stack)
            start_redis
            local addrs=()
            for i in 1 2 3; do start_replica "$i"; addrs+=("$replica_addr"); done
            start_nginx "${addrs[@]}"
            ;;
        one)
            start_redis
            start_replica 1
            target="http://$replica_addr"
            ;;
        memory)
            redis_url=memory
            start_replica 1
            target="http://$replica_addr"
            ;;
        *) echo "unknown topology $1 (stack, one, memory)"; exit 2 ;;
    esac
    for _ in $(seq 1 100); do
        curl -sf "$target/readyz" >/dev/null 2>&1 && return 0
        sleep 0.1
    done
    echo "the topology did not get ready at $target"; exit 1
}

# Every pid of the topology: the ones started here, nginx's master and its workers.
topology_pids() {
    local all=("${pids[@]}")
    if [[ -n "$nginx_pid" ]]; then
        all+=("$nginx_pid")
        while read -r w; do all+=("$w"); done < <(ps -o pid= --ppid "$nginx_pid")
    fi
    local IFS=,
    echo "${all[*]}"
}

# utime + stime of each pid, in ticks: "pid command ticks" lines.
cpu_ticks() {
    local list
    IFS=, read -r -a list <<<"$1"
    for pid in "${list[@]}"; do
        local stat rest
        stat="$(cat "/proc/$pid/stat" 2>/dev/null)" || continue
        rest="${stat##*) }"
        read -r -a f <<<"$rest"
        echo "$pid $(cat "/proc/$pid/comm") $((f[11] + f[12]))"
    done
}

# One run against a fresh topology ($1: stack|one|memory); the rest are the
# generator's flags.
load() {
    local config=$1 label=$2
    shift 2
    local prefix
    case "$config" in stack) prefix=stack ;; one) prefix=redis1 ;; *) prefix=memory1 ;; esac
    start_topology "$config"
    local all before t0
    all="$(topology_pids)"
    before="$(cpu_ticks "$all")"
    t0=$(date +%s.%N)
    echo "== $prefix-$label: $target, pids $all, load average $(cut -d' ' -f1-3 /proc/loadavg)"
    if ! target/release/coax-loadtests --host "$target" --server-pid "$all" \
        --report "$out" --label "$prefix-$label" "$@" | tail -n 20; then
        failed+=("$prefix-$label")
        # The replicas log each 5xx with its cause ("request refused"): keep them.
        mkdir -p "$out/$prefix-$label.logs"
        cp "$work"/*.log "$out/$prefix-$label.logs/"
    fi
    local wall
    wall=$(awk -v a="$(date +%s.%N)" -v b="$t0" 'BEGIN { print a - b }')
    LC_ALL=C join <(echo "$before" | LC_ALL=C sort) <(cpu_ticks "$all" | LC_ALL=C sort) \
        | awk -v wall="$wall" '{ printf "%s %s %.2f cores\n", $1, $2, ($5 - $3) / 100 / wall }' \
        >"$out/$prefix-$label.cpu.txt"
    echo "   CPU by process over ${wall%.*} s: $(awk '{ printf "%s %s, ", $2, $3 }' "$out/$prefix-$label.cpu.txt")"
    stop_topology
}

paced() {
    for c in $configs; do load "$c" paced-1000 --users 1000 --ramp-up 10 --run-time 30; done
}

unpaced() {
    for users in 4 16 64; do
        for c in $configs; do
            load "$c" "unpaced-$users" --users "$users" --pacing unpaced --ramp-up 1 --run-time 15
        done
    done
}

knee() {
    for users in ${KNEE_USERS:-250 500 1000 1500}; do
        for c in $configs; do
            load "$c" "knee-$users" --users "$users" --ramp-up 10 --run-time 20
        done
    done
}

smoke() {
    load stack smoke --users 40 --ramp-up 2 --run-time "${SMOKE_RUN_TIME:-8}" --read-every 20
}

configs=${2:-stack one memory}
case "${1:-all}" in
    paced) paced ;;
    unpaced) unpaced ;;
    knee) knee ;;
    smoke) smoke ;;
    all) paced; unpaced; knee ;;
    *) echo "usage: $0 paced|unpaced|knee|smoke|all [\"stack one memory\"]"; exit 2 ;;
esac
if ((${#failed[@]})); then
    echo "FAILED: ${failed[*]}"
    exit 1
fi
