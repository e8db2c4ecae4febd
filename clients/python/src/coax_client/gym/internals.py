"""Every read or write of highway-env's internals (``env.unwrapped``), in one place.

highway-env's public gymnasium API hands the agent an observation array and takes an
action; what Coax needs is underneath: the road's vehicles with their lane, position
and speed, the acceleration each vehicle actually applied in the last step, the
watched human's IDM constants and target speed, and the continuous action's
acceleration range. highway-env documents none of these as API, so a release that
renames one breaks only this module (tested against the installed release by
tests/test_gym.py). Names used, all of highway-env 1.x:

- ``env.unwrapped.road.vehicles``, ``env.unwrapped.vehicle`` (the ego);
- ``vehicle.position`` (its centre, m), ``vehicle.speed``, ``vehicle.lane``,
  ``vehicle.lane_index`` (``(from, to, id)``), ``vehicle.target_lane_index``,
  ``vehicle.action["acceleration"]`` (after ``step``: the acceleration applied over
  it, after highway-env's own clipping), ``vehicle.crashed``, ``vehicle.LENGTH``;
- IDMVehicle's ``target_speed``, ``enable_lane_change`` and its class constants;
- ``env.unwrapped.action_type`` (``ContinuousAction``: ``acceleration_range``,
  ``longitudinal``, ``lateral``) and ``env.unwrapped.config`` (frequencies).
"""

# highway-env is the optional `[gym]` extra, untyped: mypy may run without it.
# mypy: disable-error-code="import-not-found, import-untyped"

from __future__ import annotations

from typing import Any, List, Optional, Tuple


def unwrapped(env: Any) -> Any:
    """The highway-env ``AbstractEnv`` under any gymnasium wrappers."""
    return getattr(env, "unwrapped", env)


def ego(env: Any) -> Any:
    """The controlled vehicle (the Coax robot)."""
    return unwrapped(env).vehicle


def vehicles(env: Any) -> List[Any]:
    """Every vehicle on the road, the ego included."""
    return list(unwrapped(env).road.vehicles)


def step_length(env: Any) -> float:
    """Seconds per ``env.step``: 1 / ``policy_frequency``, which must equal
    ``simulation_frequency`` so that one ``env.step`` is one simulation step (else the
    human's acceleration changes between Coax's observations unseen)."""
    config = unwrapped(env).config
    sim, policy = config["simulation_frequency"], config["policy_frequency"]
    if sim != policy:
        raise ValueError(
            f"env config: policy_frequency ({policy}) must equal simulation_frequency ({sim}), "
            "so that every env.step is one simulation step Coax observes")
    return 1.0 / float(sim)


def acceleration_range(env: Any) -> Tuple[float, float]:
    """The ego's ``ContinuousAction`` acceleration range (m/s²), the interval that the
    action's first component's [−1, 1] is mapped onto linearly."""
    action_type = unwrapped(env).action_type
    if not hasattr(action_type, "acceleration_range") or not getattr(action_type, "longitudinal", False):
        raise ValueError(
            "env config: the action must be {'type': 'ContinuousAction', 'longitudinal': True}"
            f" (got {type(action_type).__name__})")
    low, high = action_type.acceleration_range
    return float(low), float(high)


def action_size(env: Any) -> int:
    """Components of the continuous action: 1 (throttle) or 2 (throttle, steering)."""
    return 2 if getattr(unwrapped(env).action_type, "lateral", False) else 1


def lane_id(vehicle: Any) -> int:
    """The lane number (the third item of highway-env's ``lane_index``)."""
    return int(vehicle.lane_index[2])


def centre(vehicle: Any) -> float:
    """Longitudinal coordinate of the vehicle's centre along its lane, m: what
    highway-env's ``lane_distance_to`` subtracts, so differences of it are
    highway-env's IDM gap."""
    return float(vehicle.lane.local_coordinates(vehicle.position)[0])


def length(vehicle: Any) -> float:
    return float(vehicle.LENGTH)


def speed(vehicle: Any) -> float:
    return float(vehicle.speed)


def applied_acceleration(vehicle: Any) -> float:
    """The acceleration the vehicle applied in the last simulation step (m/s²)."""
    return float(vehicle.action["acceleration"])


def crashed(vehicle: Any) -> bool:
    return bool(vehicle.crashed)


def changing_lane(vehicle: Any) -> bool:
    """True while a controlled vehicle (an IDMVehicle) is moving to another lane."""
    target = getattr(vehicle, "target_lane_index", None)
    return target is not None and tuple(target) != tuple(vehicle.lane_index)


def set_lane_changes(vehicle: Any, enabled: bool) -> None:
    """Turn MOBIL lane changes of an IDMVehicle on or off."""
    vehicle.enable_lane_change = enabled


def target_speed(vehicle: Any) -> float:
    """The speed an IDMVehicle's IDM drives towards: its ``target_speed``, clipped to
    its lane's speed limit as ``IDMVehicle.acceleration`` does (m/s)."""
    v0 = float(vehicle.target_speed)
    limit = getattr(vehicle.lane, "speed_limit", None)
    return min(v0, float(limit)) if limit is not None else v0


def leader(env: Any, vehicle: Any) -> Optional[Any]:
    """The vehicle highway-env's IDM follows: the nearest one ahead that is on the
    vehicle's lane, where "on" has a 1 m margin beyond the lane's edges (so a vehicle
    changing lanes can be on two)."""
    return unwrapped(env).road.neighbour_vehicles(vehicle, vehicle.lane_index)[0]


def follower(env: Any, vehicle: Any) -> Optional[Any]:
    """The vehicle right behind ``vehicle`` in its lane, if any."""
    return unwrapped(env).road.neighbour_vehicles(vehicle, vehicle.lane_index)[1]


def add_follower(env: Any, *, gap: float, speed: float, target_speed: float,
                 enable_lane_change: bool = True, vehicle_class: Any = None) -> Any:
    """Put an IDMVehicle (or ``vehicle_class``) in the ego's lane, ``gap`` m bumper to
    bumper behind it, at ``speed`` m/s, driving towards ``target_speed``; returns it."""
    if vehicle_class is None:
        from highway_env.vehicle.behavior import IDMVehicle
        vehicle_class = IDMVehicle
    env_u = unwrapped(env)
    me = env_u.vehicle
    lane = me.lane
    s = lane.local_coordinates(me.position)[0] - gap - (me.LENGTH + vehicle_class.LENGTH) / 2
    human = vehicle_class(env_u.road, lane.position(s, 0.0), heading=lane.heading_at(s), speed=speed,
                          target_lane_index=me.lane_index, target_speed=target_speed,
                          enable_lane_change=enable_lane_change)
    env_u.road.vehicles.append(human)
    return human
