#!/usr/bin/env bash
# Interleaved A/B of a criterion bench between two commits, for a noisy shared VM:
# the two binaries run alternately, ROUNDS times, so that both see the same drift.
#
#   benches/ab.sh BEFORE AFTER [BENCH] [ROUNDS] [-- criterion args]
#   benches/ab.sh 3cff779 bcfaa3f belief 2 -- --warm-up-time 1 --measurement-time 4
set -euo pipefail
before=$1 after=$2 bench=${3:-belief} rounds=${4:-2}
shift $(( $# < 4 ? $# : 4 )); [ "${1:-}" = "--" ] && shift
top=$(git rev-parse --show-toplevel)
work=$(mktemp -d)
trap 'git -C "$top" worktree remove --force "$work/tree" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
# Each commit's bench binary is kept in target/ab/, by full hash, for the next A/B.
cache="$top/target/ab"
mkdir -p "$cache"
for rev in "$before" "$after"; do
    kept="$cache/$(git -C "$top" rev-parse "$rev^{commit}")-$bench"
    if [ ! -x "$kept" ]; then
        git -C "$top" worktree add --detach "$work/tree" "$rev" >/dev/null
        # The shared target directory keeps the dependencies built once.
        exe=$(cd "$work/tree" && CARGO_TARGET_DIR="$top/target" cargo bench --bench "$bench" --no-run \
            --message-format json 2>/dev/null | grep '"kind":\["bench"\]' | grep -o '"executable":"[^"]*"' \
            | tail -n1 | cut -d'"' -f4)
        cp "$exe" "$kept"
        git -C "$top" worktree remove --force "$work/tree"
    fi
    cp "$kept" "$work/$rev"
done
# (total, steal) ticks of /proc/stat's first line: the share of the vCPUs' time the
# host gave to other guests while a binary ran, printed after it.
ticks() { awk '/^cpu /{t = 0; for (i = 2; i <= 9; i++) t += $i; print t, $9}' /proc/stat; }
for round in $(seq 1 "$rounds"); do
    for rev in "$before" "$after"; do
        echo "== round $round, $rev, $(date +%H:%M:%S)"
        read -r t0 s0 < <(ticks)
        # Criterion prints a benchmark's name, then (on the same line or the next)
        # `time: [low unit median unit high unit]`: print the name and the median.
        "$work/$rev" --bench "$@" 2>&1 | awk '/time:/ {
                split($0, part, "time:"); name = part[1]; gsub(/^ +| +$/, "", name)
                if (name == "") name = prev
                match(part[2], /\[[^]]*\]/); split(substr(part[2], RSTART + 1, RLENGTH - 2), t, " ")
                print name, t[3], t[4]; next
            } { prev = $0; gsub(/^ +| +$/, "", prev) }'
        read -r t1 s1 < <(ticks)
        echo "   host steal $(( 100 * (s1 - s0) / (t1 - t0 > 0 ? t1 - t0 : 1) )) %"
    done
done
