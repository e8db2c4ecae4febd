#!/usr/bin/env bash
# coax_client.gym in CI: a fresh venv, `pip install './clients/python[gym]'` from
# PyPI (gymnasium, highway-env) plus pytest, then
#   - tests/test_gym.py against real Coax servers (COAX_REQUIRE_GYM=1: a missing
#     gymnasium or highway-env fails instead of skipping);
#   - the README's example, clients/python/examples/highway_probe.py --check, for three
#     target speeds in 22–30 m/s (20 simulated s each, no rendering): exits 1 unless
#     each is identified (mean within 1.5 m/s, mass on idm >= 0.9, ego inside its band,
#     no collision);
#   - the same example with Coax's defaults instead of the preset, which must run.
#
# Environment:
#   COAX_BIN  the coax binary (default: target/debug/coax, built if absent)
#   PYTHON    interpreter for the venv (default: python3)
#   PY_VENV   venv directory (default: a fresh temporary one, removed after)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
started=$(date +%s)

if [[ -z "${COAX_BIN:-}" ]]; then
    if [[ ! -x target/debug/coax ]]; then
        echo "gym.sh: building the coax binary"
        cargo build -j"${CARGO_JOBS:-2}" --bin coax
    fi
    COAX_BIN="$root/target/debug/coax"
fi
export COAX_BIN COAX_REQUIRE_GYM=1 PYTHONDONTWRITEBYTECODE=1

if [[ -n "${PY_VENV:-}" ]]; then
    venv="$PY_VENV"
else
    venv="$(mktemp -d "${TMPDIR:-/tmp}/coax-gym-venv.XXXXXX")"
    trap 'rm -rf "$venv"' EXIT
fi
"${PYTHON:-python3}" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet "$root/clients/python[gym]" "pytest>=7"

cd "$root/clients/python"
"$venv/bin/python" -m pytest -ra -p no:cacheprovider tests/test_gym.py

echo "gym.sh: the example, with highway-env's preset"
"$venv/bin/python" examples/highway_probe.py --embedded --check --target-speed 22 25.6 29.4
echo "gym.sh: the example, with Coax's defaults"
"$venv/bin/python" examples/highway_probe.py --embedded --defaults --target-speed 29.4
echo "gym.sh: done after $(( $(date +%s) - started )) s"
