"""Typed wire models of the Coax v1 API (``openapi/openapi.json``, docs/model.md §6).

Every model is a plain :mod:`dataclasses` dataclass with

* ``to_dict()`` -- the JSON object the server expects; optional fields left at
  ``None`` are omitted, so the server's own defaults apply;
* ``from_dict(obj)`` -- parse a JSON object the server returned; unknown keys are
  ignored (a newer server may add fields) and kept in ``extra``.

Units follow docs/model.md: metres, seconds, m/s, m/s², nats.
"""

from __future__ import annotations

import dataclasses
import enum
import sys
import typing
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Tuple, Type, TypeVar, Union

__all__ = [
    "ActionGrid",
    "BackgroundConfig",
    "BeliefConfig",
    "EndEvent",
    "EndReason",
    "Estimate",
    "EstimateKind",
    "EvidenceCounting",
    "GridScale",
    "Feature",
    "FeatureTarget",
    "FeatureWeights",
    "FieldError",
    "Health",
    "HumanConfig",
    "HumanModelName",
    "HumanModels",
    "Information",
    "LaggedEvent",
    "Observation",
    "ObservationEvent",
    "ObservationResponse",
    "ParameterGrid",
    "ParameterName",
    "PlanEvent",
    "PlanMode",
    "PlanRequest",
    "PlanResponse",
    "PlanStats",
    "Problem",
    "RobotConfig",
    "SessionConfig",
    "SessionList",
    "SessionListItem",
    "SessionView",
    "Solver",
    "SpeedBand",
    "TrafficState",
    "VehicleRole",
    "VehicleState",
]


class _StrEnum(str, enum.Enum):
    def __str__(self) -> str:  # pragma: no cover - cosmetic
        return str(self.value)


class ParameterName(_StrEnum):
    """An estimable field of the human model (docs/model.md §1.1)."""

    DESIRED_VELOCITY = "desired_velocity"
    DESIRED_HEADWAY = "desired_headway"
    TIME_GAP = "time_gap"
    MIN_GAP = "min_gap"
    A_MAX = "a_max"
    B = "b"
    RATIONALITY = "rationality"


class GridScale(_StrEnum):
    """How a parameter grid's values are spaced (docs/model.md §1.2)."""

    LINEAR = "linear"
    LOG = "log"


class EvidenceCounting(_StrEnum):
    """How an observation's evidence is counted (docs/model.md §4.6)."""

    TEMPERED = "tempered"
    INDEPENDENT = "independent"


class HumanModelName(_StrEnum):
    """The human model family the robot holds (docs/model.md §3)."""

    FEATURES = "features"
    IDM = "idm"


class VehicleRole(_StrEnum):
    ROBOT = "robot"
    HUMAN = "human"
    BACKGROUND = "background"


class PlanMode(_StrEnum):
    """``probe`` maximises information (paper eq. 7); ``influence`` steers (eq. 10)."""

    PROBE = "probe"
    INFLUENCE = "influence"


class Solver(_StrEnum):
    DP = "dp"
    EXHAUSTIVE = "exhaustive"


class Information(_StrEnum):
    JSD = "jsd"
    ENTROPY = "entropy"


class EstimateKind(_StrEnum):
    """Which human an influence plan assumes (docs/model.md §5.5)."""

    MAP = "map"
    MEAN = "mean"
    BELIEF = "belief"
    ROBUST = "robust"


class EndReason(_StrEnum):
    """Why a session's event stream ended."""

    DELETED = "deleted"
    EXPIRED = "expired"


class Feature(_StrEnum):
    """Influence features (docs/model.md §5.5)."""

    ROBOT_SPEED = "robot_speed"
    HUMAN_SPEED = "human_speed"
    HUMAN_GAP = "human_gap"
    ROBOT_GAP = "robot_gap"
    ROBOT_X = "robot_x"
    ROBOT_ACCEL = "robot_accel"


# ---------------------------------------------------------------------------
# Generic (de)serialisation
# ---------------------------------------------------------------------------


def _encode(value: Any) -> Any:
    if isinstance(value, _Model):
        return value.to_dict()
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, (list, tuple)):
        return [_encode(v) for v in value]
    if isinstance(value, Mapping):
        return {str(_encode(k)): _encode(v) for k, v in value.items()}
    return value


