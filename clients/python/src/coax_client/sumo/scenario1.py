"""The paper's scenario 1 (as coax-sim lays it out) in SUMO, with Coax driving the robot.

The world is SUMO's: the human and the background vehicles are SUMO IDM drivers
(``carFollowModel="IDM"``), the human changes lanes by SUMO's LC2013 model, the
background keeps its lane (TraCI ``setLaneChangeMode(bg, 0)``, so the left lane's
traffic does not drift into the robot's lane by LC2013's keep-right rule). SUMO
integrates ballistically (``--step-method.ballistic``), which is docs/model.md §2.3's update.

The robot is driven through TraCI: ``setSpeedMode(robot, 0)`` (no safe-speed,
acceleration or deceleration checks: the robot drives exactly what Coax plans) and
``setLaneChangeMode(robot, 0)`` (it never changes lanes); each step its speed is set
to ``max(0, v + a·dt)`` for the acceleration ``a`` of the current plan stage.

Every step, with ``s`` the state before it:

1. the robot's command ``a`` is chosen (module-level ``Mode``s below);
2. SUMO steps; the human's acceleration over the step is read as ``(v' − v)/dt``;
3. Coax gets the observation ``{step, state: s, robot_action: a, human_action}``.

Modes (the paper's active approach): 5 s passive (hold the cruise speed) alternating
with 5 s probing (``POST …/plan`` with ``mode: probe``, horizon 5, hold 10: a new
plan at each stage boundary, its first action held for the stage, i.e. MPC). From
``decide_min_s`` on, once the MAP estimate of ``desired_velocity`` is at least the
cutoff (23 m/s), the robot influences for the rest of the run (``mode: influence``
with the objective ``robot_speed → 17 m/s``), blocking the human so it changes into
the faster lane. The ``passive`` approach never probes.

While the server has no ``/plan`` (404/405 on the route, the session itself
answering), the robot falls back to holding its speed (the cruise speed while
probing, the block speed while influencing) and says so loudly; ``require_plan``
makes that an error.

Every step also records the estimate's credible interval of ``desired_velocity``
(docs/model.md §4.4), its model-fit test (§4.5: flagged, p-value) and its evidence
weight η (§4.6); the summary says whether the last interval covers the truth and
whether the fit test ever flagged the human. The human's SUMO model is IDM unless
``human.car_follow_model`` names another of SUMO's.

The session may hold several human-model families (``models``, e.g.
``["features", "idm"]``: docs/model.md §1.4); every step records the estimate's
``models`` (each family's posterior mass) and ``map_model``. ``robot_speed``
``(min, max)`` is the session's ``robot.speed`` band (docs/model.md §5.4), which
every plan keeps; the hold-speed controller's targets are clipped into it too. A plan
request the server refuses as ``no-feasible-plan`` (422) is logged and counted, and
the robot holds its (clipped) speed for that stage (``command=infeasible``).
"""

from __future__ import annotations

import csv
import json
import logging
import math
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

from ..client import Client
from ..errors import ApiError, CoaxError
from ..models import (
    BeliefConfig,
    FeatureTarget,
    HumanConfig,
    Observation,
    ParameterGrid,
    PlanRequest,
    RobotConfig,
    SessionConfig,
    SpeedBand,
    TrafficState,
    VehicleState,
)
from ..rationality import RationalityGrid, rationality_axis
from .nuisance import nuisance_axes
from .network import HUMAN_ID, ROBOT_ID, IdmType, Layout, sumo_binary, write_scenario

log = logging.getLogger("coax_client.sumo")


