#!/usr/bin/env bash
# The dashboard in a real browser (tests/ui/dashboard.py): Debian's headless
# Chromium through chromium-driver and selenium (from PyPI, in a fresh venv), against
# the coax binary. Installs chromium and chromium-driver from Debian's packages when
# missing; downloads no browser of its own.
#
# Environment:
#   COAX_BIN       the coax binary (default: target/debug/coax, built if absent)
#   UI_SCREENSHOT  where the screenshot goes (default: a temporary file, so that CI
#                  leaves the committed docs/ui.png alone; set it to docs/ui.png to
#                  refresh that)
#   PYTHON         interpreter for the venv (default: python3)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
started=$(date +%s)

if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null; then
    echo "ui.sh: installing chromium and chromium-driver from Debian's packages"
    sudo=""
    if [ "$(id -u)" != 0 ]; then sudo="sudo"; fi
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
        chromium chromium-driver fonts-dejavu-core >/dev/null
fi
chromium --version

if [[ -z "${COAX_BIN:-}" ]]; then
    if [[ ! -x target/debug/coax ]]; then
        cargo build -p coax
    fi
    COAX_BIN="$root/target/debug/coax"
fi
export COAX_BIN CHROMIUM="$(command -v chromium)" CHROMEDRIVER="$(command -v chromedriver)"

venv="$(mktemp -d "${TMPDIR:-/tmp}/coax-ui-venv.XXXXXX")"
shot_dir="$(mktemp -d "${TMPDIR:-/tmp}/coax-ui-shot.XXXXXX")"
trap 'rm -rf "$venv" "$shot_dir"' EXIT
export UI_SCREENSHOT="${UI_SCREENSHOT:-$shot_dir/ui.png}"
"${PYTHON:-python3}" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
# selenium is told where chromedriver is, so its manager downloads nothing.
"$venv/bin/python" -m pip install --quiet "selenium>=4.20,<5"
export SE_OFFLINE=true SE_AVOID_STATS=true

"$venv/bin/python" tests/ui/dashboard.py
echo "ui.sh: passed after $(( $(date +%s) - started )) s"
