#!/usr/bin/env python3
"""The ratios of `loadtests/measure.sh streams`: for each fleet (and server binary)
and round, the observation rate with one event stream per session over the rate
without, and the server CPU per observation each way, as a Markdown table.

    python3 loadtests/streams_ratios.py DIR   # DIR: the reports ($OUT of measure.sh)

The rate is the report's steady-window observations/s; the CPU per observation is
the server's CPU over that window divided by the observations acknowledged.
Standard library only.
"""

import glob
import json
import re
import statistics
import sys


def runs(folder):
    """label -> (obs/s, server µs/obs, errors + lost + doubled, stream failures)."""
    out = {}
    for path in glob.glob(f"{folder}/*.json"):
        with open(path) as f:
            report = json.load(f)
        with open(path[: -len(".json")] + ".md") as f:
            rate = int(re.search(r"\*\*(\d+) observations/s", f.read()).group(1))
        checks = report["checks"]
        acked = checks["observations_acked"]
        cpu_us = report["server"]["cpu_cores"] * report["steady_window_s"] * 1e6 / acked
        bad = report["errors"] + checks["lost_updates"] + checks["doubled_updates"]
        out[report["label"]] = (rate, cpu_us, bad, checks["stream_failures"])
    return out


def main(folder):
    r = runs(folder)
    pairs = {}
    for label in r:
        m = re.fullmatch(r"(.*)-without-(\d+)", label)
        if m and f"{m[1]}-with-{m[2]}" in r:
            pairs.setdefault(m[1], []).append(int(m[2]))
    print("| fleet | round | obs/s without / with | server µs/obs without / with | ratio | errors, lost, doubled; stream failures |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    summary = []
    for fleet in sorted(pairs):
        ratios, added = [], []
        for n in sorted(pairs[fleet]):
            a, b = r[f"{fleet}-without-{n}"], r[f"{fleet}-with-{n}"]
            ratios.append(b[0] / a[0])
            added.append(b[1] - a[1])
            print(f"| `{fleet}` | {n} | {a[0]} / {b[0]} | {a[1]:.1f} / {b[1]:.1f} | {b[0] / a[0]:.2f} | {a[2] + b[2]}; {b[3]} |")
        summary.append(
            f"- `{fleet}`: ratio {min(ratios):.2f}–{max(ratios):.2f} (median "
            f"{statistics.median(ratios):.2f}); a stream adds {statistics.median(added):.1f} µs "
            f"of server CPU per observation (median; {min(added):.1f}–{max(added):.1f})"
        )
    print()
    print("\n".join(summary))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "loadtests/results")