@dataclass
class Scenario1Config:
    """Everything a run needs; the CLI's flags map onto these fields."""

    duration: float = 60.0
    dt: float = 0.1
    approach: str = "active"  # or "passive"
    # The SUMO human (the truth the robot estimates).
    # LC2013 with lcSpeedGain 5 and lcAssertive 3: with SUMO's defaults (1, 1) an IDM
    # driver with b = 1.67 m/s² finds no gap in 24–30 m/s traffic safe enough and
    # changes only once the left lane is empty, blocked or not (README).
    human: IdmType = field(default_factory=lambda: IdmType(lc_speed_gain=5.0, lc_assertive=3.0))
    background: IdmType = field(default_factory=lambda: IdmType(max_speed=30.0))
    layout: Layout = field(default_factory=Layout)
    robot_length: float = 5.0
    # The robot.
    cruise_speed: float = 20.0
    passive_s: float = 5.0
    probe_s: float = 5.0
    horizon: int = 5
    hold: int = 10
    safety_weight: float = 1.0
    cutoff: float = 23.0
    block_speed: float = 17.0
    decide_min_s: float = 20.0
    hold_gain: float = 1.0  # 1/s: hold-speed controller a = gain·(v* − v)
    robot_a_min: float = -3.0
    robot_a_max: float = 2.0
    # The session (Coax's model of the human).
    grid_min: float = 0.0
    grid_max: float = 36.0
    grid_count: int = 30
    rationality: float = 1.0
    # β estimated jointly on a log grid (min, max, count); None: fixed at `rationality`.
    rationality_grid: Optional[RationalityGrid] = None
    # Nuisance parameters (time_gap, a_max, b) estimated jointly, after the desired speed.
    estimate: List[str] = field(default_factory=list)
    human_model: str = "features"
    # Several families (sent as the list human.model); None: the one human_model.
    models: Optional[List[str]] = None
    mixing: float = 0.0
    # The session's belief.evidence ("tempered" or "independent"); None: the server's.
    evidence: Optional[str] = None
    # The session's robot.speed band (min, max), m/s; max None: no upper bound.
    # None: the server's default (min 0, no max).
    robot_speed: Optional[Tuple[float, Optional[float]]] = None
    # Running.
    require_plan: bool = False
    use_traci: bool = False
    snapshot_every_s: float = 10.0

    def model_names(self) -> List[str]:
        """The families the session holds, in Φ's (model-major) order."""
        return list(self.models) if self.models else [self.human_model]


@dataclass
class StepRecord:
    t: float
    step: int
    mode: str
    command: str
    robot_x: float
    robot_v: float
    robot_a: float
    human_x: float
    human_v: float
    human_a: float
    human_a_sumo: float
    human_lane: int
    human_leader: str
    human_gap: float
    map: float
    mean: float
    entropy: float
    jsd_step: float
    truth: float
    map_model: str = ""
    # The estimate's credible interval of desired_velocity (NaN: a server without one),
    # its fit test (flagged; p-value, NaN before there is one) and evidence weight η.
    ci_lower: float = math.nan
    ci_upper: float = math.nan
    fit_flagged: bool = False
    fit_p_value: float = math.nan
    evidence_weight: float = math.nan
    # Each family's posterior mass (the estimate's `models`); CSV columns p_<family>.
    models: Dict[str, float] = field(default_factory=dict)


class ScenarioFailed(RuntimeError):
    pass


def honesty_of(estimate) -> Dict[str, Any]:
    """The estimate's interval of desired_velocity, fit test and evidence weight as
    StepRecord fields; NaN (flagged False) where the server sends none."""
    interval = estimate.interval("desired_velocity")
    fit = estimate.fit or {}
    evidence = estimate.evidence or {}

    def num(x: Any) -> float:
        return math.nan if x is None else float(x)

    return {
        "ci_lower": math.nan if interval is None else interval[0],
        "ci_upper": math.nan if interval is None else interval[1],
        "fit_flagged": bool(fit.get("flagged", False)),
        "fit_p_value": num(fit.get("p_value")),
        "evidence_weight": num(evidence.get("weight")),
    }


