#!/usr/bin/env bash
# CI step for the Redis session store: makes sure redis-server is installed (the
# tests in tests/redis start their own, on free loopback ports, and fail without
# it), then runs those tests. Plain `cargo test` runs them too, so call this before
# it on a fresh machine (or export COAX_REDIS_SERVER to a redis-server binary).
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v redis-server >/dev/null && [[ -z "${COAX_REDIS_SERVER:-}" ]]; then
    echo "installing redis-server (Debian package)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq redis-server >/dev/null
fi
# Never the system service: the tests start and stop their own processes.
export COAX_REDIS_SERVER=${COAX_REDIS_SERVER:-$(command -v redis-server)}
"$COAX_REDIS_SERVER" --version

start=$(date +%s)
cargo test -j1 --locked --test redis
echo "redis tests: $(( $(date +%s) - start )) s"
