"""PNG of a scenario-1 run: the estimate against the SUMO driver's true desired speed,
speeds (with the robot speed band, when one is set) and lane, entropy, and, when the
session holds several model families, each family's posterior mass."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List


def _spans(records: List[Any], mode: str):
    """(start, end) times of the runs of consecutive records in ``mode``."""
    spans, start = [], None
    for i, r in enumerate(records):
        if r.mode == mode and start is None:
            start = r.t
        if r.mode != mode and start is not None:
            spans.append((start, r.t))
            start = None
    if start is not None:
        spans.append((start, records[-1].t))
    return spans


def plot_run(records: List[Any], summary: Dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = [r.t for r in records]
    families = list(summary.get("models") or [])
    several = len(families) > 1  # a panel of each family's posterior mass
    ratios = [3, 2, 1.2] + ([1.2] if several else [])
    fig, axes = plt.subplots(len(ratios), 1, figsize=(10, 9 + (2 if several else 0)), sharex=True,
                             gridspec_kw={"height_ratios": ratios})
    ax1, ax2, ax3 = axes[:3]
    for ax in axes:
        for lo, hi in _spans(records, "probe"):
            ax.axvspan(lo, hi, color="tab:orange", alpha=0.12, lw=0)
        for lo, hi in _spans(records, "influence"):
            ax.axvspan(lo, hi, color="tab:green", alpha=0.12, lw=0)

    truth = summary["truth_desired_velocity"]
    ax1.plot(t, [r.map for r in records], label="Coax MAP estimate", color="tab:blue", drawstyle="steps-post")
    ax1.plot(t, [r.mean for r in records], label="Coax mean estimate", color="tab:blue", ls="--", alpha=0.7)
    ax1.axhline(truth, color="black", lw=1.5, label=f"SUMO human's true desired speed ({truth:g} m/s)")
    cutoff = summary["config"]["cutoff"]
    ax1.axhline(cutoff, color="tab:red", lw=1, ls=":", label=f"influence cutoff ({cutoff:g} m/s)")
    ax1.set_ylabel("desired velocity (m/s)")
    fallback = "" if summary.get("plan_available") else "  [NO /plan: hold-speed fallback]"
    ax1.set_title(f"Scenario 1 in SUMO, {summary['approach']} robot{fallback}\n"
                  "orange: probing, green: influencing")
    ax1.legend(loc="lower right", fontsize=8)
    ax1.grid(alpha=0.3)

    ax2.plot(t, [r.human_v for r in records], label="human speed", color="tab:blue")
    ax2.plot(t, [r.robot_v for r in records], label="robot speed", color="tab:red")
    for lc in summary.get("human_lane_changes", []):
        ax2.axvline(lc["t"], color="tab:purple", ls="--", lw=1)
    band = summary.get("robot_speed_band")
    if band:
        ax2.axhline(band["min"], color="tab:red", lw=0.8, ls=":", label="robot speed band")
        if band.get("max") is not None:
            ax2.axhline(band["max"], color="tab:red", lw=0.8, ls=":")
    ax2.set_ylabel("speed (m/s)")
    ax2.legend(loc="lower left", fontsize=8)
    ax2.grid(alpha=0.3)
    lane_ax = ax2.twinx()
    lane_ax.plot(t, [r.human_lane for r in records], color="tab:purple", alpha=0.5, drawstyle="steps-post")
    lane_ax.set_ylabel("human lane", color="tab:purple")
    lane_ax.set_yticks([0, 1])
    lane_ax.set_ylim(-2.5, 1.3)  # keeps lane 0 clear of the speed lines

    ax3.plot(t, [r.entropy for r in records], color="tab:gray")
    ax3.set_ylabel("entropy (nats)")
    ax3.grid(alpha=0.3)

    if several:
        ax4 = axes[3]
        for m in families:
            ax4.plot(t, [r.models.get(m, float("nan")) for r in records], label=f"P({m})")
        ax4.set_ylim(-0.05, 1.05)
        ax4.set_ylabel("model posterior")
        ax4.legend(loc="center right", fontsize=8)
        ax4.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)")

    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