def covered(lower: float, upper: float, truth: float) -> Optional[bool]:
    """Whether [lower, upper] holds the truth (docs/model.md §4.4); None without an interval."""
    if math.isnan(lower) or math.isnan(upper):
        return None
    return lower <= truth <= upper


def honesty_at(rec: "StepRecord", truth: float) -> Dict[str, Any]:
    """What the run reports of one step's estimate: interval, coverage, width, fit, η."""
    return {
        "interval": None if math.isnan(rec.ci_lower) else [rec.ci_lower, rec.ci_upper],
        "covered": covered(rec.ci_lower, rec.ci_upper, truth),
        "width": None if math.isnan(rec.ci_lower) else rec.ci_upper - rec.ci_lower,
        "fit_flagged": rec.fit_flagged,
        "fit_p_value": None if math.isnan(rec.fit_p_value) else rec.fit_p_value,
        "evidence_weight": None if math.isnan(rec.evidence_weight) else rec.evidence_weight,
    }


def _sumo_module(use_traci: bool):
    if use_traci:
        import traci

        return traci
    import libsumo

    return libsumo


class Scenario1:
    """One run (module docs). ``run()`` returns the summary; records are in
    ``self.records``."""

    def __init__(self, client: Client, config: Scenario1Config, workdir: Optional[Path] = None):
        self.client = client
        self.config = config
        self.workdir = workdir
        self.records: List[StepRecord] = []
        self.snapshots: List[Dict[str, Any]] = []
        self.errors: List[str] = []
        self.collisions: List[Tuple[float, List[str]]] = []
        self.plan_calls = 0
        self.plan_fallbacks = 0
        self.plan_latency_ms: List[float] = []
        self.plan_infeasible = 0  # plan requests refused as no-feasible-plan (422)
        self.plan_available: Optional[bool] = None
        self.decision_t: Optional[float] = None
        self.human_lane_changes: List[Tuple[float, int, int]] = []
        self.session_id: Optional[str] = None
        # |SUMO getLeader gap + minGap − docs/model.md §2.2 gap from the state sent|, m.
        self.max_gap_discrepancy = 0.0
        self.grid = ParameterGrid("desired_velocity", config.grid_min, config.grid_max, config.grid_count)

    # -- the session ------------------------------------------------------

    def session_config(self) -> SessionConfig:
        c = self.config
        band = None
        if c.robot_speed is not None:
            band = RobotConfig(speed=SpeedBand(min=c.robot_speed[0], max=c.robot_speed[1]))
        return SessionConfig(
            dt=c.dt,
            parameters=[self.grid] + nuisance_axes(c.estimate) + rationality_axis(c.rationality_grid),
            human=HumanConfig(rationality=c.rationality, model=list(c.models) if c.models else c.human_model),
            robot=band,
            belief=None if c.mixing == 0 and c.evidence is None else BeliefConfig(
                mixing=None if c.mixing == 0 else c.mixing, evidence=c.evidence),
        )

    def _models_of(self, estimate) -> Tuple[Dict[str, float], str]:
        """The estimate's (models, map_model). A server from before several models
        sends neither; its one-model session has all its mass on that model."""
        names = self.config.model_names()
        if estimate.models is not None:
            models = {str(k): float(v) for k, v in estimate.models.items()}
        elif len(names) == 1:
            models = {names[0]: 1.0}
        else:
            models = {n: math.nan for n in names}
        if estimate.map_model is not None:
            map_model = str(getattr(estimate.map_model, "value", estimate.map_model))
        else:
            map_model = names[0] if len(names) == 1 else ""
        return models, map_model

    # -- reading SUMO -----------------------------------------------------

    def _session_id(self) -> str:
        """The run's session id (set once the session is created)."""
        assert self.session_id is not None, "the session is created before it is used"
        return self.session_id

    def _vehicle_ids(self, sumo) -> List[str]:
        ids = list(sumo.vehicle.getIDList())
        for needed in (ROBOT_ID, HUMAN_ID):
            if needed not in ids:
                raise ScenarioFailed(f"{needed} is not in the simulation (left the road or never inserted)")
        return [ROBOT_ID, HUMAN_ID] + sorted(i for i in ids if i not in (ROBOT_ID, HUMAN_ID))

    def _state(self, sumo) -> TrafficState:
        vehicles = []
        for vid in self._vehicle_ids(sumo):
            role = "robot" if vid == ROBOT_ID else "human" if vid == HUMAN_ID else "background"
            vehicles.append(
                VehicleState(
                    id=vid,
                    role=role,
                    lane=int(sumo.vehicle.getLaneIndex(vid)),
                    # SUMO's lane position is the front bumper, as Coax's x.
                    x=float(sumo.vehicle.getLanePosition(vid)),
                    v=max(0.0, float(sumo.vehicle.getSpeed(vid))),
                    length=float(sumo.vehicle.getLength(vid)),
                )
            )
        return TrafficState(vehicles)

    def _human_leader(self, sumo) -> Tuple[str, float]:
        """The human's leader and bumper-to-bumper gap (m). SUMO's ``getLeader``
        reports the gap minus the follower's minGap; it is added back."""
        leader = sumo.vehicle.getLeader(HUMAN_ID, 1000.0)
        if not leader or not leader[0]:
            return "", math.nan
        return leader[0], float(leader[1]) + self.config.human.min_gap

    # -- the robot's command ---------------------------------------------

    def _hold(self, v: float, target: float) -> float:
        c = self.config
        if c.robot_speed is not None:  # hold a speed inside the band
            lo, hi = c.robot_speed
            target = max(lo, target if hi is None else min(hi, target))
        return min(c.robot_a_max, max(c.robot_a_min, c.hold_gain * (target - v)))

    def _plan(self, state: TrafficState, mode: str) -> Tuple[Optional[float], str]:
        """``(first action, "plan")``; ``(None, "fallback")`` when the server has no
        /plan; ``(None, "infeasible")`` when it found no plan that keeps the robot
        speed band and avoids overlaps (422 no-feasible-plan)."""
        c = self.config
        if self.plan_available is False:
            return None, "fallback"
        if mode == "probe":
            request = PlanRequest(
                mode="probe", state=state, horizon=c.horizon, hold=c.hold,
                solver="dp", safety_weight=c.safety_weight, information="jsd",
            )
        else:
            request = PlanRequest(
                mode="influence", state=state, horizon=c.horizon, hold=c.hold,
                solver="dp", safety_weight=c.safety_weight, estimate="map",
                objective={"robot_speed": FeatureTarget(target=c.block_speed, weight=1.0)},
            )
        started = time.monotonic()
        try:
            plan = self.client.plan(self._session_id(), request)
        except ApiError as e:
            if e.status in (404, 405):
                # Is it the route or the session that is missing?
                self.client.get_session(self._session_id())  # raises if the session is gone
                self.plan_available = False
                banner = "!" * 78
                log.warning(
                    "\n%s\n!! Coax answered %s to POST /plan: this server has no planner.\n"
                    "!! FALLING BACK to a passive hold-speed robot (no probing, no influence "
                    "planning).\n!! Re-run against a server with /plan (use --require-plan).\n%s",
                    banner, e.status, banner,
                )
                if c.require_plan:
                    raise ScenarioFailed(f"--require-plan: POST /plan answered {e.status}") from e
                return None, "fallback"
            if e.status == 422 and e.problem.type.endswith("no-feasible-plan"):
                self.plan_available = True
                self.plan_infeasible += 1
                log.warning("%s plan refused, holding speed for this stage: %s", mode, e.problem.detail)
                return None, "infeasible"
            raise
        self.plan_available = True
        self.plan_calls += 1
        self.plan_latency_ms.append((time.monotonic() - started) * 1000.0)
        return float(plan.action), "plan"

    # -- the run ----------------------------------------------------------

    def run(self) -> Dict[str, Any]:
        c = self.config
        steps = int(round(c.duration / c.dt))
        road_length = c.layout.human_x + c.layout.background_front + c.duration * (c.background.max_speed + 5) + 500
        tmp = None
        workdir = self.workdir
        if workdir is None:
            tmp = tempfile.TemporaryDirectory(prefix="coax-sumo-")
            workdir = Path(tmp.name)
        net, routes = write_scenario(workdir, c.layout, c.human, c.background, c.robot_length, road_length)
        sumo = _sumo_module(c.use_traci)
        cmd = [
            sumo_binary("sumo"),
            "--net-file", str(net),
            "--route-files", str(routes),
            "--step-length", str(c.dt),
            "--step-method.ballistic", "true",
            "--collision.action", "warn",
            # A collision is a physical overlap (docs/model.md §5.3), not a gap below minGap.
            "--collision.mingap-factor", "0",
            "--time-to-teleport", "-1",
            "--no-step-log", "true",
            "--no-warnings", "true",
            "--seed", str(c.layout.seed),
        ]
        view = self.client.create_session(self.session_config())
        self.session_id = view.id
        log.info("session %s, %d hypotheses; watch it live at %s/ui/#/sessions/%s",
                 view.id, len(view.belief), self.client.base_url, view.id)
        started = time.monotonic()
        sumo.start(cmd)
        try:
            self._loop(sumo, steps)
        finally:
            sumo.close()
            try:
                self.client.delete_session(self.session_id)
            except CoaxError as e:  # the run's outcome matters more
                log.warning("could not delete session %s: %s", self.session_id, e)
            if tmp is not None:
                tmp.cleanup()
        self.wall_s = time.monotonic() - started
        return self.summary()

    def _loop(self, sumo, steps: int) -> None:
        c = self.config
        sumo.simulationStep()  # inserts every vehicle (depart 0) at its start
        for vid in sumo.vehicle.getIDList():
            if vid != ROBOT_ID and vid != HUMAN_ID:
                sumo.vehicle.setLaneChangeMode(vid, 0)
        sumo.vehicle.setSpeedMode(ROBOT_ID, 0)
        sumo.vehicle.setLaneChangeMode(ROBOT_ID, 0)
        expected = 2 + c.layout.background_count
        if sumo.vehicle.getIDCount() != expected:
            raise ScenarioFailed(f"SUMO inserted {sumo.vehicle.getIDCount()} of {expected} vehicles")

        cycle = c.passive_s + c.probe_s
        map_v, mean_v = self._estimate_from_view()
        stage_action = 0.0
        stage_command = "plan"
        stage_left = 0
        mode = "passive"
        human_lane = int(sumo.vehicle.getLaneIndex(HUMAN_ID))
        for n in range(steps):
            t = n * c.dt
            state = self._state(sumo)
            robot = state.by_role("robot")
            human = state.by_role("human")
            leader, gap = self._human_leader(sumo)
            spec_gap = _spec_gap(state, human)
            if not math.isnan(gap) and not math.isnan(spec_gap):
                self.max_gap_discrepancy = max(self.max_gap_discrepancy, abs(gap - spec_gap))

            # Choose the mode.
            previous = mode
            if mode != "influence":
                if t + 1e-9 >= c.decide_min_s and map_v >= c.cutoff:
                    mode = "influence"
                    self.decision_t = t
                    log.info("t=%.1f s: MAP %.2f m/s ≥ %.1f: influencing", t, map_v, c.cutoff)
                elif c.approach == "active" and (t % cycle) + 1e-9 >= c.passive_s:
                    mode = "probe"
                else:
                    mode = "passive"
            if mode != previous:
                stage_left = 0

            # Choose the command.
            if mode == "passive":
                a, command = self._hold(robot.v, c.cruise_speed), "hold"
            else:
                if stage_left == 0:  # a stage boundary: plan (MPC), hold the first action
                    planned, stage_command = self._plan(state, mode)
                    stage_action = math.nan if planned is None else planned
                    stage_left = c.hold
                command = stage_command
                if command != "plan":
                    if command == "fallback":
                        self.plan_fallbacks += 1
                    target = c.cruise_speed if mode == "probe" else c.block_speed
                    a = self._hold(robot.v, target)
                else:
                    a = stage_action
                stage_left -= 1

            sumo.vehicle.setSpeed(ROBOT_ID, max(0.0, robot.v + a * c.dt))
            sumo.simulationStep()

            colliding = list(sumo.simulation.getCollidingVehiclesIDList())
            if colliding:
                self.collisions.append((t + c.dt, colliding))
                log.error("t=%.1f s: collision of %s", t + c.dt, colliding)
            if HUMAN_ID not in sumo.vehicle.getIDList():
                raise ScenarioFailed("the human left the simulation")
            v_next = float(sumo.vehicle.getSpeed(HUMAN_ID))
            human_a = (v_next - human.v) / c.dt
            human_a_sumo = float(sumo.vehicle.getAcceleration(HUMAN_ID))
            lane_next = int(sumo.vehicle.getLaneIndex(HUMAN_ID))
            if lane_next != human_lane:
                self.human_lane_changes.append((t + c.dt, human_lane, lane_next))
                log.info("t=%.1f s: the human changes lanes %d → %d", t + c.dt, human_lane, lane_next)
                human_lane = lane_next

            answer = self.client.observe(
                self._session_id(),
                Observation(step=n, state=state, robot_action=a, human_action=human_a),
            )
            map_v = float(answer.estimate.map["desired_velocity"])
            mean_v = float(answer.estimate.mean["desired_velocity"])
            models, map_model = self._models_of(answer.estimate)
            t_after = t + c.dt
            if self._snapshot_due(t_after):
                self.snapshots.append(
                    {"t": round(t_after, 6), "map": map_v, "mean": mean_v, "entropy": answer.entropy,
                     "models": models, "map_model": map_model, "belief": answer.belief}
                )
            self.records.append(
                StepRecord(
                    t=round(t, 6), step=n, mode=mode, command=command,
                    robot_x=robot.x, robot_v=robot.v, robot_a=a,
                    human_x=human.x, human_v=human.v, human_a=human_a, human_a_sumo=human_a_sumo,
                    human_lane=human.lane, human_leader=leader, human_gap=gap,
                    map=map_v, mean=mean_v, entropy=answer.entropy, jsd_step=answer.jsd_step,
                    truth=c.human.max_speed, map_model=map_model, models=models,
                    **honesty_of(answer.estimate),
                )
            )

    def _snapshot_due(self, t: float) -> bool:
        every = self.config.snapshot_every_s
        k = round(t / every)
        return k >= 1 and abs(t - k * every) < self.config.dt / 2

    def _estimate_from_view(self) -> Tuple[float, float]:
        view = self.client.get_session(self._session_id())
        return float(view.estimate.map["desired_velocity"]), float(view.estimate.mean["desired_velocity"])

    # -- results ----------------------------------------------------------

    def summary(self) -> Dict[str, Any]:
        c = self.config
        r = self.records
        truth = c.human.max_speed
        last = r[-1] if r else None

        def mean_speed(lo: float, hi: float) -> Optional[float]:
            vs = [x.human_v for x in r if lo <= x.t < hi]
            return sum(vs) / len(vs) if vs else None

        robot_v = [x.robot_v for x in r]
        before = mean_speed((self.decision_t or 0) - 10.0, self.decision_t or 0) if self.decision_t else None
        after = mean_speed(c.duration - 10.0, c.duration + 1) if self.decision_t else None
        return {
            "scenario": "scenario1",
            "approach": c.approach,
            "duration_s": c.duration,
            "steps": len(r),
            "truth_desired_velocity": truth,
            "final_map": last.map if last else None,
            "final_mean": last.mean if last else None,
            "final_entropy": last.entropy if last else None,
            "models": c.model_names(),
            "final_models": dict(last.models) if last else None,
            "final_map_model": last.map_model if last else None,
            # The last estimate's interval, coverage, fit and η; whether any step's fit
            # test flagged the human.
            "final_honesty": honesty_at(last, truth) if last else None,
            "fit_flagged_ever": any(x.fit_flagged for x in r),
            "fit_flagged_first_t": next((x.t for x in r if x.fit_flagged), None),
            "initial_abs_error_mean": abs(sum(self.grid.values()) / len(self.grid.values()) - truth),
            "final_abs_error_mean": abs(last.mean - truth) if last else None,
            "final_abs_error_map": abs(last.map - truth) if last else None,
            "decision_t": self.decision_t,
            "human_lane_changes": [{"t": t, "from": a, "to": b} for t, a, b in self.human_lane_changes],
            "human_speed_before_influence": before,
            "human_speed_last_10s": after,
            "collisions": [{"t": t, "vehicles": v} for t, v in self.collisions],
            "plan_available": self.plan_available,
            "plan_calls": self.plan_calls,
            "plan_fallback_steps": self.plan_fallbacks,
            "plan_infeasible": self.plan_infeasible,
            "plan_latency_ms_mean": (sum(self.plan_latency_ms) / len(self.plan_latency_ms)) if self.plan_latency_ms else None,
            "plan_latency_ms_max": max(self.plan_latency_ms) if self.plan_latency_ms else None,
            "human_cumulative_abs_control": sum(abs(x.human_a) for x in r) * c.dt,
            "robot_cumulative_abs_control": sum(abs(x.robot_a) for x in r) * c.dt,
            # The session's band (None: the server's default, min 0 and no max) and
            # the robot's slowest and fastest speed over the states sent to Coax.
            "robot_speed_band": None if c.robot_speed is None else {"min": c.robot_speed[0], "max": c.robot_speed[1]},
            "robot_speed_min": min(robot_v) if robot_v else None,
            "robot_speed_max": max(robot_v) if robot_v else None,
            "max_gap_discrepancy_m": self.max_gap_discrepancy,
            "wall_s": getattr(self, "wall_s", None),
            "snapshots": [{k: v for k, v in s.items() if k != "belief"} for s in self.snapshots],
            "config": jsonable(asdict(c)),
        }

    def write_csv(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        names = [n for n in StepRecord.__dataclass_fields__ if n != "models"]
        families = self.config.model_names()
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(names + [f"p_{m}" for m in families])
            for rec in self.records:
                w.writerow([_fmt(getattr(rec, n)) for n in names]
                           + [_fmt(rec.models.get(m, math.nan)) for m in families])

    def write_summary(self, path: Path, summary: Dict[str, Any]) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        full = dict(summary)
        full["belief_snapshots"] = self.snapshots
        full["grid"] = self.grid.values()
        path.write_text(json.dumps(jsonable(full), indent=2, allow_nan=False, default=str))


def _spec_gap(state: TrafficState, me: VehicleState) -> float:
    """The gap of ``me`` in ``state`` (docs/model.md §2.2): to the nearest vehicle ahead
    in its lane, ``x_j − x_i − length_j``; NaN without a leader."""
    ahead = [v for v in state.vehicles if v.id != me.id and v.lane == me.lane and v.x > me.x]
    if not ahead:
        return math.nan
    leader = min(ahead, key=lambda v: v.x)
    return leader.x - me.x - (leader.length if leader.length is not None else 5.0)


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return v


def jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON values: containers walked, non-finite floats as None, and
    anything with a ``to_dict`` (the population study's intervals) by that."""
    if hasattr(obj, "to_dict"):
        return jsonable(obj.to_dict())
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
