#!/usr/bin/env bash
# Verifies the container image as far as a machine without a Docker engine and
# without access to any image registry can (see deploy/README.md):
#
#  1. the Dockerfile's dependency layer: its stub step, replayed on the host with
#     the same script and the same `cargo build --locked` command;
#  2. the runtime stage (deploy/Dockerfile.prebuilt, kept equal to the Dockerfile's)
#     built by buildah on a Debian bookworm base made offline with debootstrap,
#     around the release binary built on the host;
#  3. the image's configuration (user 10001, port 8080, HEALTHCHECK, entrypoint);
#  4. the server run from the image's root file system as user 10001 (chroot):
#     /healthz, `coax healthcheck`, and /readyz over a Redis.
#
# Needs root, buildah, debootstrap, curl, redis-server (apt-get installs them:
# `deploy/verify-image.sh --install`). Environment:
#   COAX_BINARY   a prebuilt release binary (default: cargo build --release; step 1
#                 leaves the coax crate to be rebuilt, a few minutes)
#   ROOTFS_CACHE  where the debootstrapped base is kept between runs
#                 (default /var/cache/coax-image/bookworm-minbase)
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

log() { printf '\n== %s\n' "$*"; }
fail() { printf 'FAILED: %s\n' "$*" >&2; exit 1; }