def _strip_optional(tp: Any) -> Any:
    if typing.get_origin(tp) is Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def _decode(tp: Any, value: Any) -> Any:
    if value is None:
        return None
    tp = _strip_optional(tp)
    origin = typing.get_origin(tp)
    if origin in (list, List):
        (item,) = typing.get_args(tp) or (Any,)
        return [_decode(item, v) for v in value]
    if origin in (dict, Dict):
        kt, vt = typing.get_args(tp) or (Any, Any)
        return {_decode(kt, k): _decode(vt, v) for k, v in value.items()}
    if origin is Union:
        # e.g. the prior ("uniform" or a list of numbers), human.model (a name or a
        # list of names): decode by the arm the JSON value's shape selects.
        args = typing.get_args(tp)
        if isinstance(value, list):
            for arm in args:
                if typing.get_origin(arm) in (list, List):
                    return _decode(arm, value)
        elif isinstance(value, str):
            for arm in args:
                if isinstance(arm, type) and issubclass(arm, enum.Enum):
                    return _decode(arm, value)
        return value
    if isinstance(tp, type):
        if issubclass(tp, _Model):
            return tp.from_dict(value)
        if issubclass(tp, enum.Enum):
            try:
                return tp(value)
            except ValueError:
                return value  # a value this client does not know yet
        if tp is float and isinstance(value, int):
            return float(value)
    return value


_M = TypeVar("_M", bound="_Model")


class _Model:
    """Mixin: JSON conversion for the dataclasses below."""

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object of this model; ``None`` fields are left out."""
        out: Dict[str, Any] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            if f.name == "extra":
                continue
            value = getattr(self, f.name)
            if value is None:
                continue
            out[f.metadata.get("wire", f.name)] = _encode(value)
        return out

    @classmethod
    def from_dict(cls: Type[_M], obj: Mapping[str, Any]) -> _M:
        """Parse a JSON object (unknown keys go to ``extra``)."""
        if not isinstance(obj, Mapping):
            raise TypeError(f"{cls.__name__}: expected a JSON object, got {type(obj).__name__}")
        hints = typing.get_type_hints(cls, vars(sys.modules[cls.__module__]))
        kwargs: Dict[str, Any] = {}
        known = set()
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            if f.name == "extra":
                continue
            key = f.metadata.get("wire", f.name)
            known.add(key)
            if key in obj:
                kwargs[f.name] = _decode(hints[f.name], obj[key])
        instance = cls(**kwargs)
        extra = {k: v for k, v in obj.items() if k not in known}
        if extra and any(f.name == "extra" for f in dataclasses.fields(cls)):  # type: ignore[arg-type]
            instance.extra = extra  # type: ignore[attr-defined]
        return instance


# ---------------------------------------------------------------------------
# Session configuration
# ---------------------------------------------------------------------------


@dataclass
class ParameterGrid(_Model):
    """Grid of an estimated parameter: ``min + k·(max − min)/(count − 1)``."""

    name: Union[ParameterName, str]
    min: float
    max: float
    count: int
    scale: Optional[Union[GridScale, str]] = None

    def values(self) -> List[float]:
        """The grid's values, in the parameter's unit."""
        if self.count == 1:
            return [float(self.min)]
        n = self.count - 1
        if self.scale in (GridScale.LOG, "log"):
            ratio = self.max / self.min
            return [self.min * ratio ** (k / n) for k in range(n)] + [float(self.max)]
        step = (self.max - self.min) / n
        return [self.min + k * step for k in range(self.count)]


@dataclass
class ActionGrid(_Model):
    """An action grid ``{min, max, count}``, m/s²."""

    min: float
    max: float
    count: int


@dataclass
class FeatureWeights(_Model):
    """Weights of the ``features`` utility (docs/model.md §3.1). ``None``: the server's default."""

    speed: Optional[float] = None
    accel: Optional[float] = None
    headway: Optional[float] = None
    safety: Optional[float] = None
    following: Optional[float] = None


#: ``human.model``: one family's name, or a list of distinct names (docs/model.md §1.4).
HumanModels = Union[HumanModelName, str, List[Union[HumanModelName, str]]]


@dataclass
class HumanConfig(_Model):
    """The human model the robot holds (docs/model.md §3). ``None``: the server's default.

    ``model`` is one family (``"features"``, ``"idm"``) or a list of distinct
    families, e.g. ``["features", "idm"]``: Φ then holds every grid point once per
    family, model-major (docs/model.md §1.4), and the estimate's ``models`` is each
    family's posterior mass. The server echoes the form it was given.
    """

    rationality: Optional[float] = None
    actions: Optional[ActionGrid] = None
    model: Optional[HumanModels] = None
    weights: Optional[FeatureWeights] = None
    desired_velocity: Optional[float] = None
    desired_headway: Optional[float] = None
    min_gap: Optional[float] = None
    time_gap: Optional[float] = None
    a_max: Optional[float] = None
    b: Optional[float] = None
    delta: Optional[float] = None
    b_max: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def model_names(self) -> Optional[List[str]]:
        """``model`` as a list of names (a single name is a list of one); ``None``
        when it is left to the server's default."""
        if self.model is None:
            return None
        names = [self.model] if isinstance(self.model, (str, enum.Enum)) else list(self.model)
        return [n.value if isinstance(n, enum.Enum) else str(n) for n in names]


