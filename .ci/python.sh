#!/usr/bin/env bash
# The Python client's CI: a fresh venv, `pip install clients/python[test]`
# from PyPI (which must leave no build output in the tree), mypy, the coax release
# binary (built here if it is missing), then pytest against real Coax servers that
# the tests start on loopback ports.
#
# Environment:
#   COAX_BIN           the coax binary (default: target/release/coax, built if absent)
#   COAX_REQUIRE_PLAN  1 (default): a server without POST /v1/sessions/{id}/plan fails
#                      the tests and the SUMO run; 0 allows the hold-speed fallback
#   PYTHON             interpreter for the venv (default: python3)
#   PY_VENV            venv directory (default: a fresh temporary one, removed after)
# Exits non-zero on any failure, including pytest's exit 5 (no tests collected).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
started=$(date +%s)

if [[ -z "${COAX_BIN:-}" ]]; then
    if [[ ! -x target/release/coax ]]; then
        echo "python.sh: building the coax release binary"
        cargo build --release -j"${CARGO_JOBS:-2}" -p coax
    fi
    COAX_BIN="$root/target/release/coax"
fi
export COAX_BIN
export COAX_REQUIRE_PLAN="${COAX_REQUIRE_PLAN:-1}"

if [[ -n "${PY_VENV:-}" ]]; then
    venv="$PY_VENV"
else
    venv="$(mktemp -d "${TMPDIR:-/tmp}/coax-py-venv.XXXXXX")"
    trap 'rm -rf "$venv"' EXIT
fi
"${PYTHON:-python3}" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet "$root/clients/python[test]"

# Installing must leave the source tree as it was: no build/ or *.egg-info.
left="$(find "$root/clients/python" \( -name build -o -name '*.egg-info' \) -print)"
if [[ -n "$left" ]]; then
    echo "python.sh: pip install left build output in the tree:" >&2
    echo "$left" >&2
    exit 1
fi

# Types: the package's own hints, strict (pyproject.toml [tool.mypy]); and, from
# outside the tree, that the installed package is typed (py.typed), so that a
# user's mypy reads it instead of skipping it.
cd "$root/clients/python"
"$venv/bin/python" -m mypy --cache-dir "$venv/mypy-cache"
(cd "$venv" && "$venv/bin/python" -m mypy --strict --cache-dir "$venv/mypy-cache-use" \
    -c 'from coax_client import Client; c: Client = Client("http://127.0.0.1:8080", api_key="k")')
echo "python.sh: mypy clean; the installed package is typed"

set +e
"$venv/bin/python" -m pytest -ra tests
status=$?
set -e
echo "python.sh: pytest exited $status after $(( $(date +%s) - started )) s"
if [[ $status -eq 5 ]]; then
    echo "python.sh: pytest collected no tests: failing" >&2
    exit 1
fi
exit $status