if [[ "${1:-}" == "--install" ]]; then
    need=()
    for tool in buildah debootstrap curl redis-server; do
        command -v "$tool" >/dev/null || need+=("$tool")
    done
    if ((${#need[@]})); then
        apt-get update -qq
        apt-get install -y -qq buildah debootstrap curl redis-server >/dev/null
    fi
fi
for tool in buildah debootstrap curl redis-server chroot; do
    command -v "$tool" >/dev/null || fail "$tool is not installed (run with --install)"
done
[[ $(id -u) == 0 ]] || fail "must run as root (debootstrap, buildah mount, chroot)"

# No Docker daemon, probably inside a container: chroot isolation works where user
# namespaces may not. (Set STORAGE_DRIVER=vfs where overlay mounts fail.)
export BUILDAH_ISOLATION=chroot
work=$(mktemp -d /tmp/coax-image.XXXXXX)
containers=()
pids=()
cleanup() {
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
    for c in "${containers[@]}"; do
        buildah umount "$c" >/dev/null 2>&1 || true
        buildah rm "$c" >/dev/null 2>&1 || true
    done
    rm -rf "$work"
}
trap cleanup EXIT

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

wait_http() { # URL [expected status]
    for _ in $(seq 1 100); do
        code=$(curl -s -o /dev/null -w '%{http_code}' --max-time 1 "$1" || true)
        [[ "$code" == "${2:-200}" ]] && return 0
        sleep 0.1
    done
    fail "$1 did not answer ${2:-200} (last: $code)"
}

# A prebuilt binary is set aside first: step 1 removes target/release/coax.
prebuilt=""
if [[ -n "${COAX_BINARY:-}" ]]; then
    prebuilt="$work/coax.prebuilt"
    cp "$COAX_BINARY" "$prebuilt"
fi

log "1. dependency layer: stubs + cargo build --locked with only the manifests"
stub="$work/stub"
mkdir -p "$stub"
# The same files the Dockerfile copies before its first RUN.
for m in $(sed -n 's/^COPY \(.*Cargo.toml\) .*/\1/p' Dockerfile) Cargo.toml; do
    for f in $m; do
        [[ "$f" == Cargo.lock ]] && continue
        mkdir -p "$stub/$(dirname "$f")"
        cp "$f" "$stub/$f"
    done
done
cp Cargo.lock "$stub/"
manifests=$(sed -n 's/^RUN stub-sources \(.*\) \\$/\1/p' Dockerfile)
[[ -n "$manifests" ]] || fail "cannot find the stub-sources step in the Dockerfile"
# Build in the repository's target directory to reuse its compiled dependencies
# (same versions, features, profile). The stub crates get the same artifact names
# as the real ones (Cargo leaves a member's path out of its hash), so remove them
# afterwards, exactly as the Dockerfile does, or the next build would link them.
(cd "$stub" && "$repo/deploy/stub-sources.sh" $manifests > stubs \
    && echo "stubs: $(tr '\n' ' ' < stubs)" \
    && CARGO_TARGET_DIR="$repo/target" cargo build -j"${CARGO_BUILD_JOBS:-1}" --release --locked -p coax --bin coax --quiet) \
    || fail "the dependency layer does not build"
rm -rf "$repo"/target/release/.fingerprint/coax-* "$repo"/target/release/deps/coax-* \
    "$repo"/target/release/deps/libcoax-* "$repo/target/release/coax"
echo "ok: the workspace loads and the dependency graph builds from manifests and stubs"

log "2. runtime base: Debian bookworm minbase by debootstrap"
rootfs=${ROOTFS_CACHE:-/var/cache/coax-image/bookworm-minbase}
if [[ ! -x "$rootfs/usr/sbin/useradd" ]]; then
    rm -rf "$rootfs"
    mkdir -p "$(dirname "$rootfs")"
    debootstrap --variant=minbase bookworm "$rootfs" http://deb.debian.org/debian > "$work/debootstrap.log" 2>&1 \
        || { tail -20 "$work/debootstrap.log"; fail "debootstrap"; }
fi
base=localhost/coax-base:bookworm
if ! buildah inspect --type image "$base" >/dev/null 2>&1; then
    c=$(buildah from scratch)
    containers+=("$c")
    mnt=$(buildah mount "$c")
    tar -C "$rootfs" -c . | tar -C "$mnt" -x
    buildah umount "$c" >/dev/null
    buildah config --cmd /bin/bash "$c"
    buildah commit --quiet "$c" "$base" >/dev/null
fi
echo "ok: $base"

log "3. runtime stage around the host's release binary"
# The runtime stages must not drift apart: equal but for the COPY of the binary.
runtime() { sed -n '/^FROM ${RUNTIME_IMAGE} AS runtime/,$p' "$1" | grep -v '^COPY '; }
diff <(runtime Dockerfile) <(runtime deploy/Dockerfile.prebuilt) \
    || fail "deploy/Dockerfile.prebuilt's runtime stage differs from the Dockerfile's"
mkdir -p "$work/context"
if [[ -n "$prebuilt" ]]; then
    cp "$prebuilt" "$work/context/coax"
else
    cargo build -j"${CARGO_BUILD_JOBS:-1}" --release --locked --bin coax --quiet
    cp target/release/coax "$work/context/coax"
fi
buildah bud --quiet --format docker --isolation chroot --layers=false \
    --build-arg RUNTIME_IMAGE="$base" \
    -f deploy/Dockerfile.prebuilt -t localhost/coax:verify "$work/context" >/dev/null \
    || fail "buildah bud"
inspect() { buildah inspect --type image --format "$1" localhost/coax:verify; }
[[ $(inspect '{{.Docker.Config.User}}') == 10001 ]] || fail "user is not 10001"
inspect '{{.Docker.Config.ExposedPorts}}' | grep -q '8080/tcp' || fail "port 8080 not exposed"
inspect '{{.Docker.Config.Healthcheck.Test}}' | grep -q 'coax healthcheck' || fail "no HEALTHCHECK"
inspect '{{.Docker.Config.Entrypoint}}' | grep -q '/usr/local/bin/coax' || fail "entrypoint"
echo "ok: user $(inspect '{{.Docker.Config.User}}'), ports $(inspect '{{.Docker.Config.ExposedPorts}}'), healthcheck $(inspect '{{.Docker.Config.Healthcheck.Test}}')"

log "4. the server from the image's file system, as user 10001"
c=$(buildah from localhost/coax:verify)
containers+=("$c")
mnt=$(buildah mount "$c")
grep -q '^coax:x:10001:' "$mnt/etc/passwd" || fail "no user coax (10001) in the image"
[[ ! -e "$mnt/usr/bin/curl" ]] || echo "note: the runtime image has curl"
port=$(free_port)
run_in_image() { # ENV=… COMMAND…, with nothing of this shell's environment
    env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin "$@"
}
start_in_image() { # the same in the background: `exec`, so that $! is the server
    exec env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin "$@"
}
start_in_image COAX_BIND="127.0.0.1:$port" COAX_LOG_FORMAT=json \
    chroot --userspec=10001:10001 "$mnt" /usr/local/bin/coax > "$work/coax.log" 2>&1 &
pids+=($!)
wait_http "http://127.0.0.1:$port/healthz"
run_in_image COAX_BIND="127.0.0.1:$port" chroot --userspec=10001:10001 "$mnt" /usr/local/bin/coax healthcheck \
    || fail "coax healthcheck against a live server"
if run_in_image COAX_BIND="127.0.0.1:$(free_port)" chroot --userspec=10001:10001 "$mnt" /usr/local/bin/coax healthcheck 2>/dev/null; then
    fail "coax healthcheck succeeded with no server"
fi
id=$(curl -sf -X POST -H 'content-type: application/json' \
    -d '{"parameters":[{"name":"desired_velocity","min":10,"max":30,"count":5}]}' \
    "http://127.0.0.1:$port/v1/sessions" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])') \
    || fail "create a session"
echo "ok: /healthz, coax healthcheck (0 up, 1 down), POST /v1/sessions → $id"

redis_port=$(free_port)
redis-server --port "$redis_port" --bind 127.0.0.1 --save '' --appendonly no --dir "$work" > /dev/null 2>&1 &
pids+=($!)
port=$(free_port)
start_in_image COAX_BIND="127.0.0.1:$port" COAX_STORE="redis://127.0.0.1:$redis_port/0" \
    chroot --userspec=10001:10001 "$mnt" /usr/local/bin/coax > "$work/coax-redis.log" 2>&1 &
pids+=($!)
wait_http "http://127.0.0.1:$port/readyz"
echo "ok: /readyz with COAX_STORE=redis://…"

printf '\nimage verified: localhost/coax:verify %s\n' "$(buildah images -q localhost/coax:verify)"
