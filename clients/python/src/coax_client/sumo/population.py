"""``scenario1 --humans N``: a paired population study of scenario 1 in SUMO.

N SUMO humans with drawn parameters (of the command line's ``--car-follow-model``,
IDM by default) each meet the robot twice, once per policy:

- ``active``: the driver's schedule (5 s hold / 5 s probe plans, ``--approach active``);
- ``passive``: the robot holds its cruise speed, never probes (``--approach passive``).

Both decide by the driver's one rule (:mod:`.scenario1`): from ``decide_min_s``
(20 s) on, at the first step whose MAP desired velocity is ≥ the cutoff (23 m/s),
influence (block at 17 m/s) for the rest of the run; a run that never reaches it
does not influence, and its decision ("do not influence") is read at the run's last
step (the estimate the rule saw then). The decision is right iff it influenced exactly when the true v0 ≥ the cutoff.

**Draws** (scenario 1 of the Rust ``coax-sim study``), uniform, in this order, for
human i from its own generator ``random.Random(S_i)``, ``S_i`` the first 8 bytes of
SHA-256 of ``"coax-sumo-population:<seed>:<i>"``, so human i is the same whatever
N, the policies or ``--jobs``:

=============  ==============  ===========================================
draw           range           SUMO vType attribute (any ``carFollowModel``)
=============  ==============  ===========================================
v0             U(20, 32) m/s   ``maxSpeed`` (speedFactor 1, speedDev 0, lane limit 60 m/s)
T (time gap)   U(1, 2) s       ``tau``
a              U(0.6, 1.2)     ``accel``, m/s²
b              U(1.2, 2.0)     ``decel``, m/s²
=============  ==============  ===========================================

Everything else (minGap, delta, sigma, LC2013, the layout, the background and its
seeded jitter, the SUMO ``--seed``) is the command line's, the same for every run.
The generators are not the Rust study's ChaCha8 streams: same distributions, other
numbers.

**Outputs**: ``population.json`` (setup, draws, per-run results, ``summary``
per policy and metric as ``{mean, ci95, n}``, ``paired`` ``active − passive``) and
``population.md`` (the tables). Each run records, at the decision and at its end, the
credible interval of desired_velocity, whether it covers v0 and its width, the fit
test (flagged, p-value; ``fit_flagged_by``: at some step up to the decision) and the
evidence weight η; "covered or flagged" is the interval covering v0 at the decision
or the fit test having flagged the human by then. ``population.json`` and
``population.md`` are the same bytes for the same seed and flags,
except ``population.json``'s ``timing`` (wall clock, plan latencies).

**Parallel runs**: libsumo is one simulation per process, so ``jobs > 1`` runs
them in a pool of ``jobs`` spawned worker processes (each runs its share one after
the other, all against the same Coax server); ``jobs = 1`` runs them here, one
after the other.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import multiprocessing
import random
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from ..client import Client
from ..errors import CoaxError
from . import stats
from .scenario1 import Scenario1, Scenario1Config, ScenarioFailed, honesty_at, jsonable

log = logging.getLogger("coax_client.sumo")

POLICIES = ("active", "passive")

#: (name, kind, label) in the tables' order; kind "p": proportion (Wilson), "m": mean (t).
METRICS: List[Tuple[str, str, str]] = [
    ("decision_correct", "p", "decision right"),
    ("influenced", "p", "influenced"),
    ("decision_time_s", "m", "influence time (s), influenced runs"),
    ("abs_error_map_at_decision", "m", "|MAP − truth| at decision (m/s)"),
    ("abs_error_mean_at_decision", "m", "|mean − truth| at decision (m/s)"),
    ("entropy_at_decision", "m", "entropy at decision (nats)"),
    # model_<family>_at_decision rows go here when the session holds several families.
    # Honesty (docs/model.md §4.4–4.6): the credible interval of desired_velocity, the
    # fit test, the evidence weight η.
    ("covered_at_decision", "p", "interval covers v0 at decision"),
    ("width_at_decision", "m", "interval width at decision (m/s)"),
    ("fit_flagged_at_decision", "p", "fit flagged at decision"),
    ("fit_flagged_by_decision", "p", "fit flagged at some step up to the decision"),
    ("covered_or_flagged", "p", "covered at decision or flagged up to it"),
    ("fit_p_at_decision", "m", "fit p-value at decision"),
    ("evidence_weight_at_decision", "m", "evidence weight η at decision"),
    ("covered_end", "p", "interval covers v0 at the end"),
    ("width_end", "m", "interval width at the end (m/s)"),
    ("fit_flagged_ever", "p", "fit flagged at some step of the run"),
    ("merged", "p", "human changed lanes"),
    ("merge_time_s", "m", "lane change time (s), runs with one"),
    ("merged_before_decision", "p", "human changed lanes before the decision"),
    ("robot_speed_gathering_min", "m", "robot min speed until decision (m/s)"),
    ("robot_speed_gathering_max", "m", "robot max speed until decision (m/s)"),
    ("robot_speed_min", "m", "robot min speed, whole run (m/s)"),
    ("robot_speed_max", "m", "robot max speed, whole run (m/s)"),
    ("collision", "p", "collision"),
]


@dataclass(frozen=True)
class Human:
    """Human ``index``'s draw."""

    index: int
    v0: float        # desired speed, m/s (vType maxSpeed)
    time_gap: float  # T, s (vType tau)
    a_max: float     # a, m/s² (vType accel)
    b: float         # b, m/s² (vType decel)


