"""``CoaxEnv``: a highway-env environment with a Coax session behind the ego.

Each ``step`` (one simulation step of dt = 1/``simulation_frequency``):

1. the state before the step goes to Coax's convention (coax_client/gym/state.py);
2. when a replan is due (the first step Coax drives, then every ``Schedule.replan``
   steps it drives) the pending
   observations are sent, then a plan (``probe`` by default) is requested from that
   state; between replans the plan's stages are played in order, each ``hold`` steps;
3. the plan's acceleration goes through the env's continuous action, scaled from the
   ``ContinuousAction`` acceleration range onto [−1, 1] (an ``action`` given to
   ``step`` is used instead: Coax then only watches);
4. after the step, the accelerations ego and human actually applied are read and the
   observation (state before, robot's, human's) is queued; every ``observe_every``
   steps, before each plan and when the episode ends, the queue is sent in one batch.

Steps that Coax's state cannot express are not sent: the watched human is changing
lanes, before or after the step (highway-env's IDM then takes the lower of two lanes'
accelerations), or has crashed, or the vehicle highway-env's IDM follows is not its
leader in the state sent (highway-env counts a vehicle within 1 m beyond a lane's
edge as on that lane too; Coax gives each vehicle one lane). The vehicles the human
and the ego follow are always sent, whatever ``radius``. Steps not sent are counted in
``info["coax"]["skipped"]``.

``info["coax"]``: ``session``, ``step``, the belief of the last answer (``estimate``
with ``map`` and ``mean``, ``models``, ``map_model``, ``entropy``, and from servers
that send them ``level``, ``intervals``, ``sd``, ``fit``, ``evidence``), ``warnings``
(the last batch's, each with the ``step`` it names), ``out_of_grid`` (warnings so
far), ``plan`` (the current plan's ``actions``, ``info_gain``, ``safety_cost``),
``robot_action`` and ``human_action`` (m/s², applied this step), ``human`` (``lane``,
``lane_changes`` so far, ``changing_lane``, ``target_speed``: highway-env's truth,
for evaluation), ``skipped`` and ``infeasible`` (plans refused as
``no-feasible-plan``; the ego then holds its speed until the next replan).
"""

# gymnasium and highway-env are the optional `[gym]` extra: mypy may run without them.
# mypy: disable-error-code="import-not-found, import-untyped, unused-ignore"

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, SupportsFloat, Tuple, Union

import gymnasium
import numpy as np

from ..client import Client
from ..errors import ApiError
from ..models import HumanModelName, Observation, SessionConfig, SessionView
from . import belief, internals
from .preset import Preset
from .state import GAP_CONVENTIONS, coax_state, leader_id

NO_FEASIBLE_PLAN = "urn:coax:problem:no-feasible-plan"
_BATCH_FIELD = re.compile(r"^observations\[(\d+)\]")


@dataclass(frozen=True)
class Schedule:
    """When and how to plan. ``horizon`` stages of ``hold`` steps each (the plan
    request's fields, docs/model.md §5); a new plan every ``replan`` steps
    (≤ horizon·hold); observations sent every ``observe_every`` steps. ``request``:
    further plan request fields (``solver``, ``safety_weight``, ``objective`` …)."""

    mode: str = "probe"
    horizon: int = 5
    hold: int = 10
    replan: int = 10
    observe_every: int = 10
    request: Mapping[str, Any] = field(default_factory=dict)

    def check(self) -> None:
        for name in ("horizon", "hold", "replan", "observe_every"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"schedule.{name} must be >= 1")
        if self.replan > self.horizon * self.hold:
            raise ValueError(f"schedule.replan ({self.replan}) must be <= horizon·hold ({self.horizon * self.hold})")


Watch = Callable[[Any], Any]


def watch_follower(env: Any) -> Any:
    """The default watched human: the vehicle right behind the ego in its lane."""
    human = internals.follower(env, internals.ego(env))
    if human is None:
        raise RuntimeError("no vehicle behind the ego in its lane to watch: pass watch=")
    return human


