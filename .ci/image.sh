#!/usr/bin/env bash
# CI step for the container image: installs buildah, debootstrap, curl and
# redis-server if missing and runs deploy/verify-image.sh (what it checks, and what
# only a machine with Docker can, is in deploy/README.md). Slow on a cold machine:
# debootstrap fetches ~200 MB of Debian packages (about 2 min here) and the release
# build of coax takes several minutes; the base root file system is cached in
# /var/cache/coax-image for later runs on the same machine.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
deploy/verify-image.sh --install
echo "image verification: $(( $(date +%s) - start )) s"
