"""Writes tests/data/honest.json: worked examples of the honest-belief mathematics.

Computed from the text of docs/model.md alone (§1.2 log grids and cells, §3.3
per-hypothesis β, §4.4 credible intervals, sd and PIT, §4.5 the predictive PIT with 64
systematic strata and the fit test, §4.6 tempered evidence), not from src/model. The
traffic dynamics and the two utility families are the independent numpy port of
benches/numpy_baseline/exhaustive.py. Deterministic: the same numpy gives the same file.

    python3 tests/data/make_honest.py [out.json]     # default: tests/data/honest.json
"""

from __future__ import annotations

import itertools
import json
import math
import pathlib
import sys
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtri
from scipy.stats import chi2, norm

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "benches" / "numpy_baseline"))

import exhaustive as ex  # noqa: E402

# docs/model.md defaults (§3.3, §3.4, §4.4-§4.6).
DT = 0.1
ACTIONS = {"min": -4.0, "max": 2.0, "count": 25}
LEVEL = 0.9
FIT_WINDOW = 50
MIN_FIT_OBSERVATIONS = 10
STRATA = 64
PIT_CLAMP = 1e-6
TOLERANCE = 1e-12
N0, BATCH = 10.0, 20


# --- §1.2 grids and cells ---------------------------------------------------------------


def grid_values(grid: dict) -> np.ndarray:
    lo, hi, n = float(grid["min"]), float(grid["max"]), int(grid["count"])
    if n == 1:
        return np.array([lo])
    i = np.arange(n, dtype=float)
    if grid.get("scale", "linear") == "log":
        return lo * (hi / lo) ** (i / (n - 1))
    return lo + i * (hi - lo) / (n - 1)


def cells(grid: dict, cut_at_zero: bool) -> tuple[np.ndarray, np.ndarray]:
    """Each value's cell [lo_i, hi_i]: midpoints (geometric on a log grid), the end cells
    half a step past the ends; a parameter's lowest cell cut at 0; count 1: the value."""
    v = grid_values(grid)
    if len(v) == 1:
        return v.copy(), v.copy()
    if grid.get("scale", "linear") == "log":
        mid = np.sqrt(v[:-1] * v[1:])
        first, last = v[0] * math.sqrt(v[0] / v[1]), v[-1] * math.sqrt(v[-1] / v[-2])
    else:
        mid = 0.5 * (v[:-1] + v[1:])
        first, last = v[0] - 0.5 * (v[1] - v[0]), v[-1] + 0.5 * (v[-1] - v[-2])
    lo = np.concatenate([[first], mid])
    hi = np.concatenate([mid, [last]])
    if cut_at_zero:
        lo[0] = max(lo[0], 0.0)
    return lo, hi