def human_seed(seed: int, index: int) -> int:
    digest = hashlib.sha256(f"coax-sumo-population:{seed}:{index}".encode()).digest()
    return int.from_bytes(digest[:8], "big")


def draw(seed: int, index: int) -> Human:
    """Human ``index`` of the population seeded ``seed`` (module docs)."""
    rng = random.Random(human_seed(seed, index))
    v0 = rng.uniform(20.0, 32.0)
    time_gap = rng.uniform(1.0, 2.0)
    a_max = rng.uniform(0.6, 1.2)
    b = rng.uniform(1.2, 2.0)
    return Human(index, v0, time_gap, a_max, b)


def population(seed: int, humans: int) -> List[Human]:
    return [draw(seed, i) for i in range(humans)]


def run_config(base: Scenario1Config, human: Human, policy: str) -> Scenario1Config:
    """The one run's config: ``base`` with the human's draw and the policy."""
    if policy not in POLICIES:
        raise ValueError(f"unknown policy {policy!r}")
    return replace(base, approach=policy,
                   human=replace(base.human, max_speed=human.v0, tau=human.time_gap,
                                 accel=human.a_max, decel=human.b))


def plan_runs(base: Scenario1Config, humans: Sequence[Human]) -> List[Tuple[Human, str, Scenario1Config]]:
    """Every (human, policy, config), human-major: the same draw under each policy."""
    return [(h, p, run_config(base, h, p)) for h in humans for p in POLICIES]


def rule(c: Scenario1Config) -> str:
    return (f"from {c.decide_min_s:g} s on, influence (block at {c.block_speed:g} m/s) at the first step whose "
            f"MAP desired velocity is ≥ {c.cutoff:g} m/s; a run that never reaches it does not influence, its "
            f"decision read at the last step (t = {c.duration - c.dt:g} s); right iff influenced exactly when the true "
            f"v0 ≥ {c.cutoff:g} m/s")


# -- one run ----------------------------------------------------------------


def measure(run: Scenario1, summary: Dict[str, Any], human: Human, policy: str,
            failure: Optional[str]) -> Dict[str, Any]:
    """One run's result: its decision, the estimate then, the outcome."""
    c = run.config
    r = run.records
    decision_t = run.decision_t
    influenced = decision_t is not None
    # The mode is chosen at step n from the estimate after step n − 1's observation:
    # the decision's estimate is that one; without influence, the one the rule saw
    # at the last step (not the estimate after the last observation, never acted on).
    n = int(round(decision_t / c.dt)) if decision_t is not None else len(r) - 1
    at = r[n - 1] if 1 <= n <= len(r) else None
    truth = human.v0
    should = truth >= c.cutoff
    gathering = [x.robot_v for x in r if decision_t is None or x.t < decision_t - 1e-9]
    changes = summary["human_lane_changes"]
    decision = None
    if at is not None:
        decision = {
            "influence": influenced,
            "t": run.decision_t if influenced else r[n].t,
            "correct": influenced == should,
            "map": at.map,
            "mean": at.mean,
            "entropy": at.entropy,
            "models": dict(at.models),
            "map_model": at.map_model,
            **honesty_at(at, truth),
            "fit_flagged_by": any(x.fit_flagged for x in r[:n]),
        }
    return {
        "human": human.index,
        "policy": policy,
        "truth": truth,
        "decision": decision,
        "merged": bool(changes),
        "merge_time_s": changes[0]["t"] if changes else None,
        # Unblocked: the first lane change came before the decision (a fast human
        # may overtake the 20 m/s robot at once).
        "merged_before_decision": bool(changes) and decision is not None and changes[0]["t"] <= decision["t"],
        "collisions": summary["collisions"],
        "robot_speed_min": summary["robot_speed_min"],
        "robot_speed_max": summary["robot_speed_max"],
        "robot_speed_gathering_min": min(gathering) if gathering else None,
        "robot_speed_gathering_max": max(gathering) if gathering else None,
        "final_map": summary["final_map"],
        "final_entropy": summary["final_entropy"],
        "final_models": summary["final_models"],
        "end": honesty_at(r[-1], truth) if r else None,
        "fit_flagged_ever": any(x.fit_flagged for x in r),
        "steps": summary["steps"],
        "plan_available": summary["plan_available"],
        "plan_calls": summary["plan_calls"],
        "plan_infeasible": summary["plan_infeasible"],
        "plan_fallback_steps": summary["plan_fallback_steps"],
        "failure": failure,
    }


