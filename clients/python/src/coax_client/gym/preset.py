"""The session config that makes Coax's ``idm`` family highway-env's ``IDMVehicle``.

Built from the installed highway-env's own constants at run time (the class, or an
instance whose ``randomize_behavior`` drew its own ``DELTA``), never from copied
numbers. highway-env's IDM (``IDMVehicle.acceleration``) against Coax's
(docs/model.md §2.4, §3.2):

| highway-env              | Coax                 |
| ------------------------ | -------------------- |
| ``COMFORT_ACC_MAX``      | ``a_max``            |
| ``-COMFORT_ACC_MIN``     | ``b``                |
| ``DISTANCE_WANTED``      | ``min_gap``          |
| ``TIME_WANTED``          | ``time_gap``         |
| ``DELTA``                | ``delta``            |
| ``ACC_MAX`` (its clip)   | ``b_max``            |
| ``target_speed``         | ``desired_velocity`` |

with the gaps sent centre to centre (``gaps="centre"``, coax_client/gym/state.py).
The human action grid spans highway-env's reachable accelerations, −``ACC_MAX`` …
``COMFORT_ACC_MAX`` (−6 … 3 m/s² in highway-env 1.x; Coax's default −4 … 2 does not).
What is left different: Coax clips the dynamic part of s* at 0 (highway-env does not:
it matters only when the leader pulls away faster than about vT·2√(ab)/v, 11.6 m/s
at 25 m/s); highway-env clips ``target_speed`` to the lane's speed limit (30 m/s on
``highway-v0``), so a target above it is identified as the limit; during a MOBIL
lane change highway-env takes the lower of the two lanes' IDM accelerations (the
wrapper does not send those steps); highway-env integrates position with the speed
before the step (Euler), Coax ballistically (½·a·dt² apart per step, for the
planner's predictions only).
"""

# highway-env is the optional `[gym]` extra, untyped: mypy may run without it.
# mypy: disable-error-code="import-not-found, import-untyped"

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Union

from ..models import (
    ActionGrid,
    BackgroundConfig,
    HumanConfig,
    HumanModelName,
    ParameterGrid,
    RobotConfig,
    SessionConfig,
)

# The step of the human action grid, m/s² (Coax's default grid has the same).
ACTION_STEP = 0.25


@dataclass(frozen=True)
class Preset:
    """A session config and the gap convention its numbers assume."""

    config: SessionConfig
    gaps: str


def idm_vehicle_class() -> Any:
    from highway_env.vehicle.behavior import IDMVehicle
    return IDMVehicle


def highway_idm(
    vehicle: Optional[Any] = None,
    *,
    parameters: Optional[Sequence[ParameterGrid]] = None,
    models: Sequence[Union[HumanModelName, str]] = (HumanModelName.FEATURES, HumanModelName.IDM),
    background_v0: Optional[float] = None,
    robot: Optional[RobotConfig] = None,
    dt: Optional[float] = None,
    rationality: Optional[float] = None,
) -> Preset:
    """The preset for highway-env's ``IDMVehicle`` (or ``vehicle``: an IDMVehicle
    subclass or instance, whose constants win).

    ``parameters``: the grids to estimate (default ``desired_velocity`` 15 … 35 m/s,
    21 values); ``models``: the families compared (default ``features`` and ``idm``,
    so that the posterior says which one the driver is); ``background_v0``: the one
    target speed Coax gives every background vehicle (default the middle of
    highway-env's ``Vehicle.DEFAULT_INITIAL_SPEEDS``, which highway-env's traffic
    keeps as its target speeds); ``dt``: the env's step (the wrapper fills it in).
    """
    source: Any = vehicle if vehicle is not None else idm_vehicle_class()
    a_max = float(source.COMFORT_ACC_MAX)
    b = -float(source.COMFORT_ACC_MIN)
    s0 = float(source.DISTANCE_WANTED)
    t = float(source.TIME_WANTED)
    delta = float(source.DELTA)
    clip = float(source.ACC_MAX)
    low, high = -clip, a_max
    count = int(math.ceil((high - low) / ACTION_STEP - 1e-9)) + 1
    actions = ActionGrid(low, low + (count - 1) * ACTION_STEP, count)
    if background_v0 is None:
        from highway_env.vehicle.kinematics import Vehicle
        background_v0 = float(sum(Vehicle.DEFAULT_INITIAL_SPEEDS)) / len(Vehicle.DEFAULT_INITIAL_SPEEDS)
    grids = list(parameters) if parameters is not None else [ParameterGrid("desired_velocity", 15.0, 35.0, 21)]
    human = HumanConfig(
        rationality=rationality,
        actions=actions,
        model=[str(getattr(m, "value", m)) for m in models],
        min_gap=s0,
        time_gap=t,
        a_max=a_max,
        b=b,
        delta=delta,
        b_max=clip,
    )
    background = BackgroundConfig(a_max=a_max, b=b, v0=background_v0, time_gap=t, min_gap=s0, delta=delta,
                                  b_max=clip)
    return Preset(SessionConfig(parameters=grids, dt=dt, human=human, robot=robot, background=background),
                  gaps="centre")
