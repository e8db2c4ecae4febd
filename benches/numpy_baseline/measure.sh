#!/usr/bin/env bash
# Coax's exhaustive probe plan against the numpy port (benches/numpy_baseline/README.md).
#   benches/numpy_baseline/measure.sh [BINARY] [measure.py options…]
# BINARY defaults to target/release/coax; e.g.
#   benches/numpy_baseline/measure.sh target/release/coax --horizon 4 --rounds 1
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
binary="${1:-target/release/coax}"
shift || true
python3 -c 'import numpy' 2>/dev/null || { echo "needs numpy: pip install numpy" >&2; exit 1; }
exec python3 "$here/measure.py" --binary "$binary" "$@"