def run_one(url: str, human: Human, policy: str, config: Scenario1Config,
            api_key: Optional[str] = None) -> Tuple[Dict[str, Any], Dict[str, Any]]:
    """Runs one (human, policy); returns ``(result, timing)``. A server or scenario
    error is recorded in ``result["failure"]``, with what was measured until then."""
    started = time.monotonic()
    with Client(url, api_key=api_key) as client:
        run = Scenario1(client, config)
        failure = None
        try:
            summary = run.run()
        except (CoaxError, ScenarioFailed) as e:
            failure = f"{type(e).__name__}: {e}"
            summary = run.summary()
    result = measure(run, summary, human, policy, failure)
    timing = {"human": human.index, "policy": policy, "wall_s": time.monotonic() - started,
              "sim_wall_s": summary.get("wall_s"), "plan_latency_ms_mean": summary["plan_latency_ms_mean"]}
    return result, timing


def _task(args: Tuple[str, Human, str, Scenario1Config, Optional[str]]) -> Tuple[Dict[str, Any], Dict[str, Any]]:
    return run_one(*args)


def run_all(url: str, base: Scenario1Config, humans: Sequence[Human], jobs: int = 1,
            api_key: Optional[str] = None) -> Tuple[List[Dict[str, Any]], List[Dict[str, Any]]]:
    """Every run's (results, timings), in plan order (human-major, active first)."""
    tasks = [(url, h, p, c, api_key) for h, p, c in plan_runs(base, humans)]
    done: List[Tuple[Dict[str, Any], Dict[str, Any]]] = []
    if jobs <= 1:
        for k, t in enumerate(tasks, 1):
            done.append(_task(t))
            _progress(k, len(tasks), done[-1])
    else:
        ctx = multiprocessing.get_context("spawn")  # a fresh libsumo per worker
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            for k, out in enumerate(pool.map(_task, tasks), 1):
                done.append(out)
                _progress(k, len(tasks), out)
    return [r for r, _ in done], [t for _, t in done]


def _progress(k: int, total: int, out: Tuple[Dict[str, Any], Dict[str, Any]]) -> None:
    r, t = out
    d = r["decision"] or {}
    log.info("run %d/%d: human %d %s, v0 %.2f: %s at MAP %.2f (%s), lane change %s, %.1f s%s",
             k, total, r["human"], r["policy"], r["truth"],
             "influence" if d.get("influence") else "no influence", d.get("map", math.nan),
             "right" if d.get("correct") else "wrong",
             "yes" if r["merged"] else "no", t["wall_s"], f", FAILED: {r['failure']}" if r["failure"] else "")


# -- the summary ------------------------------------------------------------


