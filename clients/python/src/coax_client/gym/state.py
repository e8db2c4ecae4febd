"""highway-env's road as a Coax state (docs/model.md §2.1–2.2).

highway-env places a vehicle by its centre, and its IDM measures the gap centre to
centre (``lane_distance_to``); Coax's ``x`` is the front bumper and its gap
``x_j − x_i − length_j`` is bumper to bumper. Two conventions:

- ``"centre"``: every vehicle is sent as a point at its highway-env centre (``x`` =
  the centre's coordinate along the lane, ``length`` 0). Coax's gap is then exactly
  highway-env's centre-to-centre distance, whatever the vehicles' lengths, so a
  session whose ``min_gap`` is highway-env's ``DISTANCE_WANTED`` (which highway-env
  itself defines as 5 m + ``LENGTH``, centre to centre) computes highway-env's IDM.
  The highway-env preset uses it. Coax's no-overlap rule (docs/model.md §5.3) then
  refuses only plans whose centres cross; its safety cost, with the preset's
  background ``min_gap`` of ``DISTANCE_WANTED``, keeps plans well clear of that.
- ``"bumper"``: the physical picture, ``x`` = centre + length/2 and ``length`` the
  vehicle's; Coax's gap is bumper to bumper (centre distance − (L_i + L_j)/2). For
  sessions with Coax's own conventions (its defaults, a ``features`` model).
"""

from __future__ import annotations

from typing import Any, List, Optional, Sequence

from ..models import TrafficState, VehicleState, VehicleRole
from . import internals

GAP_CONVENTIONS = ("centre", "bumper")


def vehicle_state(vehicle: Any, vid: str, role: VehicleRole, gaps: str) -> VehicleState:
    """One highway-env vehicle in Coax's terms (speeds below 0 are sent as 0)."""
    c, length = internals.centre(vehicle), internals.length(vehicle)
    if gaps == "centre":
        x, sent_length = c, 0.0
    elif gaps == "bumper":
        x, sent_length = c + length / 2.0, length
    else:
        raise ValueError(f"gaps: {gaps!r} is not one of {GAP_CONVENTIONS}")
    return VehicleState(vid, role, internals.lane_id(vehicle), x, max(0.0, internals.speed(vehicle)), sent_length)


def coax_state(robot: Any, human: Any, others: Sequence[Any], *, gaps: str, radius: float,
               max_vehicles: int, keep: Sequence[Any] = ()) -> TrafficState:
    """The robot (``"ego"``), the watched human (``"human"``), the vehicles of ``keep``
    (the ones highway-env's IDM follows, wherever they are), then the other background
    vehicles whose centre is within ``radius`` m of the robot's, nearest first, at most
    ``max_vehicles`` vehicles in all (the server's ``--max-vehicles``, default 64).
    Background ids are ``bg<index in others>``."""
    out: List[VehicleState] = [vehicle_state(robot, "ego", VehicleRole.ROBOT, gaps),
                               vehicle_state(human, "human", VehicleRole.HUMAN, gaps)]
    x0 = internals.centre(robot)
    kept = [v for v in keep if v is not None and v is not robot and v is not human]
    near = sorted(((0.0 if any(v is k for k in kept) else abs(internals.centre(v) - x0), i, v)
                   for i, v in enumerate(others) if v is not robot and v is not human),
                  key=lambda t: (t[0], t[1]))
    for distance, i, v in near:
        if len(out) >= max_vehicles:
            break
        if distance <= radius:
            out.append(vehicle_state(v, f"bg{i}", VehicleRole.BACKGROUND, gaps))
    return TrafficState(out)


def leader_id(state: TrafficState, vid: str) -> Optional[str]:
    """The id of ``vid``'s leader in ``state`` by docs/model.md §2.2 (same lane, the
    smallest x strictly ahead, the first listed on ties), or None."""
    me = next(v for v in state.vehicles if v.id == vid)
    best: Optional[VehicleState] = None
    for v in state.vehicles:
        if v.id != vid and v.lane == me.lane and v.x > me.x and (best is None or v.x < best.x):
            best = v
    return best.id if best is not None else None
