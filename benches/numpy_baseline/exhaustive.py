"""Coax's probe objective and its exhaustive search, as a plain numpy port.

This is the baseline for "exhaustive search in Coax vs the same search in numpy":
docs/model.md §1-§5 written the way a researcher would write it in numpy, one rollout
per hypothesis φ* (vectorised over the hypotheses and over the human's action grid),
and an exhaustive loop over every sequence of (U^R)^K. None of Coax's optimisations
are ported: no branch sharing between φ* whose responses coincide, no prefix sharing
between sequences, no factored likelihoods.

The numbers are Coax's, not just its formulas: every expression is written in the
same order of operations as src/model and src/planner, so utilities (and hence the
human's argmax responses) agree bit for bit and beliefs to rounding.

An instance is a JSON object in the shape of tests/data/probe.json's instances:
``{config, belief, state, horizon, hold}`` plus optional ``safety_weight`` (default
1), ``information`` ("jsd" default, or "entropy"), ``robot_speed`` and
``evidence_weight``. ``config`` is a session config as the server shows it
(``GET /v1/sessions/{id}``'s ``config``), ``belief`` the session's belief, used as the
prior (divided by its sum, as the server does with a prior given as weights), and
``evidence_weight`` the η its rollouts count each hypothetical observation with
(the view's ``estimate.evidence.weight``, §4.6; default 1, the paper's recursion).

    python3 exhaustive.py instance.json      # prints the best plan as JSON
"""

from __future__ import annotations

import itertools
import json
import sys
from dataclasses import dataclass

import numpy as np

ROBOT, HUMAN, BACKGROUND = 0, 1, 2
ROLES = {"robot": ROBOT, "human": HUMAN, "background": BACKGROUND}
FEATURES, IDM = 0, 1
FAMILIES = {"features": FEATURES, "idm": IDM}

# docs/model.md §3.4: the human fields a hypothesis may set, with their defaults.
HUMAN_FIELDS = {
    "desired_velocity": 25.0,
    "desired_headway": 30.0,
    "min_gap": 2.0,
    "time_gap": 1.5,
    "a_max": 0.73,
    "b": 1.67,
    "delta": 4.0,
    "b_max": 9.0,
}
BACKGROUND_DEFAULTS = {
    "a_max": 0.73, "b": 1.67, "v0": 25.0, "time_gap": 1.5,
    "min_gap": 2.0, "delta": 4.0, "b_max": 9.0,
}
WEIGHT_DEFAULTS = {"speed": 1.0, "accel": 1.0, "headway": 0.0, "safety": 1.0, "following": 100.0}

FEASIBILITY_THRESHOLD = 1e-3  # src/planner/safety.rs DEFAULT_FEASIBILITY_THRESHOLD
EXACT_TAIL_MASS = 1e-12  # src/planner/followed.rs: the least likely φ* left out
BAND_TOLERANCE = 1e-9  # src/model/speed_band.rs
GAP_FLOOR = 0.1  # the `following` term's floor on g', m (docs/model.md §3.1)


class NoFeasiblePlan(Exception):
    """Every sequence lets a watched pair overlap or leaves the speed band."""


# --- §1.2-1.4: grids and the hypothesis set Φ ----------------------------------------


def grid_values(grid: dict) -> np.ndarray:
    """A grid's values, as src/model/grid.rs computes them: min + k·(max − min)/(n − 1)."""
    lo, hi, n = float(grid["min"]), float(grid["max"]), int(grid["count"])
    if n == 1:
        return np.array([lo])
    k = np.arange(n, dtype=float)
    return lo + k * (hi - lo) / float(n - 1)


@dataclass(frozen=True)
class Hypotheses:
    """Φ as arrays, one entry per hypothesis in the belief's order."""

    family: np.ndarray  # FEATURES or IDM
    fields: dict  # HUMAN_FIELDS name -> array of |Φ|

    def __len__(self) -> int:
        return len(self.family)