def metrics(r: Dict[str, Any], models: Sequence[str]) -> List[Tuple[str, str, float]]:
    """A run's (name, kind, value) in METRICS' order; NaN where the run has none."""
    nan = math.nan
    d = r["decision"]

    def num(x: Any) -> float:
        return nan if x is None else float(x)

    # Honesty keys are absent from runs recorded before them: NaN, skipped.
    at = d or {}
    end = r.get("end") or {}
    cov = at.get("covered")
    by = at.get("fit_flagged_by")
    values = {
        "covered_at_decision": num(cov),
        "width_at_decision": num(at.get("width")),
        "fit_flagged_at_decision": num(at.get("fit_flagged")),
        "fit_flagged_by_decision": num(by),
        "covered_or_flagged": nan if cov is None or by is None else float(cov or by),
        "fit_p_at_decision": num(at.get("fit_p_value")),
        "evidence_weight_at_decision": num(at.get("evidence_weight")),
        "covered_end": num(end.get("covered")),
        "width_end": num(end.get("width")),
        "fit_flagged_ever": num(r.get("fit_flagged_ever")),
        "decision_correct": nan if d is None else float(d["correct"]),
        "influenced": nan if d is None else float(d["influence"]),
        "decision_time_s": d["t"] if d is not None and d["influence"] else nan,
        "abs_error_map_at_decision": nan if d is None else abs(d["map"] - r["truth"]),
        "abs_error_mean_at_decision": nan if d is None else abs(d["mean"] - r["truth"]),
        "entropy_at_decision": nan if d is None else float(d["entropy"]),
        "merged": float(r["merged"]),
        "merge_time_s": num(r["merge_time_s"]),
        "merged_before_decision": float(r["merged_before_decision"]),
        "robot_speed_gathering_min": num(r["robot_speed_gathering_min"]),
        "robot_speed_gathering_max": num(r["robot_speed_gathering_max"]),
        "robot_speed_min": num(r["robot_speed_min"]),
        "robot_speed_max": num(r["robot_speed_max"]),
        "collision": float(bool(r["collisions"])),
    }
    out = []
    for name, kind, _ in metric_rows(models):
        if name.startswith("model_"):
            family = name[len("model_"):-len("_at_decision")]
            value = nan if d is None else float(d["models"].get(family, nan))
        else:
            value = values[name]
        out.append((name, kind, value))
    return out


def metric_rows(models: Sequence[str]) -> List[Tuple[str, str, str]]:
    """METRICS with a posterior row per family when the session holds several."""
    rows = list(METRICS)
    if len(models) > 1:
        at = [n for n, _, _ in rows].index("entropy_at_decision") + 1
        rows[at:at] = [(f"model_{m}_at_decision", "m", f"P({m}) at decision") for m in models]
    return rows


def summarise(runs: Sequence[Dict[str, Any]], humans: int, models: Sequence[str]
              ) -> Tuple[Dict[str, Dict[str, stats.Interval]], Dict[str, Dict[str, stats.Interval]]]:
    """``(summary, paired)``: per policy and metric the interval; per metric the
    paired ``active − passive`` interval over the humans both ran."""
    tables: Dict[str, Dict[str, Tuple[str, List[float]]]] = {}
    for r in runs:
        t = tables.setdefault(r["policy"], {})
        for name, kind, value in metrics(r, models):
            t.setdefault(name, (kind, [math.nan] * humans))[1][r["human"]] = value
    summary = {
        p: {name: (stats.proportion(v) if kind == "p" else stats.mean_ci(v)) for name, (kind, v) in t.items()}
        for p, t in tables.items()
    }
    paired: Dict[str, Dict[str, stats.Interval]] = {}
    if "active" in tables:
        for p, t in tables.items():
            if p == "active":
                continue
            paired[f"active-vs-{p}"] = {name: stats.paired(a, t[name][1])
                                        for name, (_, a) in tables["active"].items() if name in t}
    return summary, paired


# -- the outputs ------------------------------------------------------------


def cell(i: stats.Interval, humans: int, digits: int = 2) -> str:
    """``mean [lo, hi]``, with ``(n k)`` when fewer than all humans have the value."""
    if i.mean is None:
        return "–"
    def num(x: float) -> str:
        text = f"{x:.{digits}f}"
        return text[1:] if text.startswith("-") and float(text) == 0 else text  # no "-0.00"

    s = num(i.mean)
    if i.ci95 is not None:
        s += f" [{num(i.ci95[0])}, {num(i.ci95[1])}]"
    if i.n != humans:
        s += f" (n {i.n})"
    return s


def _interval_cell(d: Dict[str, Any]) -> str:
    """``[lo, hi] ✓`` (covers v0) or ``✗``; ``–`` without an interval."""
    i = d.get("interval")
    if not i:
        return "–"
    return f"[{i[0]:.2f}, {i[1]:.2f}] " + ("✓" if d.get("covered") else "✗")


def _esc(text: str) -> str:
    return text.replace("|", "\\|")


