"""Writes tests/data/influence.json: worked examples of influence over the belief.

The `belief` and `robust` estimates of docs/model.md §5.5 computed from its text, not
from src/planner: every hypothesis rolled out on its own under every plan of (U^R)^K
(the human answering by its own Q, no belief updated), the tracking reward R_φ and
safety cost safety_φ of each rollout (§5.2, §5.5), the followed set F (mass left out
≤ 10⁻³, at most 64, weights renormalised), the credible set C at the session's level
(§4.4's L), the feasibility rule (§5.3: every φ with b > 10⁻³) and the speed band
(§5.4). The traffic dynamics and the utilities are the independent numpy port of
benches/numpy_baseline/exhaustive.py. Deterministic.

    python3 tests/data/make_influence.py [out.json]   # default: tests/data/influence.json
"""

from __future__ import annotations

import itertools
import json
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "benches" / "numpy_baseline"))

import exhaustive as ex  # noqa: E402

# docs/model.md §5.3 and §5.5.
FEASIBILITY_THRESHOLD = 1e-3
TAIL_MASS = 1e-3
MAX_FOLLOWED = 64
CREDIBLE_TOLERANCE = 1e-12
DEFAULT_LEVEL = 0.9


def ranked(prior: np.ndarray) -> list[int]:
    """Hypotheses with b > 0, most likely first, ties to Φ's order."""
    return sorted(np.flatnonzero(prior > 0.0), key=lambda j: (-prior[j], j))


def followed_set(prior: np.ndarray) -> tuple[list[int], np.ndarray]:
    """F and its renormalised weights w over F."""
    order, total = ranked(prior), prior.sum()
    chosen: list[int] = []
    for j in order[:MAX_FOLLOWED]:
        chosen.append(int(j))
        if total - prior[chosen].sum() <= TAIL_MASS:
            break
    return chosen, prior[chosen] / prior[chosen].sum()


def credible_set(prior: np.ndarray, level: float) -> list[int]:
    """C: the shortest most-likely-first prefix whose mass reaches the level."""
    order, total = ranked(prior), prior.sum()
    mass = 0.0
    for k, j in enumerate(order):
        mass += prior[j]
        if mass >= level * total - CREDIBLE_TOLERANCE:
            return [int(i) for i in order[: k + 1]]
    return [int(i) for i in order]


def step_reward(objective: dict, road: ex.Road, x, v, u_r):
    """§5.5 r(s_n) of each rollout (rows of x, v); u_r the action that led to s_n."""
    leader, has = ex.leaders(road, x)
    gap = ex.gaps(road, x, leader)
    r_, h_ = road.robot, road.human
    value = {
        "robot_speed": (v[:, r_], np.ones(len(x), dtype=bool)),
        "human_speed": (v[:, h_], np.ones(len(x), dtype=bool)),
        "robot_x": (x[:, r_], np.ones(len(x), dtype=bool)),
        "robot_accel": (u_r, np.ones(len(x), dtype=bool)),
        "human_gap": (gap[:, h_], has[:, h_]),
        "robot_gap": (gap[:, r_], has[:, r_]),
    }
    r = np.zeros(len(x))
    for feature, term in objective.items():
        f, present = value[feature]
        d = f - term["target"]
        r -= np.where(present, term["weight"] * d * d, 0.0)
    return r