@dataclass
class SpeedBand(_Model):
    """A band of robot speeds, m/s (docs/model.md §5.4): a plan may not take the
    robot above ``max`` while raising its speed, nor below ``min`` while lowering it.
    ``None``: the server's default (``min`` 0; ``max`` none, i.e. no upper bound)."""

    min: Optional[float] = None
    max: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def contains(self, v: float, tol: float = 1e-9) -> bool:
        """Whether speed ``v`` lies in the band (within ``tol``); a ``None`` edge
        is the server's default (0 below, none above)."""
        lo = 0.0 if self.min is None else self.min
        return v >= lo - tol and (self.max is None or v <= self.max + tol)


@dataclass
class RobotConfig(_Model):
    """The robot's action grid U^R and the speed band plans keep it in."""

    actions: Optional[ActionGrid] = None
    speed: Optional[SpeedBand] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class BackgroundConfig(_Model):
    """IDM parameters the server uses for background vehicles (docs/model.md §2.4)."""

    a_max: Optional[float] = None
    b: Optional[float] = None
    v0: Optional[float] = None
    time_gap: Optional[float] = None
    min_gap: Optional[float] = None
    delta: Optional[float] = None
    b_max: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class BeliefConfig(_Model):
    """``prior`` is ``"uniform"`` or |Φ| non-negative weights; ``mixing`` is ε ∈ [0, 1)."""

    prior: Optional[Union[str, List[float]]] = None
    mixing: Optional[float] = None
    evidence: Optional[Union[EvidenceCounting, str]] = None
    level: Optional[float] = None
    fit_window: Optional[int] = None
    fit_alarm: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class SessionConfig(_Model):
    """Body of ``POST /v1/sessions``; every field but ``parameters`` has a default."""

    parameters: List[ParameterGrid]
    dt: Optional[float] = None
    human: Optional[HumanConfig] = None
    robot: Optional[RobotConfig] = None
    background: Optional[BackgroundConfig] = None
    belief: Optional[BeliefConfig] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


# ---------------------------------------------------------------------------
# States and observations
# ---------------------------------------------------------------------------


@dataclass
class VehicleState(_Model):
    """One vehicle: ``x`` is the front-bumper position (m), ``v`` ≥ 0 (m/s)."""

    id: str
    role: Union[VehicleRole, str]
    lane: int
    x: float
    v: float
    length: Optional[float] = None


@dataclass
class TrafficState(_Model):
    """A state: exactly one robot, one human, any background vehicles."""

    vehicles: List[VehicleState]

    def by_role(self, role: Union[VehicleRole, str]) -> VehicleState:
        """The first vehicle of ``role`` (there is exactly one robot and one human)."""
        role = VehicleRole(role)
        for v in self.vehicles:
            if v.role == role:
                return v
        raise KeyError(role)


@dataclass
class Observation(_Model):
    """One step: the state before it, the robot's and the human's accelerations (m/s²)."""

    step: int
    state: TrafficState
    robot_action: float
    human_action: float


@dataclass
class Estimate(_Model):
    """Point estimates: ``map`` (most likely grid point) and ``mean``, by parameter name;
    ``models`` (each listed family's posterior mass, summing to 1) and ``map_model``
    (the family of the MAP hypothesis), docs/model.md §4.3.

    ``models`` and ``map_model`` are ``None`` in answers of servers older than the
    several-models change, which did not send them.
    """

    map: Dict[str, float]
    mean: Dict[str, float]
    models: Optional[Dict[str, float]] = None
    map_model: Optional[Union[HumanModelName, str]] = None
    #: The credible level of ``intervals`` (docs/model.md §4.4).
    level: Optional[float] = None
    #: Per parameter ``{"lower": .., "upper": ..}``, in whole grid cells.
    intervals: Optional[Dict[str, Dict[str, float]]] = None
    #: Per parameter, the marginal's standard deviation.
    sd: Optional[Dict[str, float]] = None
    #: The model-fit test: ``{window, observations, p_value?, flagged, out_of_grid}``
    #: (docs/model.md §4.5).
    fit: Optional[Dict[str, Any]] = None
    #: ``{correlation, weight}``: how much the next observation counts (§4.6).
    evidence: Optional[Dict[str, float]] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def interval(self, name: str) -> Optional[Tuple[float, float]]:
        """The credible interval of parameter ``name`` as ``(lower, upper)``."""
        if not self.intervals or name not in self.intervals:
            return None
        i = self.intervals[name]
        return (float(i["lower"]), float(i["upper"]))

    @property
    def misfit(self) -> bool:
        """Whether the model-fit test flags this human (docs/model.md §4.5)."""
        return bool(self.fit and self.fit.get("flagged"))


