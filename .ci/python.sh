#!/usr/bin/env bash
# The Python client's CI: a fresh venv; the distribution built to an sdist and a
# wheel (`python -m build`, which must leave no build output in the tree); the
# sdist installed in a clean venv of its own and imported; the wheel installed with
# its `test` extra (from PyPI) in the first venv; mypy; the coax release binary
# (built here if it is missing), then pytest, on the installed wheel, against real
# Coax servers that the tests start on loopback ports.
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
"$venv/bin/python" -m pip install --quiet --upgrade pip build

# The sdist and the wheel (the wheel built from the sdist, so the sdist is whole).
dist="$venv/dist"
"$venv/bin/python" -m build --outdir "$dist" "$root/clients/python" >/dev/null
wheel="$(ls "$dist"/coax_client-*-py3-none-any.whl)"
sdist="$(ls "$dist"/coax_client-*.tar.gz)"
echo "python.sh: built $(basename "$sdist") and $(basename "$wheel")"

# Building must leave the source tree as it was: no build/, dist/ or *.egg-info.
left="$(find "$root/clients/python" \( -name build -o -name dist -o -name '*.egg-info' \) -print)"
if [[ -n "$left" ]]; then
    echo "python.sh: building left output in the tree:" >&2
    echo "$left" >&2
    exit 1
fi

# The sdist in a clean venv: it installs, imports, and names itself coax-client
# at the package's version.
"${PYTHON:-python3}" -m venv "$venv/sdist"
"$venv/sdist/bin/python" -m pip install --quiet "$sdist"
(cd "$venv" && "$venv/sdist/bin/python" -c '
import importlib.metadata as m, coax_client
assert m.version("coax-client") == coax_client.__version__, (m.version("coax-client"), coax_client.__version__)
print("python.sh: the sdist installs in a clean venv: coax-client", coax_client.__version__)')

# The wheel, with the test extra, is what the tests below run against.
"$venv/bin/python" -m pip install --quiet "$wheel[test]"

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