def cell_fraction(x: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """clamp((x − lo)/(hi − lo), 0, 1) per cell; a zero-width cell is a step at its value."""
    width = hi - lo
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.clip((x - lo) / width, 0.0, 1.0)
    return np.where(width > 0.0, f, (x >= lo).astype(float))


# --- §4.4 credible intervals, sd, PIT of a true value -------------------------------------


def interval(grid: dict, marginal, level: float) -> dict:
    m = np.asarray(marginal, dtype=float)
    v = grid_values(grid)
    lo, hi = cells(grid, cut_at_zero=True)
    F = np.cumsum(m)
    i_lo = int(np.flatnonzero(F >= (1.0 - level) / 2.0 - TOLERANCE)[0])
    i_hi = int(np.flatnonzero(F >= (1.0 + level) / 2.0 - TOLERANCE)[0])
    mean = float(np.sum(m * v))
    sd = math.sqrt(float(np.sum(m * (v - mean) ** 2)))
    return {"lower": float(lo[i_lo]), "upper": float(hi[i_hi]), "sd": sd}


def pit_of_true_value(grid: dict, marginal, x: float) -> float:
    lo, hi = cells(grid, cut_at_zero=True)
    return float(np.sum(np.asarray(marginal) * cell_fraction(x, lo, hi)))


# --- §4.5 the fit test, §4.6 tempered evidence ------------------------------------------


def fit_p_value(z) -> float:
    z = np.asarray(z, dtype=float)
    n = len(z)
    p_spread = float(chi2.sf(float(np.sum(z * z)), n))
    p_bias = float(2.0 * norm.sf(abs(float(np.sum(z))) / math.sqrt(n)))
    return min(1.0, 2.0 * min(p_spread, p_bias))


def evidence(z) -> dict:
    """τ̂ by overlapping batch means of every residual so far, with the prior of N0 unit
    residuals, then η = min(1, 1/τ̂) and the AR(1) correlation of the same τ̂ (§4.6)."""
    z = np.asarray(z, dtype=float)
    ends = range(BATCH - 1, len(z))
    between = sum(float(np.sum(z[t - BATCH + 1 : t + 1])) ** 2 / BATCH for t in ends)
    within = sum(float(np.sum(z[t - BATCH + 1 : t + 1] ** 2)) / BATCH for t in ends)
    tau = (between + N0) / (within + N0)
    t1 = max(tau, 1.0)
    return {"correlation": (t1 - 1.0) / (t1 + 1.0), "weight": min(1.0, 1.0 / tau)}


# --- sessions: Φ with per-hypothesis β, likelihoods, the predictive ----------------------


@dataclass
class Session:
    config: dict
    parameters: list
    models: list
    fields: dict  # human field -> per-hypothesis array (exhaustive.py's HUMAN_FIELDS)
    beta: np.ndarray
    index: list  # per parameter: per-hypothesis grid index
    actions: np.ndarray
    action_lo: np.ndarray
    action_hi: np.ndarray
    weights: dict
    background: dict
    tempered: bool
    belief: np.ndarray
    z: list


def session(config: dict) -> Session:
    human = config.get("human", {})
    models = human.get("model", "features")
    models = [models] if isinstance(models, str) else list(models)
    params = config["parameters"]
    points = list(itertools.product(*[range(int(p["count"])) for p in params]))
    n = len(models) * len(points)
    fields = {k: np.full(n, float(human.get(k, d))) for k, d in ex.HUMAN_FIELDS.items()}
    beta = np.full(n, float(human.get("rationality", 1.0)))
    index = []
    for a, p in enumerate(params):
        idx = np.tile(np.array([pt[a] for pt in points]), len(models))
        index.append(idx)
        values = grid_values(p)[idx]
        if p["name"] == "rationality":
            beta = values
        else:
            fields[p["name"]] = values
    actions = human.get("actions", ACTIONS)
    a_lo, a_hi = cells(actions, cut_at_zero=False)
    belief_cfg = config.get("belief", {})
    return Session(
        config=config,
        parameters=params,
        models=models,
        fields=fields,
        beta=beta,
        index=index,
        actions=grid_values(actions),
        action_lo=a_lo,
        action_hi=a_hi,
        weights={k: float(w) for k, w in dict(ex.WEIGHT_DEFAULTS, **human.get("weights", {})).items()},
        background={k: float(w) for k, w in dict(ex.BACKGROUND_DEFAULTS, **config.get("background", {})).items()},
        tempered=belief_cfg.get("evidence", "independent") == "tempered",
        belief=np.full(n, 1.0 / n),
        z=[],
    )


def utilities(s: Session, state: dict, u_r: float, u: np.ndarray) -> np.ndarray:
    """r_φ(s, u_R, u_k) for every hypothesis and action in u: shape [|Φ|, len(u)]."""
    road, x, v = ex.road_and_state(state)
    leader, has_leader = ex.leaders(road, x)
    gap = ex.gaps(road, x, leader)
    accel = ex.background_accelerations(road, s.background, v, gap, leader, has_leader)
    accel[:, road.robot] = u_r
    ctx = ex.human_context(road, x, v, leader, has_leader, gap, accel, DT)
    family = np.repeat([ex.FAMILIES[m] for m in s.models], len(s.beta) // len(s.models))
    r = ex.features_utilities(s.weights, s.fields, u, ctx, DT)[0]
    if (family == ex.IDM).any():
        r = np.where((family == ex.IDM)[:, None], ex.idm_utilities(s.fields, u, ctx)[0], r)
    return r


def observe(s: Session, obs: dict) -> dict:
    u = float(obs["human_action"])
    r = utilities(s, obs["state"], float(obs["robot_action"]), np.append(s.actions, u))
    scaled = s.beta[:, None] * r[:, :-1]
    top = scaled.max(axis=1)
    lse = top + np.log(np.exp(scaled - top[:, None]).sum(axis=1))
    log_lik = s.beta * r[:, -1] - lse
    # §4.5: the predictive under the belief before this observation, 64 strata.
    p = np.exp(scaled - lse[:, None])
    cdf = p @ cell_fraction(u, s.action_lo, s.action_hi)
    c = np.cumsum(s.belief)
    last = int(np.flatnonzero(s.belief > 0.0)[-1])
    strata = []
    for i in range(STRATA):
        hit = np.flatnonzero(c >= (i + 0.5) / STRATA)
        strata.append(int(hit[0]) if len(hit) else last)
    pit = float(np.mean(cdf[strata]))
    z = float(ndtri(min(max(pit, PIT_CLAMP), 1.0 - PIT_CLAMP)))
    out_of_grid = bool(u < s.action_lo[0] or u > s.action_hi[-1])
    # §4.6: the weight from the residuals before this one; then §4.1.
    eta = evidence(s.z)["weight"] if s.tempered else 1.0
    post = np.log(s.belief) + eta * log_lik
    post = np.exp(post - post.max())
    mixing = float(s.config.get("belief", {}).get("mixing", 0.0))
    s.belief = (1.0 - mixing) * post / post.sum() + mixing / len(post)
    s.z.append(z)
    return {"pit": pit, "residual": z, "out_of_grid_warning": out_of_grid}


def estimate(s: Session) -> dict:
    level = float(s.config.get("belief", {}).get("level", LEVEL))
    window = int(s.config.get("belief", {}).get("fit_window", FIT_WINDOW))
    h_map = int(np.argmax(s.belief))
    out = {"map": {}, "mean": {}, "intervals": {}, "sd": {}}
    for p, idx in zip(s.parameters, s.index):
        values = grid_values(p)
        marginal = np.bincount(idx, weights=s.belief, minlength=len(values))
        iv = interval(p, marginal, level)
        out["map"][p["name"]] = float(values[idx[h_map]])
        out["mean"][p["name"]] = float(np.sum(s.belief * values[idx]))
        out["intervals"][p["name"]] = {"lower": iv["lower"], "upper": iv["upper"]}
        out["sd"][p["name"]] = iv["sd"]
    recent = s.z[-window:]
    out["fit"] = {"observations": len(recent)}
    if len(recent) >= MIN_FIT_OBSERVATIONS:
        out["fit"]["p_value"] = fit_p_value(recent)
    ev = evidence(s.z)
    out["evidence"] = ev if s.tempered else {"correlation": ev["correlation"], "weight": 1.0}
    return out


# --- plausible observations ---------------------------------------------------------------


def drive(vehicles: list, steps: int, robot_action, human_action, seed: int) -> list:
    """Observations of a drive: the human's action from `human_action(state, n, rng)`
    rounded to mm/s², every vehicle stepped by §2.5 (background by the IDM)."""
    rng = np.random.default_rng(seed)
    state = {"vehicles": [dict(v) for v in vehicles]}
    out = []
    for n in range(steps):
        u_r = round(float(robot_action(n)), 3)
        u_h = round(float(human_action(state, n, rng)), 3)
        out.append({"step": n, "state": json.loads(json.dumps(state)), "robot_action": u_r, "human_action": u_h})
        road, x, v = ex.road_and_state(state)
        leader, has_leader = ex.leaders(road, x)
        gap = ex.gaps(road, x, leader)
        accel = ex.background_accelerations(road, ex.BACKGROUND_DEFAULTS, v, gap, leader, has_leader)
        accel[:, road.robot], accel[:, road.human] = u_r, u_h
        x, v = ex.ballistic(x, v, accel, DT)
        for k, veh in enumerate(state["vehicles"]):
            veh["x"], veh["v"] = round(float(x[0, k]), 6), round(float(v[0, k]), 6)
    return out


def idm_human(v0: float, time_gap: float, noise: float):
    p = dict(ex.BACKGROUND_DEFAULTS, v0=v0, time_gap=time_gap)

    def act(state, n, rng):
        road, x, v = ex.road_and_state(state)
        leader, has_leader = ex.leaders(road, x)
        gap = ex.gaps(road, x, leader)
        v_lead = np.take_along_axis(v, leader, axis=1)
        a = ex.idm_acceleration(p, v, gap, v_lead, has_leader)[0, road.human]
        return a + noise * rng.standard_normal()

    return act


def vehicle(id_, role, lane, x, v, length=5.0):
    return {"id": id_, "role": role, "lane": lane, "x": x, "v": v, "length": length}


def run(config: dict, observations: list) -> dict:
    s = session(config)
    steps = []
    for obs in observations:
        seen = observe(s, obs)
        steps.append({"observation": obs, "expected": {
            "belief": [float(b) for b in s.belief],
            "estimate": estimate(s),
            "out_of_grid_warning": seen["out_of_grid_warning"],
            "pit": seen["pit"],
            "residual": seen["residual"],
        }})
    return {"config": config, "steps": steps}


def sessions() -> list:
    a = run(
        {"parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 30}],
         "human": {"model": "features"}, "belief": {"evidence": "tempered"}},
        drive([vehicle("av", "robot", 0, 60.0, 14.0), vehicle("h", "human", 0, 20.0, 19.0),
               vehicle("bg", "background", 1, 35.0, 22.0, 4.5)],
              15, lambda n: 0.2 if n < 8 else -0.4, idm_human(22.0, 1.2, 0.3), seed=1),
    )
    obs_b = drive([vehicle("av", "robot", 0, 70.0, 18.0), vehicle("h", "human", 0, 30.0, 16.0)],
                  12, lambda n: -0.3, idm_human(27.0, 1.5, 0.4), seed=2)
    obs_b[7]["human_action"] = 2.6  # outside −4 … 2's cells (−4.125 … 2.125)
    b = run(
        {"parameters": [{"name": "desired_velocity", "min": 10, "max": 34, "count": 13},
                        {"name": "rationality", "min": 0.1, "max": 10, "count": 5, "scale": "log"}],
         "human": {"model": ["features", "idm"]}, "belief": {"evidence": "tempered"}},
        obs_b,
    )
    c = run(
        {"parameters": [{"name": "time_gap", "min": 0.5, "max": 3.4, "count": 30}],
         "human": {"model": "idm"}, "belief": {"evidence": "independent"}},
        drive([vehicle("av", "robot", 0, 45.0, 15.0), vehicle("h", "human", 0, 10.0, 17.0),
               vehicle("bg", "background", 0, 90.0, 20.0)],
              12, lambda n: 0.5 * math.sin(n / 3.0), idm_human(25.0, 2.0, 0.2), seed=3),
    )
    return [a, b, c]


# --- the file ---------------------------------------------------------------------------


def intervals_cases() -> list:
    dv = {"min": 0, "max": 36, "count": 30, "scale": "linear"}
    docs = [0.0] * 30
    docs[17], docs[18], docs[19], docs[20] = 0.04, 0.06, 0.80, 0.10
    point = [0.0] * 30
    point[16] = 1.0
    lowest = [0.0] * 30
    lowest[0], lowest[1] = 0.97, 0.03
    rationality = {"min": 0.1, "max": 10, "count": 5, "scale": "log"}
    cases = [
        {"about": "docs/model.md §4.4 worked example", "grid": dv, "marginal": docs, "level": 0.9},
        {"about": "a point mass gives its cell", "grid": dv, "marginal": point, "level": 0.9},
        {"about": "mass on the lowest value: the cell is cut at 0", "grid": dv, "marginal": lowest, "level": 0.9},
        {"about": "a log grid: geometric cell edges", "grid": rationality,
         "marginal": [0.05, 0.15, 0.5, 0.2, 0.1], "level": 0.9},
        {"about": "level 0.5", "grid": dv, "marginal": docs, "level": 0.5},
        {"about": "a single-value grid: the cell is the value", "grid": {"min": 1.5, "max": 1.5, "count": 1,
                                                                         "scale": "linear"},
         "marginal": [1.0], "level": 0.9},
    ]
    true_values = [23.0, 20.0, 0.1, 2.0, 23.0, 1.5]
    for case, x in zip(cases, true_values):
        case["true_value"] = x
        case["expected"] = interval(case["grid"], case["marginal"], case["level"])
        case["expected"]["pit"] = pit_of_true_value(case["grid"], case["marginal"], x)
    return cases


def fit_cases() -> list:
    rng = np.random.default_rng(7)
    cases = [
        {"about": "docs/model.md §4.5: alternating +1, −1", "residuals": [1.0, -1.0] * 25},
        {"about": "docs/model.md §4.5: fifty 0.8 (a steady bias)", "residuals": [0.8] * 50},
        {"about": "a short window of 12", "residuals": [round(float(x), 4) for x in rng.standard_normal(12)]},
        {"about": "too wide a spread", "residuals": [round(float(x), 4) for x in 2.0 * rng.standard_normal(50)]},
    ]
    for case in cases:
        case["expected"] = {"p_value": fit_p_value(case["residuals"])}
    return cases


def evidence_cases() -> list:
    rng = np.random.default_rng(11)
    white = [round(float(x), 4) for x in rng.standard_normal(40)]
    ar = [0.0]
    for _ in range(59):
        ar.append(round(0.95 * ar[-1] + 0.3 * float(rng.standard_normal()), 4))
    cases = [
        {"about": "docs/model.md §4.6 worked example", "residuals": [1.0] * 21},
        {"about": "fewer residuals than a batch: the prior alone", "residuals": [0.5, 0.4, -0.2]},
        {"about": "white residuals: η rises towards 1", "residuals": white},
        {"about": "AR(1) residuals at 0.95", "residuals": ar[1:]},
        {"about": "a steady bias: τ̂ towards the batch length", "residuals": [3.0] * 60},
        {"about": "alternating: τ̂ below 1, η 1", "residuals": [2.0, -2.0] * 30},
    ]
    for case in cases:
        case["expected"] = [evidence(case["residuals"][: k + 1]) for k in range(len(case["residuals"]))]
    return cases


ABOUT = (
    "Worked examples of docs/model.md §1.2 (log grids, cells), §3.3 (per-hypothesis β), "
    "§4.4 (credible intervals and sd), §4.5 (the predictive PIT with 64 systematic strata, "
    "its normal score z, the fit test's p-value) and §4.6 (tempered evidence: τ̂ as ρ, η, the "
    "weighted update), computed by tests/data/make_honest.py from the text of those "
    "sections alone (numpy, scipy's ndtri and chi2.sf), with the dynamics and utilities of "
    "the independent numpy port benches/numpy_baseline/exhaustive.py; not from src/model. "
    "'intervals': expected {lower, upper, sd} and the PIT of true_value (§4.4). "
    "'fit': the p-value of the residuals as one "
    "window. 'evidence': {correlation, weight} after each residual, i.e. what the next "
    "observation is weighted by. 'sessions': configs as the API takes them (defaults "
    "otherwise: dt 0.1, actions −4 … 2 × 25, level 0.9, fit_window 50, evidence tempered); "
    "after each observation the belief and estimate, whether the action was out of the "
    "action grid, and the observation's pit and residual z (computed from the belief "
    "before it)."
)


def document() -> dict:
    return {
        "about": ABOUT,
        "intervals": intervals_cases(),
        "fit": fit_cases(),
        "evidence": evidence_cases(),
        "sessions": sessions(),
    }


def main(argv: list[str]) -> int:
    out = pathlib.Path(argv[1]) if len(argv) > 1 else HERE / "honest.json"
    out.write_text(json.dumps(document(), indent=1, ensure_ascii=False) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