def hypotheses(config: dict) -> Hypotheses:
    """Φ of a session config: model-major, then the grids row-major, first listed slowest."""
    human = config["human"]
    models = human.get("model", "features")
    models = [models] if isinstance(models, str) else list(models)
    axes = [(p["name"], grid_values(p)) for p in config["parameters"]]
    points = list(itertools.product(*[range(len(values)) for _, values in axes]))
    n = len(models) * len(points)
    fields = {name: np.full(n, float(human.get(name, d))) for name, d in HUMAN_FIELDS.items()}
    family = np.repeat([FAMILIES[m] for m in models], len(points))
    for a, (name, values) in enumerate(axes):
        per_point = np.array([values[p[a]] for p in points])
        fields[name] = np.tile(per_point, len(models))
    return Hypotheses(family=family, fields=fields)


# --- §2: vehicles, leaders, the ballistic step, IDM -----------------------------------


@dataclass(frozen=True)
class Road:
    """What does not change along a rollout: each vehicle's role, lane and length."""

    role: np.ndarray
    lane: np.ndarray
    length: np.ndarray
    robot: int  # the robot's column
    human: int  # the human's column


def road_and_state(state: dict) -> tuple[Road, np.ndarray, np.ndarray]:
    """A wire state as a Road and its positions and speeds (one row: one rollout)."""
    vs = state["vehicles"]
    role = np.array([ROLES[v["role"]] for v in vs])
    road = Road(
        role=role,
        lane=np.array([int(v["lane"]) for v in vs]),
        length=np.array([float(v.get("length", 5.0)) for v in vs]),
        robot=int(np.flatnonzero(role == ROBOT)[0]),
        human=int(np.flatnonzero(role == HUMAN)[0]),
    )
    x = np.array([[float(v["x"]) for v in vs]])
    v = np.array([[float(v["v"]) for v in vs]])
    return road, x, v