@dataclass
class ObservationResponse(_Model):
    """Answer to an observation; ``applied`` is 0 for a replayed retry."""

    step: int
    belief: List[float]
    estimate: Estimate
    entropy: float
    jsd_step: float
    applied: Optional[int] = None
    #: Accepted but named: ``[{"field", "message"}]``, e.g. a human action outside
    #: the human action grid.
    warnings: Optional[List[Dict[str, str]]] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class SessionView(_Model):
    """``GET /v1/sessions/{id}`` (and the 201 of a create)."""

    id: str
    config: SessionConfig
    steps: int
    belief: List[float]
    estimate: Estimate
    entropy: float
    last_step: Optional[int] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class SessionListItem(_Model):
    """One session of a listing (``GET /v1/sessions``)."""

    id: str
    created: str
    steps: int
    expires_at: str
    last_step: Optional[int] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class SessionList(_Model):
    """A page of the caller's sessions, newest first; ``next_cursor`` is ``None``
    on the last page."""

    sessions: List[SessionListItem]
    next_cursor: Optional[str] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


# ---------------------------------------------------------------------------
# Planning
# ---------------------------------------------------------------------------


@dataclass
class FeatureTarget(_Model):
    """Quadratic target: adds ``−weight·(feature − target)²`` per step."""

    target: float
    weight: float


@dataclass
class PlanRequest(_Model):
    """Body of ``POST /v1/sessions/{id}/plan`` (docs/model.md §5–6)."""

    mode: Union[PlanMode, str]
    state: TrafficState
    horizon: Optional[int] = None
    hold: Optional[int] = None
    solver: Optional[Union[Solver, str]] = None
    safety_weight: Optional[float] = None
    information: Optional[Union[Information, str]] = None
    objective: Optional[Dict[str, FeatureTarget]] = None
    estimate: Optional[Union[EstimateKind, str]] = None
    #: This plan's robot speed band (replaces the session's ``robot.speed`` for this
    #: plan only). A plan that cannot keep it is refused: 422, problem type
    #: ``urn:coax:problem:no-feasible-plan``.
    robot_speed: Optional[SpeedBand] = None


@dataclass
class PlanStats(_Model):
    solver: Union[Solver, str]
    nodes: int
    micros: int
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class PlanResponse(_Model):
    """A plan: ``action`` (= ``actions[0]``) is what to apply now, m/s²."""

    actions: List[float]
    action: float
    value: float
    predicted: List[TrafficState] = field(default_factory=list)
    stats: Optional[PlanStats] = None
    info_gain: Optional[float] = None
    safety_cost: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


# ---------------------------------------------------------------------------
# Events (``GET /v1/sessions/{id}/events``)
# ---------------------------------------------------------------------------


@dataclass
class ObservationEvent(_Model):
    """An applied observation and the belief after it (event ``observation``)."""

    step: int
    state: TrafficState
    robot_action: float
    human_action: float
    belief: List[float]
    estimate: Estimate
    entropy: float
    jsd_step: float
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class PlanEvent(_Model):
    """A plan answered (event ``plan``): the request's mode and state, and the answer."""

    mode: Union[PlanMode, str]
    state: TrafficState
    actions: List[float]
    action: float
    value: float
    safety_cost: float
    predicted: List[TrafficState] = field(default_factory=list)
    stats: Optional[PlanStats] = None
    info_gain: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class LaggedEvent(_Model):
    """The reader fell behind (event ``lagged``, no id): ``skipped`` events were
    dropped for it (0: unknown how many)."""

    skipped: int
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class EndEvent(_Model):
    """The session is gone (event ``end``); the stream ends after it."""

    reason: Union[EndReason, str]
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


# ---------------------------------------------------------------------------
# Operations and errors
# ---------------------------------------------------------------------------


@dataclass
class Health(_Model):
    status: str
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass
class FieldError(_Model):
    field: str
    message: str


@dataclass
class Problem(_Model):
    """An RFC 9457 problem document (``application/problem+json``)."""

    type: str = "about:blank"
    title: str = ""
    status: int = 0
    detail: str = ""
    errors: List[FieldError] = field(default_factory=list)
    extra: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