def markdown(study: Dict[str, Any], summary, paired) -> str:
    n = study["humans"]
    models = study["models"]
    g = study["grid"]
    lines = [
        "# SUMO scenario 1: population study", "",
        f"`{study['command']}`", "",
        f"{n} SUMO {study.get('car_follow_model', 'IDM')} humans (carFollowModel; seed {study['seed']}; "
        f"v0 ~ U(20, 32) m/s → maxSpeed, T ~ U(1, 2) s → tau, "
        f"a ~ U(0.6, 1.2) m/s² → accel, b ~ U(1.2, 2.0) m/s² → decel), each run under both policies "
        f"({', '.join(study['policies'])}); {study['duration_s']:g} s per run; models {','.join(models)}, "
        f"desired-velocity grid {g['min']:g}…{g['max']:g} m/s in {g['count']}; belief.evidence "
        f"{study.get('evidence') or 'the server default'}.", "",
        f"Decision rule: {study['rule']}.", "",
        "Means with 95 % CIs (Student t for means, Wilson for proportions); \"(n k)\" where fewer than all "
        "humans have the value.", "",
        "## Per policy", "",
        "| metric | " + " | ".join(study["policies"]) + " |",
        "|---|" + "---|" * len(study["policies"]),
    ]
    rows = metric_rows(models)
    for name, _, label in rows:
        cells = [cell(summary[p][name], n) if p in summary and name in summary[p] else "–" for p in study["policies"]]
        lines.append(f"| {_esc(label)} | " + " | ".join(cells) + " |")
    if paired:
        keys = list(paired)
        lines += ["", "## Paired differences active − passive (same human, same draw)", "",
                  "| metric | " + " | ".join(k.replace("active-vs-", "active − ") for k in keys) + " |",
                  "|---|" + "---|" * len(keys)]
        for name, _, label in rows:
            cells = [cell(paired[k][name], n) if name in paired[k] else "–" for k in keys]
            lines.append(f"| {_esc(label)} | " + " | ".join(cells) + " |")
    lines += ["", "## Per human", "",
              "| human | v0 | T | a | b | " + " | ".join(
                  f"{p}: decision, MAP, interval at decision, fit, lane change (s)"
                  for p in study["policies"]) + " |",
              "|---|---|---|---|---|" + "---|" * len(study["policies"])]
    by = {(r["human"], r["policy"]): r for r in study["runs"]}
    for h in study["population"]:
        cells = []
        for p in study["policies"]:
            r = by.get((h["index"], p))
            d = r["decision"] if r else None
            if r is None or not d:
                cells.append("–")
                continue
            what = ("influence" if d["influence"] else "none") + (" ✓" if d["correct"] else " ✗")
            lc = "–" if r["merge_time_s"] is None else f"{r['merge_time_s']:.1f}"
            cells.append(f"{what}, {d['map']:.2f}, {_interval_cell(d)}, "
                         f"{'flagged' if d.get('fit_flagged_by') else 'ok'}, {lc}")
        lines.append(f"| {h['index']} | {h['v0']:.2f} | {h['time_gap']:.2f} | {h['a_max']:.2f} | {h['b']:.2f} | "
                     + " | ".join(cells) + " |")
    failed = sum(1 for r in study["runs"] if r["failure"])
    collided = sum(1 for r in study["runs"] if r["collisions"])
    lines += ["", f"{len(study['runs'])} runs, {collided} with a collision, {failed} failed.", ""]
    return "\n".join(lines)


def study(base: Scenario1Config, seed: int, humans: int, url: str, jobs: int, out: Path,
          command: str, api_key: Optional[str] = None) -> Dict[str, Any]:
    """Draws, runs, summarises and writes ``population.json`` and ``population.md``
    into ``out``; returns the study document."""
    people = population(seed, humans)
    started = time.monotonic()
    runs, timings = run_all(url, base, people, jobs, api_key)
    models = base.model_names()
    summary, paired = summarise(runs, humans, models)
    config = asdict(replace(base, approach="(both)"))
    config["human"] = {k: v for k, v in config["human"].items() if k not in ("max_speed", "tau", "accel", "decel")}
    doc = {
        "scenario": "scenario1",
        "command": command,
        "seed": seed,
        "humans": humans,
        "policies": list(POLICIES),
        "models": models,
        "car_follow_model": base.human.car_follow_model,
        "evidence": base.evidence,
        "duration_s": base.duration,
        "cutoff": base.cutoff,
        "grid": {"min": base.grid_min, "max": base.grid_max, "count": base.grid_count},
        "rule": rule(base),
        "mapping": {"car_follow_model": "vType carFollowModel", "v0": "vType maxSpeed (speedFactor 1, speedDev 0, lane limit 60 m/s)",
                    "time_gap": "vType tau", "a_max": "vType accel", "b": "vType decel"},
        "population": [asdict(h) for h in people],
        "runs": runs,
        "summary": summary,
        "paired": paired,
        "config": config,
        "timing": {"jobs": jobs, "wall_s": time.monotonic() - started, "runs": timings},
    }
    doc = jsonable(doc)
    out.mkdir(parents=True, exist_ok=True)
    (out / "population.json").write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    (out / "population.md").write_text(markdown(doc, summary, paired))
    return doc