class CoaxEnv(gymnasium.Wrapper):  # type: ignore[misc]
    """A highway-env env whose ego Coax drives (see the module's docstring).

    ``coax``: a server URL or a ``Client``; ``config``: a ``Preset`` (its gap
    convention comes with it), a ``SessionConfig`` or a dict (gaps ``"bumper"``
    unless ``gaps`` says otherwise); ``watch(env)`` returns the human to watch after
    each reset (default: the ego's follower); ``lane_changes=False`` turns the watched
    human's MOBIL lane changes off; ``radius``: background vehicles farther from the
    ego (m) are not sent.
    """

    def __init__(
        self,
        env: Any,
        coax: Union[str, Client],
        config: Union[Preset, SessionConfig, Mapping[str, Any]],
        *,
        schedule: Schedule = Schedule(),
        watch: Watch = watch_follower,
        lane_changes: bool = True,
        gaps: Optional[str] = None,
        radius: float = 200.0,
        max_vehicles: int = 64,
        api_key: Optional[str] = None,
    ):
        super().__init__(env)
        schedule.check()
        self.schedule = schedule
        self.dt = internals.step_length(env)
        self.accel_range = internals.acceleration_range(env)
        if isinstance(config, Preset):
            self.gaps = gaps or config.gaps
            config = config.config
        else:
            self.gaps = gaps or "bumper"
        if self.gaps not in GAP_CONVENTIONS:
            raise ValueError(f"gaps: {self.gaps!r} is not one of {GAP_CONVENTIONS}")
        body = config.to_dict() if isinstance(config, SessionConfig) else dict(config)
        if body.get("dt") not in (None, self.dt):
            raise ValueError(f"config.dt ({body['dt']}) differs from the env's step 1/simulation_frequency ({self.dt})")
        body["dt"] = self.dt
        self.session_config = body
        self.watch = watch
        self.lane_changes = lane_changes
        self.radius = radius
        self.max_vehicles = max_vehicles
        self._own_client = isinstance(coax, str)
        self.coax = Client(coax, api_key=api_key) if isinstance(coax, str) else coax
        self.session: Optional[SessionView] = None
        self.human: Any = None

    # -- gymnasium ----------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None) -> Tuple[Any, Dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._end_session()
        self.human = self.watch(self.env)
        if not self.lane_changes:
            internals.set_lane_changes(self.human, False)
        self.session = self.coax.create_session(self.session_config)
        self._check_robot_grid(self.session)
        self._t = 0
        self._pending: List[Observation] = []
        self._plan: List[float] = []
        self._plan_t = self.schedule.replan  # the first Coax-driven step plans
        self._last: Dict[str, Any] = belief.summary(self.session)
        self._warnings: List[Dict[str, Any]] = []
        self._out_of_grid = 0
        self._lane_changes = 0
        self._skipped = 0
        self._infeasible = 0
        self._plan_info: Dict[str, Any] = {}
        info["coax"] = self._info(0.0, 0.0)
        return obs, info

    def step(self, action: Any = None) -> Tuple[Any, SupportsFloat, bool, bool, Dict[str, Any]]:
        if self.session is None:
            raise RuntimeError("reset() before step()")
        ego = internals.ego(self.env)
        everyone = internals.vehicles(self.env)
        followed = internals.leader(self.env, self.human)
        state = coax_state(ego, self.human, everyone, gaps=self.gaps, radius=self.radius,
                           max_vehicles=self.max_vehicles, keep=[followed, internals.leader(self.env, ego)])
        lane_before = internals.lane_id(self.human)
        unobservable = (internals.changing_lane(self.human) or internals.crashed(self.human)
                        or leader_id(state, "human") != self._id_of(followed, ego, everyone))
        if action is None:
            if self._plan_t >= self.schedule.replan:
                self._flush()
                self._replan(state.to_dict())
            stage = self._plan_t // self.schedule.hold
            action = self.env_action(self._plan[stage] if self._plan else 0.0)
            self._plan_t += 1
        obs, reward, terminated, truncated, info = self.env.step(action)
        u_r = internals.applied_acceleration(ego)
        u_h = internals.applied_acceleration(self.human)
        if internals.lane_id(self.human) != lane_before:
            self._lane_changes += 1
            unobservable = True
        # A lane change MOBIL decided in this step already shaped its acceleration.
        unobservable = unobservable or internals.changing_lane(self.human) or internals.crashed(self.human)
        if unobservable:
            self._skipped += 1
        else:
            self._pending.append(Observation(step=self._t, state=state, robot_action=u_r, human_action=u_h))
        self._t += 1
        if len(self._pending) >= self.schedule.observe_every or terminated or truncated:
            self._flush()
        info["coax"] = self._info(u_r, u_h)
        return obs, reward, terminated, truncated, info

    def close(self) -> None:
        self._end_session()
        if self._own_client:
            self.coax.close()
        super().close()

    # -- Coax ---------------------------------------------------------------

    def _id_of(self, vehicle: Any, ego: Any, everyone: List[Any]) -> Optional[str]:
        """The id ``coax_state`` gives ``vehicle`` (None for None)."""
        if vehicle is None:
            return None
        if vehicle is ego:
            return "ego"
        return next((f"bg{i}" for i, v in enumerate(everyone) if v is vehicle), None)

    def env_action(self, acceleration: float) -> np.ndarray:
        """The continuous action that makes highway-env apply ``acceleration`` (m/s²):
        the inverse of ``ContinuousAction``'s linear map of [−1, 1] onto its range."""
        low, high = self.accel_range
        a = 2.0 * (acceleration - low) / (high - low) - 1.0
        if not -1.0 - 1e-9 <= a <= 1.0 + 1e-9:
            raise ValueError(f"acceleration {acceleration} m/s² is outside the env's range {self.accel_range}")
        out = np.zeros(internals.action_size(self.env), dtype=np.float32)
        out[0] = min(1.0, max(-1.0, a))
        return out

    def _check_robot_grid(self, view: SessionView) -> None:
        robot = view.config.robot
        grid = robot.actions if robot is not None else None
        if grid is not None:
            low, high = self.accel_range
            if grid.min < low - 1e-9 or grid.max > high + 1e-9:
                raise ValueError(f"robot.actions {grid.min} … {grid.max} m/s² exceed the env's acceleration range "
                                 f"{self.accel_range}")

    def _replan(self, state: Dict[str, Any]) -> None:
        assert self.session is not None
        request = {"mode": self.schedule.mode, "state": state, "horizon": self.schedule.horizon,
                   "hold": self.schedule.hold, **dict(self.schedule.request)}
        self._plan_t = 0
        try:
            plan = self.coax.plan(self.session.id, request)
        except ApiError as e:
            if e.problem.type != NO_FEASIBLE_PLAN:
                raise
            self._infeasible += 1
            self._plan, self._plan_info = [], {"infeasible": True}
            return
        self._plan = list(plan.actions)
        self._plan_info = {"actions": self._plan, "info_gain": plan.info_gain, "safety_cost": plan.safety_cost}

    def _flush(self) -> None:
        if not self._pending or self.session is None:
            return
        batch, self._pending = self._pending, []
        answer = self.coax.observe_batch(self.session.id, batch)
        self._last = belief.summary(answer)
        self._warnings = []
        for w in belief.warnings_of(answer):
            m = _BATCH_FIELD.match(str(w.get("field", "")))
            w["step"] = batch[int(m.group(1))].step if m and int(m.group(1)) < len(batch) else batch[-1].step
            self._warnings.append(w)
        self._out_of_grid += len(self._warnings)

    def _end_session(self) -> None:
        if self.session is not None:
            try:
                self.coax.delete_session(self.session.id)
            except ApiError:
                pass  # expired or already gone: nothing to clean up
            self.session = None

    def _info(self, u_r: float, u_h: float) -> Dict[str, Any]:
        assert self.session is not None
        return {
            "session": self.session.id,
            "step": self._t,
            **self._last,
            "warnings": list(self._warnings),
            "out_of_grid": self._out_of_grid,
            "plan": dict(self._plan_info),
            "robot_action": u_r,
            "human_action": u_h,
            "human": {"lane": internals.lane_id(self.human), "lane_changes": self._lane_changes,
                      "changing_lane": internals.changing_lane(self.human),
                      "target_speed": internals.target_speed(self.human)},
            "skipped": self._skipped,
            "infeasible": self._infeasible,
        }


def idm_mass(info: Mapping[str, Any]) -> float:
    """The posterior mass on ``idm`` in ``info["coax"]`` (0 without that family)."""
    models = info["coax"].get("models") or {}
    return float(models.get(HumanModelName.IDM.value, models.get(HumanModelName.IDM, 0.0)))


__all__: Sequence[str] = ["CoaxEnv", "Schedule", "watch_follower", "idm_mass"]
