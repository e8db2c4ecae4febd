#!/usr/bin/env python3
"""The value-of-information tables of docs/study.md from six `coax-sim study` runs.

Reads DIR/{velocity,headway}-{matched,drawn,features}/study.json (written by the
commands in docs/study.md, "Decisions from the whole belief") and prints, per
scenario, one table of paired differences with their 95 % CIs pooled over the seeds
and, in brackets after each, at how many seeds the per-seed CI alone excludes 0.

    python3 clients/rust/coax-sim/scripts/value_of_information.py DIR
"""

import json
import sys
from pathlib import Path

BELIEFS = [
    ("matched", "`idm`, matched drivers"),
    ("drawn", "`idm`, T a b drawn (nuisance)"),
    ("features", "`features` (wrong family)"),
]

METRICS = {
    "velocity": [
        ("decision_correct", "decision right"),
        ("regret", "human speed lost vs oracle (m/s)"),
        ("regret_robot_cost", "robot speed lost vs oracle (m/s)"),
        ("collision", "collision"),
    ],
    "headway": [
        ("merged", "merged"),
        ("gap_opened_m", "gap opened (m)"),
        ("robot_effort_manoeuvre", "robot Σ\\|a\\|·dt decision → merge (m/s)"),
        ("control_robot", "robot Σ\\|a\\|·dt, whole run (m/s)"),
        ("control_human", "human Σ\\|a\\|·dt, whole run (m/s)"),
        ("time_to_merge_s", "decision → merge (s)"),
        ("merge_min_ttc_s", "min TTC, merge + 5 s (s)"),
        ("collision", "collision"),
    ],
}

ARMS = [
    "active/point",
    "active/belief",
    "passive/point",
    "passive/belief",
    "excite/point",
    "excite/belief",
    "oracle",
]

PAIRS = [
    ("active/belief-vs-active/point", "active: belief − point"),
    ("passive/belief-vs-passive/point", "passive: belief − point"),
    ("excite/belief-vs-excite/point", "excite: belief − point"),
    ("active/belief-vs-passive/belief", "belief rule: active − passive"),
    ("active/belief-vs-excite/belief", "belief rule: active − excite"),
]


def cell(stat):
    if stat is None or stat.get("mean") is None:
        return "–"
    lo, hi = stat["ci95"]
    return f"{stat['mean']:+.2f} [{lo:.2f}, {hi:.2f}]"


def excludes_zero(stat):
    if stat is None or stat.get("mean") is None:
        return False
    lo, hi = stat["ci95"]
    return lo > 0 or hi < 0


def arms_row(study, metric):
    """Each arm's pooled mean, for the per-policy table."""
    out = []
    for arm in ARMS:
        s = study["summary"].get(arm, {}).get(metric)
        out.append("–" if s is None or s.get("mean") is None else f"{s['mean']:.2f}")
    return out


def main(root):
    root = Path(root)
    for scenario in ["velocity", "headway"]:
        print(f"### {scenario}\n")
        header = ["belief", "metric"] + [label for _, label in PAIRS]
        print("| " + " | ".join(header) + " |")
        print("|" + "---|" * len(header))
        means = []
        for belief, belief_label in BELIEFS:
            path = root / f"{scenario}-{belief}" / "study.json"
            if not path.exists():
                print(f"| {belief_label} | (no {path}) |")
                continue
            study = json.loads(path.read_text())
            seeds = study["per_seed"]
            for metric, label in METRICS[scenario]:
                row = [belief_label, label]
                for pair, _ in PAIRS:
                    pooled = study["paired"].get(pair, {}).get(metric)
                    k = sum(
                        excludes_zero(s["paired"].get(pair, {}).get(metric))
                        for s in seeds.values()
                    )
                    row.append(f"{cell(pooled)} ({k}/{len(seeds)})")
                print("| " + " | ".join(row) + " |")
                means.append([belief_label, label] + arms_row(study, metric))
        print()
        print("| belief | metric | " + " | ".join(ARMS) + " |")
        print("|" + "---|" * (len(ARMS) + 2))
        for row in means:
            print("| " + " | ".join(row) + " |")
        print()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "study")