def leaders(road: Road, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each vehicle's leader (§2.2) in every rollout: the nearest strictly ahead in its lane.

    Returns (index, has_leader), both of shape x.shape; ties go to the first listed,
    which is what argmin returns.
    """
    same_lane = road.lane[:, None] == road.lane[None, :]
    ahead = same_lane[None] & (x[:, None, :] > x[:, :, None])  # [m, i, j]: j ahead of i
    index = np.argmin(np.where(ahead, x[:, None, :], np.inf), axis=2)
    return index, ahead.any(axis=2)


def gaps(road: Road, x: np.ndarray, leader: np.ndarray) -> np.ndarray:
    """Bumper-to-bumper gap to the leader, x_j − x_i − length_j (meaningless without one)."""
    return np.take_along_axis(x, leader, axis=1) - x - road.length[leader]


def ballistic(x, v, a, dt: float):
    """§2.3: one step at constant a that stops a vehicle rather than reversing it."""
    v_next = v + a * dt
    moving = v_next >= 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        stopped_x = x + v * v / (2.0 * np.abs(a))
    return (
        np.where(moving, x + v * dt + 0.5 * a * dt * dt, stopped_x),
        np.where(moving, v_next, 0.0),
    )


def idm_acceleration(p: dict, v, gap, v_lead, has_leader):
    """§2.4 Treiber's IDM; `p` holds a_max, b, v0, time_gap, min_gap, delta, b_max
    (scalars or arrays that broadcast against v)."""
    r = v / p["v0"]
    r2 = r * r
    # δ = 4 by two squarings, as src/model/idm.rs does (within 2 ulp of pow).
    power = np.where(p["delta"] == 4.0, r2 * r2, r ** p["delta"])
    free = 1.0 - power
    with np.errstate(divide="ignore", invalid="ignore"):
        dynamic = v * p["time_gap"] + v * (v - v_lead) / (2.0 * np.sqrt(p["a_max"] * p["b"]))
        s_star = p["min_gap"] + np.maximum(dynamic, 0.0)
        ratio = s_star / gap
        following = p["a_max"] * (free - ratio * ratio)
    a = np.where(has_leader, np.where(gap <= 0.0, -p["b_max"], following), p["a_max"] * free)
    return np.maximum(a, -p["b_max"])


def background_accelerations(road: Road, background: dict, v, gap, leader, has_leader):
    """Every background vehicle's IDM acceleration from the state (0 for the others)."""
    v_lead = np.take_along_axis(v, leader, axis=1)
    a = idm_acceleration(background, v, gap, v_lead, has_leader)
    return np.where(road.role == BACKGROUND, a, 0.0)


# --- §3: the human model ----------------------------------------------------------------


@dataclass(frozen=True)
class HumanContext:
    """What the human's utilities need from (s, u_R), per rollout (§3)."""

    x: np.ndarray  # [m]
    v: np.ndarray
    has_leader: np.ndarray
    gap: np.ndarray  # to the leader, in s
    v_lead: np.ndarray
    rear_next: np.ndarray  # the leader's rear after its own action in this step


def human_context(road: Road, x, v, leader, has_leader, gap, accel, dt) -> HumanContext:
    """The human's view of s; `accel` holds every vehicle's own action in this step."""
    h = road.human
    m = np.arange(x.shape[0])
    j = leader[:, h]
    x_lead_next, _ = ballistic(x[m, j], v[m, j], accel[m, j], dt)
    has = has_leader[:, h]
    return HumanContext(
        x=x[:, h],
        v=v[:, h],
        has_leader=has,
        gap=gap[:, h],
        v_lead=v[m, j],
        rear_next=np.where(has, x_lead_next - road.length[j], 0.0),
    )


def features_utilities(w: dict, fields: dict, u, ctx: HumanContext, dt: float):
    """§3.1 for every rollout, hypothesis and action: shape [m, φ, k].

    Same operation order as src/model/family/features.rs, so each utility is bit for
    bit the server's and the argmax (Q) ties break the same way.
    """
    x_next, v_next = ballistic(ctx.x[:, None], ctx.v[:, None], u[None, :], dt)  # [m, k]
    v_next = v_next[:, None, :]
    V = fields["desired_velocity"][None, :, None]
    dv = v_next - V
    accel_cost = w["accel"] * u * u
    free = -w["speed"] * dv * dv - accel_cost
    g = (ctx.rear_next[:, None] - x_next)[:, None, :]
    wanted = fields["min_gap"][None, :, None] + fields["time_gap"][None, :, None] * v_next
    dg = g - fields["desired_headway"][None, :, None]
    short = np.maximum(wanted - g, 0.0)
    follow = wanted / np.maximum(g, GAP_FLOOR)
    leader_cost = w["headway"] * dg * dg + w["safety"] * short * short + w["following"] * follow * follow
    return np.where(ctx.has_leader[:, None, None], free - leader_cost, free)


def idm_utilities(fields: dict, u, ctx: HumanContext):
    """§3.2, −(u − a_φ)² with a_φ the human's IDM acceleration under φ: shape [m, φ, k]."""
    p = {
        "a_max": fields["a_max"], "b": fields["b"], "v0": fields["desired_velocity"],
        "time_gap": fields["time_gap"], "min_gap": fields["min_gap"],
        "delta": fields["delta"], "b_max": fields["b_max"],
    }
    col = lambda a: a[:, None]  # noqa: E731 (rollouts down, hypotheses across)
    target = idm_acceleration(p, col(ctx.v), col(ctx.gap), col(ctx.v_lead), col(ctx.has_leader))
    d = u[None, None, :] - target[:, :, None]
    return -d * d


def utilities(inst: "Instance", ctx: HumanContext):
    """r_φ(s_m, u_R, ũ) for every rollout m, hypothesis φ and human action ũ."""
    hyp = inst.hypotheses
    out = None
    for family in np.unique(hyp.family):
        r = (
            features_utilities(inst.weights, hyp.fields, inst.human_actions, ctx, inst.dt)
            if family == FEATURES
            else idm_utilities(hyp.fields, inst.human_actions, ctx)
        )
        out = r if out is None else np.where((hyp.family == family)[None, :, None], r, out)
    return out


def log_likelihoods(beta: float, rewards, q):
    """§3.3: log p(U^H[q_m] | s_m, u_R, φ) = β·r_φ(q_m) − LSE_φ, shape [m, φ]."""
    scaled = beta * rewards
    top = scaled.max(axis=2, keepdims=True)
    lse = top[:, :, 0] + np.log(np.exp(scaled - top).sum(axis=2))
    chosen = np.take_along_axis(rewards, q[:, None, None], axis=2)[:, :, 0]
    return beta * chosen - lse


# --- §4: beliefs ----------------------------------------------------------------------


def update_beliefs(b, log_lik, mixing: float, weight: float = 1.0):
    """§4.1 for every rollout's belief (rows), in log space, with mixing ε and the
    evidence weighed by η (§4.6)."""
    possible = (b > 0.0) & np.isfinite(log_lik)
    with np.errstate(divide="ignore"):
        post = np.where(possible, np.log(b) + weight * log_lik, -np.inf)
    post = np.exp(post - post.max(axis=1, keepdims=True))
    updated = (1.0 - mixing) * (post / post.sum(axis=1, keepdims=True)) + mixing / b.shape[1]
    # A row no hypothesis allows keeps its belief (Belief::update refuses it); it cannot
    # happen for u_H = Q(φ*) but keeps the rows finite if it did.
    return np.where(possible.any(axis=1, keepdims=True), updated, b)


def jsd(a, b):
    """§4.2 JSD(a, b_m) for each row b_m of b, nats."""
    total = a + b
    with np.errstate(divide="ignore", invalid="ignore"):
        left = np.where(a > 0.0, a * np.log(2.0 * a / total), 0.0)
        right = np.where(b > 0.0, b * np.log(2.0 * b / total), 0.0)
    return 0.5 * (left + right).sum(axis=-1)


def entropy(b):
    """§4.2 H(b) of each row, nats."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return -np.where(b > 0.0, b * np.log(b), 0.0).sum(axis=-1)


# --- §5: the probe objective ------------------------------------------------------------


def watched_pairs(road: Road, leader, has_leader):
    """§5.2: follower-leader pairs where the robot or the human is one of the two."""
    bg = road.role == BACKGROUND
    return has_leader & ~(bg[None, :] & bg[leader])


def safety_costs(road: Road, background: dict, v, gap, watched):
    """c(s_m) = Σ_watched max(0, s0 + T·v_i − g_i)² per rollout, m² (background s0, T)."""
    wanted = background["min_gap"] + background["time_gap"] * v
    short = np.maximum(wanted - gap, 0.0)
    return np.where(watched, short * short, 0.0).sum(axis=1)


def band_allows(band: tuple[float, float], before, after):
    """§5.4: a step may not leave the speed band nor move further outside it."""
    lo, hi = band
    leaves_above = (after > hi + BAND_TOLERANCE) & (after > before)
    leaves_below = (after < lo - BAND_TOLERANCE) & (after < before)
    return ~(leaves_above | leaves_below)


@dataclass(frozen=True)
class Followed:
    """The φ* whose rollouts the exact objective follows (src/planner/followed.rs)."""

    index: np.ndarray  # into Φ
    weight: np.ndarray  # b(φ*)
    guard: np.ndarray  # b(φ*) > the feasibility threshold


def followed(prior: np.ndarray) -> Followed:
    """Every φ* with b > 0 but the least likely ones of total mass ≤ 10⁻¹² (§5.1), none
    of which is above the feasibility threshold."""
    skip = np.zeros(len(prior), dtype=bool)
    tail = 0.0
    for j in sorted(np.flatnonzero(prior > 0.0), key=lambda j: (prior[j], j)):
        if tail + prior[j] > EXACT_TAIL_MASS or prior[j] > FEASIBILITY_THRESHOLD:
            break
        tail += prior[j]
        skip[j] = True
    index = np.flatnonzero((prior > 0.0) & ~skip)
    return Followed(index=index, weight=prior[index], guard=prior[index] > FEASIBILITY_THRESHOLD)


@dataclass(frozen=True)
class Instance:
    """One probe plan request on one session, as arrays."""

    dt: float
    road: Road
    x: np.ndarray  # [1, V]
    v: np.ndarray
    hypotheses: Hypotheses
    weights: dict
    beta: float
    human_actions: np.ndarray
    robot_actions: np.ndarray
    background: dict
    mixing: float
    evidence_weight: float
    prior: np.ndarray
    horizon: int
    hold: int
    safety_weight: float
    information: str
    band: tuple[float, float]


def instance(obj: dict) -> Instance:
    """An Instance from its JSON shape (see the module's docstring)."""
    config = obj["config"]
    human = config["human"]
    road, x, v = road_and_state(obj["state"])
    weights = dict(WEIGHT_DEFAULTS, **human.get("weights", {}))
    background = {k: float(val) for k, val in dict(BACKGROUND_DEFAULTS, **config.get("background", {})).items()}
    # The plan request's band replaces the session's (§5.4).
    band = obj.get("robot_speed") or config.get("robot", {}).get("speed") or {}
    # Divided by its sum like a prior given as weights; a session's belief already
    # sums to 1 (to rounding), so it moves by an ulp at most.
    prior = np.array(obj["belief"], dtype=float)
    return Instance(
        dt=float(config.get("dt", 0.1)),
        road=road,
        x=x,
        v=v,
        hypotheses=hypotheses(config),
        weights={k: float(val) for k, val in weights.items()},
        beta=float(human.get("rationality", 1.0)),
        human_actions=grid_values(human.get("actions", {"min": -4.0, "max": 2.0, "count": 25})),
        robot_actions=grid_values(config.get("robot", {}).get("actions", {"min": -3.0, "max": 2.0, "count": 9})),
        background=background,
        mixing=float(config.get("belief", {}).get("mixing", 0.0)),
        evidence_weight=float(obj.get("evidence_weight", 1.0)),
        prior=prior / prior.sum(),
        horizon=int(obj["horizon"]),
        hold=int(obj["hold"]),
        safety_weight=float(obj.get("safety_weight", 1.0)),
        information=obj.get("information") or "jsd",
        band=speed_band(band),
    )


def speed_band(band: dict) -> tuple[float, float]:
    """§5.4's {min, max}: min defaults to 0, a missing or null max is no bound."""
    lo, hi = band.get("min"), band.get("max")
    return (0.0 if lo is None else float(lo), np.inf if hi is None else float(hi))


@dataclass(frozen=True)
class Evaluation:
    """The objective of one sequence; the terms are None when it is infeasible."""

    feasible: bool
    value: float | None = None
    info_gain: float | None = None
    safety_cost: float | None = None


@dataclass(frozen=True)
class Evaluations:
    """The objective of several sequences, arrays over them (NaN where infeasible)."""

    feasible: np.ndarray
    value: np.ndarray
    info_gain: np.ndarray
    safety_cost: np.ndarray

    def __getitem__(self, i: int) -> Evaluation:
        if not self.feasible[i]:
            return Evaluation(feasible=False)
        return Evaluation(True, float(self.value[i]), float(self.info_gain[i]), float(self.safety_cost[i]))


def evaluate_many(inst: Instance, sequences, on_step=None) -> Evaluations:
    """§5.1-§5.4 for each sequence of robot action indices (the rows of `sequences`).

    One rollout per (sequence, followed φ*), all stepped together as the rows of the
    arrays, each with its own state and belief; sequence p owns rows p·n … p·n + n − 1.
    `on_step(step, q)`, if given, sees each step's responses q[p, member] (work.py
    counts Coax's rollout branches from them).
    """
    road, dt, bg = inst.road, inst.dt, inst.background
    members = followed(inst.prior)
    plans = np.asarray(sequences, dtype=int).reshape(-1, inst.horizon)
    n_plans, n = len(plans), len(members.index)
    plan_of = np.repeat(np.arange(n_plans), n)
    hyp = np.tile(members.index, n_plans)
    guard = np.tile(members.guard, n_plans)
    rows = np.arange(n_plans * n)
    x = np.repeat(inst.x, len(rows), axis=0)
    v = np.repeat(inst.v, len(rows), axis=0)
    belief = np.repeat(inst.prior[None, :], len(rows), axis=0)
    safety = np.zeros(len(rows))
    feasible = np.ones(n_plans, dtype=bool)
    leader, has_leader = leaders(road, x)
    r, h = road.robot, road.human
    for step in range(inst.horizon * inst.hold):
        u_r = inst.robot_actions[plans[plan_of, step // inst.hold]]
        _, v_r = ballistic(x[:, r], v[:, r], u_r, dt)
        feasible[plan_of[~band_allows(inst.band, v[:, r], v_r)]] = False
        if not feasible.any():
            break
        gap = gaps(road, x, leader)
        accel = background_accelerations(road, bg, v, gap, leader, has_leader)
        accel[:, r] = u_r
        ctx = human_context(road, x, v, leader, has_leader, gap, accel, dt)
        rewards = utilities(inst, ctx)
        # Q (§3.3): each rollout's human answers by its own φ*; argmax takes the first
        # of equal utilities, the lowest grid index.
        q = np.argmax(rewards[rows, hyp], axis=1)
        if on_step is not None:
            on_step(step, q.reshape(n_plans, n))
        belief = update_beliefs(
            belief, log_likelihoods(inst.beta, rewards, q), inst.mixing, inst.evidence_weight
        )
        accel[:, h] = inst.human_actions[q]
        x, v = ballistic(x, v, accel, dt)
        leader, has_leader = leaders(road, x)
        gap = gaps(road, x, leader)
        watched = watched_pairs(road, leader, has_leader)
        safety += safety_costs(road, bg, v, gap, watched) * dt
        overlap = (watched & (gap < 0.0)).any(axis=1)
        feasible[plan_of[overlap & guard]] = False
        if not feasible.any():
            break
    if inst.information == "jsd":
        gains = jsd(inst.prior[None, :], belief)
    else:
        gains = entropy(inst.prior) - entropy(belief)
    info_gain = gains.reshape(n_plans, n) @ members.weight
    safety_cost = safety.reshape(n_plans, n) @ members.weight
    value = info_gain - inst.safety_weight * safety_cost
    nan = lambda a: np.where(feasible, a, np.nan)  # noqa: E731
    return Evaluations(feasible, nan(value), nan(info_gain), nan(safety_cost))


def evaluate(inst: Instance, sequence) -> Evaluation:
    """The objective of one sequence: its rollouts, one per followed φ*."""
    return evaluate_many(inst, [sequence])[0]


@dataclass(frozen=True)
class Best:
    """The exhaustive optimum."""

    sequence: tuple[int, ...]  # action indices on U^R
    actions: list[float]  # m/s²
    evaluation: Evaluation
    feasible_sequences: int


def all_sequences(inst: Instance) -> np.ndarray:
    """(U^R)^K as index rows, in lexicographic order."""
    n = len(inst.robot_actions)
    return np.array(list(itertools.product(range(n), repeat=inst.horizon)), dtype=int).reshape(-1, inst.horizon)


def best_of(inst: Instance, sequences: np.ndarray, evals: Evaluations) -> Best:
    """The feasible sequence of the highest value; ties to the first (lexicographically
    smallest) one, which is what argmax returns."""
    if not evals.feasible.any():
        raise NoFeasiblePlan("every sequence is infeasible")
    i = int(np.argmax(np.where(evals.feasible, evals.value, -np.inf)))
    seq = tuple(int(k) for k in sequences[i])
    return Best(
        sequence=seq,
        actions=[float(inst.robot_actions[k]) for k in seq],
        evaluation=evals[i],
        feasible_sequences=int(evals.feasible.sum()),
    )


def exhaustive(inst: Instance) -> Best:
    """§5.6 `exhaustive`, the natural way: each sequence of (U^R)^K rolled out on its own
    (its rollouts, one per φ*, vectorised), stopping at its first infeasible step."""
    sequences = all_sequences(inst)
    per_sequence = [evaluate(inst, seq) for seq in sequences]
    evals = Evaluations(
        feasible=np.array([e.feasible for e in per_sequence]),
        value=np.array([e.value if e.feasible else np.nan for e in per_sequence]),
        info_gain=np.array([e.info_gain if e.feasible else np.nan for e in per_sequence]),
        safety_cost=np.array([e.safety_cost if e.feasible else np.nan for e in per_sequence]),
    )
    return best_of(inst, sequences, evals)


def exhaustive_batched(inst: Instance, chunk: int = 81) -> Best:
    """The same search with `chunk` sequences rolled out at once (their rows stacked):
    what a numpy user does to amortise the interpreter, at the cost of memory
    (|chunk|·|φ*|·|Φ|·|U^H| utilities per step)."""
    sequences = all_sequences(inst)
    parts = [evaluate_many(inst, sequences[i:i + chunk]) for i in range(0, len(sequences), chunk)]
    evals = Evaluations(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                          ("feasible", "value", "info_gain", "safety_cost")))
    return best_of(inst, sequences, evals)


def main(argv: list[str]) -> int:
    with open(argv[1]) as f:
        best = exhaustive(instance(json.load(f)))
    e = best.evaluation
    print(json.dumps({
        "actions": best.actions, "value": e.value, "info_gain": e.info_gain,
        "safety_cost": e.safety_cost, "feasible_sequences": best.feasible_sequences,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
