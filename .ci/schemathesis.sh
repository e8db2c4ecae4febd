#!/usr/bin/env bash
# Fuzzes the served API with schemathesis: a fresh venv with schemathesis
# from PyPI, the coax debug binary (built with -j1 unless COAX_BIN is given) on a free
# loopback port with an API key, then `schemathesis run` against /openapi.json with
# a fixed seed and a bounded number of examples per operation. Fails on any 5xx or
# any response that does not conform to the spec.
#
# Every check runs but positive_data_acceptance ("schema-valid data gets 2xx"): JSON
# Schema counts 3.0 as an integer, and Coax refuses a number with a fraction part
# (even `.0`) where an integer goes (422), deliberately; and a schema cannot state
# every cross-field rule (e.g. a grid's min ≤ max). Those 422s are not failures.
#
# Environment:
#   COAX_BIN       the coax binary (default: target/debug/coax, built here)
#   ST_SEED        schemathesis seed (default: 8)
#   ST_EXAMPLES    most examples per operation and phase (default: 100)
#   ST_VENV        venv directory (default: a fresh temporary one, removed after)
#   PYTHON         interpreter for the venv (default: python3)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
started=$(date +%s)
seed="${ST_SEED:-8}"
examples="${ST_EXAMPLES:-100}"

work="$(mktemp -d "${TMPDIR:-/tmp}/coax-schemathesis.XXXXXX")"
server_pid=""
cleanup() {
    if [[ -n "$server_pid" ]]; then
        kill "$server_pid" 2>/dev/null || true
        wait "$server_pid" 2>/dev/null || true
    fi
    rm -rf "$work"
}
trap cleanup EXIT

if [[ -z "${COAX_BIN:-}" ]]; then
    cargo build -j"${CARGO_JOBS:-1}" -p coax --bin coax
    COAX_BIN="$root/target/debug/coax"
fi

venv="${ST_VENV:-$work/venv}"
if [[ ! -x "$venv/bin/schemathesis" ]]; then
    "${PYTHON:-python3}" -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --upgrade pip
    "$venv/bin/python" -m pip install --quiet schemathesis
fi
"$venv/bin/schemathesis" --version

port="$("$venv/bin/python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1]); s.close()')"
key="schemathesis-$(date +%s%N)"
printf 'fuzz:%s\n' "$key" > "$work/keys"
# A small planner budget keeps every generated plan fast: a plan over it is 422,
# never a 503 from the request timeout.
"$COAX_BIN" --bind "127.0.0.1:$port" --api-keys "$work/keys" \
    --max-plan-work 1e8 --max-sessions 100000 --planner-threads 1 \
    > "$work/server.log" 2>&1 &
server_pid=$!
for _ in $(seq 1 100); do
    if "$venv/bin/python" -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:$port/healthz')" 2>/dev/null; then
        break
    fi
    sleep 0.1
done

set +e
# Run in the temporary directory: schemathesis keeps a cache in `.schemathesis/`.
cd "$work"
# The event stream (`/events`) answers until its session ends: the stateful phase,
# which follows the created session's `Location` to it, would hold each stream until
# the request timeout. It gets its own run without that phase, below.
"$venv/bin/schemathesis" run "http://127.0.0.1:$port/openapi.json" \
    --exclude-path-regex '/events$' \
    --checks all \
    --exclude-checks positive_data_acceptance \
    --seed "$seed" \
    --max-examples "$examples" \
    --workers 1 \
    --generation-database none \
    --header "Authorization: Bearer $key" \
    --request-timeout 30 \
    --no-color \
    --report junit --report-dir "$root/target/schemathesis"
status=$?
"$venv/bin/schemathesis" run "http://127.0.0.1:$port/openapi.json" \
    --include-path-regex '/events$' \
    --phases examples,coverage,fuzzing \
    --checks all \
    --exclude-checks positive_data_acceptance \
    --seed "$seed" \
    --max-examples "$(( examples < 30 ? examples : 30 ))" \
    --workers 1 \
    --generation-database none \
    --header "Authorization: Bearer $key" \
    --request-timeout 30 \
    --no-color || status=1
set -e
cd "$root"

if grep -q "panicked" "$work/server.log"; then
    echo "schemathesis.sh: the server panicked:"
    grep -A5 "panicked" "$work/server.log"
    status=1
fi
echo "schemathesis.sh: seed $seed, at most $examples examples per operation, $(( $(date +%s) - started )) s, exit $status"
exit "$status"
