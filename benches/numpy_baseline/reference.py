"""The planner benches' reference instance, built through the HTTP API.

benches/common/mod.rs builds it in-process: a session over desired_velocity 0…36
(30 values, every other field at its default), scenario 1's following state (robot
50 m ahead of the human in lane 0, both at 20 m/s, three background cars at 22 m/s
in lane 1), and 5 s of passive observation of an IDM human with v0 = 25 while the
robot holds its speed. Here the same observations are posted to a server, and the
instance the numpy port needs is read back from it: the session's effective config,
its belief and Φ.
"""

from __future__ import annotations

import numpy as np

import exhaustive as ex
from coax_server import Server

PASSIVE_STEPS = 50  # 5 s of dt = 0.1 s
TRUTH = dict(ex.BACKGROUND_DEFAULTS, v0=25.0)  # the observed human's IDM


def planner_vehicles() -> list[dict]:
    """benches/common/mod.rs `planner_cars`, as wire vehicles."""
    cars = [
        ("av", "robot", 0, 150.0, 20.0),
        ("human", "human", 0, 100.0, 20.0),
        ("b1", "background", 1, 60.0, 22.0),
        ("b2", "background", 1, 130.0, 22.0),
        ("b3", "background", 1, 180.0, 22.0),
    ]
    return [
        {"id": i, "role": role, "lane": lane, "x": x, "v": v, "length": 5.0}
        for i, role, lane, x, v in cars
    ]


def passive_observations(vehicles: list[dict], dt: float, background: dict, steps: int = PASSIVE_STEPS):
    """The observations of `after_passive_observation`, and the state they end in.

    Uses the port's own dynamics: the same arithmetic as the server's, so the floats
    sent are the ones the Rust bench computes.
    """
    road, x, v = ex.road_and_state({"vehicles": vehicles})
    h, r = road.human, road.robot
    observations = []
    for step in range(steps):
        leader, has_leader = ex.leaders(road, x)
        gap = ex.gaps(road, x, leader)
        j = leader[0, h]
        a_h = float(ex.idm_acceleration(TRUTH, v[0, h], gap[0, h], v[0, j], has_leader[0, h]))
        observations.append({
            "step": step,
            "state": {"vehicles": with_positions(vehicles, x, v)},
            "robot_action": 0.0,
            "human_action": a_h,
        })
        accel = ex.background_accelerations(road, background, v, gap, leader, has_leader)
        accel[0, r] = 0.0
        accel[0, h] = a_h
        x, v = ex.ballistic(x, v, accel, dt)
    return observations, with_positions(vehicles, x, v)


def with_positions(vehicles: list[dict], x: np.ndarray, v: np.ndarray) -> list[dict]:
    """`vehicles` moved to the positions and speeds of the one rollout in x, v."""
    return [dict(veh, x=float(x[0, i]), v=float(v[0, i])) for i, veh in enumerate(vehicles)]


def reference_instance(server: Server, horizon: int, hold: int = 10) -> tuple[dict, dict, str]:
    """Creates the session on `server` and observes it; returns the numpy instance,
    the exhaustive plan request and the session's plan path."""
    created = server.ok("POST", "/v1/sessions", {
        "dt": 0.1,
        "parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 30}],
    })
    session = f"/v1/sessions/{created['id']}"
    view = server.ok("GET", session)
    config = view["config"]
    observations, state = passive_observations(
        planner_vehicles(), config["dt"], dict(ex.BACKGROUND_DEFAULTS, **config["background"])
    )
    server.ok("POST", f"{session}/observations", {"observations": observations})
    view = server.ok("GET", session)
    check_hypotheses(config, view["hypotheses"])
    plan = {
        "mode": "probe",
        "state": {"vehicles": state},
        "horizon": horizon,
        "hold": hold,
        "solver": "exhaustive",
        "safety_weight": 1.0,
        "information": "jsd",
    }
    instance = {
        **session_fields(view),
        "state": plan["state"],
        "horizon": horizon,
        "hold": hold,
        "safety_weight": 1.0,
        "information": "jsd",
    }
    return instance, plan, f"{session}/plan"


def session_fields(view: dict) -> dict:
    """What an instance takes from a session's view (`GET /v1/sessions/{id}`): its
    config, its belief (the prior) and the η its rollouts count evidence with (§4.6)."""
    return {
        "config": view["config"],
        "belief": view["belief"],
        "evidence_weight": view["estimate"]["evidence"]["weight"],
    }


def check_hypotheses(config: dict, listed: list[dict]) -> None:
    """The port's Φ must be the server's, in the same order (docs/model.md §1.3-1.4)."""
    phi = ex.hypotheses(config)
    assert len(phi) == len(listed), (len(phi), len(listed))
    for i, hyp in enumerate(listed):
        assert ex.FAMILIES[hyp["model"]] == phi.family[i], i
        for name, value in hyp["values"].items():
            assert phi.fields[name][i] == value, (i, name, phi.fields[name][i], value)
