#!/usr/bin/env bash
# docs/benchmarks.md, "Scaling: the cost model", regenerated: runs benches/scaling.rs
# (release build, short criterion measurements) and rewrites the section's generated
# part and docs/cost-model.svg from criterion's medians (benches/cost_model.py).
# About 5–10 minutes on 2 vCPUs once the release build is warm.
#
#   benches/cost_model.sh [criterion args, e.g. a filter for a trial run]
set -euo pipefail
cd "$(dirname "$0")/.."
target=${CARGO_TARGET_DIR:-target}
out="$target/cost-model"
rm -rf "$out" "$target"/criterion/{scaling_dp,scaling_exhaustive,belief_scaling,exp_throughput}
mkdir -p "$out"

commit=$(git rev-parse --short HEAD)
if [ -n "$(git status --porcelain --untracked-files=no)" ]; then commit="$commit + uncommitted changes"; fi
# (total, steal) ticks of /proc/stat's first line, as in benches/ab.sh.
ticks() { awk '/^cpu /{t = 0; for (i = 2; i <= 9; i++) t += $i; print t, $9}' /proc/stat; }

CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-1} cargo bench --bench scaling --no-run
load_before=$(cut -d' ' -f1 /proc/loadavg)
started=$(date -u '+%d %b %Y %H:%M')
read -r t0 s0 < <(ticks)
COAX_COST_MODEL_COUNTERS="$out/counters.jsonl" CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-1} \
    cargo bench --bench scaling -- --warm-up-time 1 --measurement-time 2 "$@"
read -r t1 s1 < <(ticks)
finished=$(date -u '+%H:%M')
load_after=$(cut -d' ' -f1 /proc/loadavg)

python3 benches/cost_model.py --criterion "$target/criterion" --counters "$out/counters.jsonl" \
    --doc docs/benchmarks.md --svg docs/cost-model.svg --svg-link cost-model.svg \
    --commit "$commit" --started "$started" --finished "$finished" \
    --load-before "$load_before" --load-after "$load_after" \
    --steal "$(( 100 * (s1 - s0) / (t1 - t0 > 0 ? t1 - t0 : 1) ))"
echo "cost_model.sh: docs/benchmarks.md and docs/cost-model.svg rewritten"