def rollouts(inst: ex.Instance, objective: dict, sequences: np.ndarray):
    """Every hypothesis under every sequence: R_φ, safety_φ and feasibility of its own
    rollout, arrays [plan, φ], and whether each plan stays in the speed band."""
    road, dt, bg = inst.road, inst.dt, inst.background
    n_plans, n = len(sequences), len(inst.hypotheses)
    plan_of = np.repeat(np.arange(n_plans), n)
    hyp = np.tile(np.arange(n), n_plans)
    rows = np.arange(n_plans * n)
    x = np.repeat(inst.x, len(rows), axis=0)
    v = np.repeat(inst.v, len(rows), axis=0)
    reward = np.zeros(len(rows))
    safety = np.zeros(len(rows))
    overlap = np.zeros(len(rows), dtype=bool)
    in_band = np.ones(n_plans, dtype=bool)
    r_, h_ = road.robot, road.human
    for step in range(inst.horizon * inst.hold):
        u_r = inst.robot_actions[sequences[plan_of, step // inst.hold]]
        _, v_r = ex.ballistic(x[:, r_], v[:, r_], u_r, dt)
        in_band[plan_of[~ex.band_allows(inst.band, v[:, r_], v_r)]] = False
        leader, has = ex.leaders(road, x)
        gap = ex.gaps(road, x, leader)
        accel = ex.background_accelerations(road, bg, v, gap, leader, has)
        accel[:, r_] = u_r
        ctx = ex.human_context(road, x, v, leader, has, gap, accel, dt)
        q = np.argmax(ex.utilities(inst, ctx)[rows, hyp], axis=1)
        accel[:, h_] = inst.human_actions[q]
        x, v = ex.ballistic(x, v, accel, dt)
        leader, has = ex.leaders(road, x)
        gap = ex.gaps(road, x, leader)
        watched = ex.watched_pairs(road, leader, has)
        safety += ex.safety_costs(road, bg, v, gap, watched) * dt
        overlap |= (watched & (gap < 0.0)).any(axis=1)
        reward += step_reward(objective, road, x, v, u_r)
    shape = (n_plans, n)
    return reward.reshape(shape), safety.reshape(shape), overlap.reshape(shape), in_band


def label(inst: ex.Instance, seq) -> str:
    return ",".join(repr(float(inst.robot_actions[k])) for k in seq)


def worked(obj: dict) -> dict:
    inst = ex.instance(obj)
    level = float(obj["config"].get("belief", {}).get("level", DEFAULT_LEVEL))
    lam = inst.safety_weight
    sequences = np.array(list(itertools.product(range(len(inst.robot_actions)), repeat=inst.horizon)))
    reward, safety, overlap, in_band = rollouts(inst, obj["objective"], sequences)
    f, w = followed_set(inst.prior)
    c = credible_set(inst.prior, level)
    guards = np.flatnonzero(inst.prior > FEASIBILITY_THRESHOLD)
    plans, best = {}, {}
    for p, seq in enumerate(sequences):
        feasible = bool(in_band[p] and not overlap[p, guards].any())
        if not feasible:
            plans[label(inst, seq)] = None
            continue
        tracking = float(w @ reward[p, f])
        expected = float(w @ safety[p, f])
        worst = float(safety[p, c].max())
        terms = {
            "belief": {"value": float(w @ (reward[p, f] - lam * safety[p, f])), "safety_cost": expected},
            "robust": {"value": tracking - lam * worst, "safety_cost": worst},
        }
        plans[label(inst, seq)] = terms
        for mode, t in terms.items():
            if mode not in best or t["value"] > best[mode]["value"]:
                best[mode] = {"actions": [float(inst.robot_actions[k]) for k in seq], **t}
    out = {k: obj[k] for k in ("about", "config", "belief", "state", "horizon", "hold", "safety_weight", "objective")}
    out.update(followed=f, weights=[float(x) for x in w], credible=c, plans=plans, best=best)
    return out


def car(vid: str, role: str, lane: int, x: float, v: float) -> dict:
    return {"id": vid, "role": role, "lane": lane, "x": x, "v": v, "length": 5.0}


def instances() -> list[dict]:
    rng = np.random.default_rng(27)
    human = {"actions": {"min": -4.0, "max": 2.0, "count": 13}, "weights": {"following": 20.0}}
    close = {"vehicles": [car("av", "robot", 0, 114.0, 18.0), car("h", "human", 0, 100.0, 22.0),
                          car("b1", "background", 1, 96.0, 23.0)]}
    objective = {"human_speed": {"target": 20.0, "weight": 1.0}, "robot_accel": {"target": 0.0, "weight": 0.5}}
    # A: six hypotheses, a tail below the tolerance, the default level.
    a_belief = [0.42, 0.25, 0.18, 0.1496, 0.0002, 0.0002]
    # B: two families, the level 0.8 (C smaller than F).
    b_weights = rng.random(8) ** 2 + 0.01
    # C: 70 hypotheses, spread: F capped at 64, the rest followed for feasibility.
    c_weights = rng.random(70) + 0.2
    return [
        {"about": "features, 3 × 2 grid; the two least likely (2·10⁻⁴ each) are left out of F",
         "config": {"dt": 0.1, "parameters": [
             {"name": "desired_velocity", "min": 14, "max": 30, "count": 3},
             {"name": "time_gap", "min": 0.8, "max": 2.0, "count": 2}],
             "human": human, "robot": {"actions": {"min": -3.0, "max": 2.0, "count": 4}}},
         "belief": a_belief, "state": close, "horizon": 2, "hold": 5, "safety_weight": 0.2,
         "objective": objective},
        {"about": "features and idm, 4 desired velocities each; belief.level 0.8",
         "config": {"dt": 0.1, "parameters": [{"name": "desired_velocity", "min": 12, "max": 30, "count": 4}],
                    "human": dict(human, model=["features", "idm"]),
                    "robot": {"actions": {"min": -3.0, "max": 2.0, "count": 3}},
                    "belief": {"level": 0.8}},
         "belief": [float(x) for x in b_weights / b_weights.sum()], "state": close, "horizon": 2, "hold": 6,
         "safety_weight": 1.0, "objective": {"human_gap": {"target": 35.0, "weight": 0.1},
                                             "robot_speed": {"target": 19.0, "weight": 1.0}}},
        {"about": "idm, 10 × 7 grid, a spread belief: F holds 64, six more guard feasibility",
         "config": {"dt": 0.1, "parameters": [
             {"name": "desired_velocity", "min": 14, "max": 32, "count": 10},
             {"name": "time_gap", "min": 0.6, "max": 2.4, "count": 7}],
             "human": dict(human, model="idm"), "robot": {"actions": {"min": -3.0, "max": 2.0, "count": 3}}},
         "belief": [float(x) for x in c_weights / c_weights.sum()], "state": close, "horizon": 2, "hold": 4,
         "safety_weight": 0.5, "objective": objective},
    ]


def main(argv: list[str]) -> int:
    out = pathlib.Path(argv[1]) if len(argv) > 1 else HERE / "influence.json"
    doc = {
        "about": "docs/model.md §5.5: the value and safety cost of every plan under the `belief` "
                 "and `robust` estimates (null: infeasible), written by tests/data/make_influence.py",
        "instances": [worked(obj) for obj in instances()],
    }
    out.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
