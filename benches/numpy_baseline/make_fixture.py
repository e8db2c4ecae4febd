"""Writes fixtures/server.json: tiny probe instances with a Coax server's `exhaustive`
answers, for test_exhaustive.py (which then needs no server).

    python3 make_fixture.py target/release/coax

The instances cover what tests/data/probe.json does not: the safety cost with λ > 0,
background vehicles in the human's lane, both model families in one belief, the
entropy measure, a speed band that binds, plans that overlap, a request with no
feasible plan, and rollouts whose evidence the session tempers (η < 1). Each belief
comes from passive observations posted to the server.
"""

from __future__ import annotations

import json
import pathlib
import sys

import exhaustive as ex
import reference
from coax_server import Server

HERE = pathlib.Path(__file__).resolve().parent


def car(i: str, role: str, lane: int, x: float, v: float, length: float = 5.0) -> dict:
    return {"id": i, "role": role, "lane": lane, "x": x, "v": v, "length": length}


CASES = [
    {
        "name": "features, λ = 1, a background car tailgating the human, mixing",
        "config": {
            "dt": 0.1,
            "parameters": [{"name": "desired_velocity", "min": 10, "max": 34, "count": 5}],
            "human": {"actions": {"min": -4, "max": 2, "count": 9}},
            "robot": {"actions": {"min": -3, "max": 2, "count": 3}},
            "belief": {"mixing": 0.05},
        },
        "vehicles": [
            car("av", "robot", 0, 130.0, 20.0),
            car("h", "human", 0, 100.0, 21.0),
            car("b1", "background", 0, 80.0, 23.0),
            car("b2", "background", 1, 110.0, 22.0, 4.5),
        ],
        "observed": 8,
        "plan": {"horizon": 2, "hold": 4, "safety_weight": 1.0, "information": "jsd"},
    },
    {
        "name": "features + idm over time_gap, entropy measure, a speed band that binds",
        "config": {
            "dt": 0.1,
            "parameters": [{"name": "time_gap", "min": 0.5, "max": 2.5, "count": 3}],
            "human": {"model": ["features", "idm"], "rationality": 2.0,
                      "actions": {"min": -4, "max": 2, "count": 13}},
            "robot": {"actions": {"min": -3, "max": 2, "count": 4}, "speed": {"min": 19.0, "max": 20.5}},
        },
        "vehicles": [
            car("av", "robot", 0, 140.0, 20.0),
            car("h", "human", 0, 100.0, 20.0),
            car("b1", "background", 1, 90.0, 22.0),
        ],
        "observed": 10,
        "plan": {"horizon": 2, "hold": 5, "safety_weight": 0.5, "information": "entropy"},
    },
    {
        "name": "idm over desired_velocity × min_gap, a close human: braking hard overlaps",
        "config": {
            "dt": 0.1,
            "parameters": [
                {"name": "desired_velocity", "min": 15, "max": 35, "count": 3},
                {"name": "min_gap", "min": 1, "max": 4, "count": 2},
            ],
            "human": {"model": "idm", "actions": {"min": -4, "max": 2, "count": 7}},
            "robot": {"actions": {"min": -8, "max": 2, "count": 3}},
        },
        "vehicles": [
            car("av", "robot", 0, 108.0, 18.0),
            car("h", "human", 0, 100.0, 24.0),
        ],
        "observed": 5,
        "plan": {"horizon": 3, "hold": 3, "safety_weight": 1.0, "information": "jsd"},
    },
    {
        "name": "no feasible plan: the robot brakes in front of a human closing fast",
        "config": {
            "dt": 0.1,
            "parameters": [{"name": "desired_velocity", "min": 20, "max": 30, "count": 3}],
            "human": {"actions": {"min": -1, "max": 1, "count": 3}},
            "robot": {"actions": {"min": -9, "max": -8, "count": 2}},
        },
        "vehicles": [
            car("av", "robot", 0, 106.0, 10.0),
            car("h", "human", 0, 100.0, 25.0),
        ],
        "observed": 0,
        "plan": {"horizon": 2, "hold": 3, "safety_weight": 1.0, "information": "jsd"},
    },
    {
        "name": "features, 100 observations: the rollouts count evidence at the session's η < 1",
        "config": {
            "dt": 0.1,
            "parameters": [{"name": "desired_velocity", "min": 10, "max": 34, "count": 5}],
            "human": {"actions": {"min": -4, "max": 2, "count": 9}},
            "robot": {"actions": {"min": -3, "max": 2, "count": 3}},
            "belief": {"mixing": 0.1},
        },
        "vehicles": [
            car("av", "robot", 0, 150.0, 20.0),
            car("h", "human", 0, 100.0, 20.0),
            car("b1", "background", 1, 60.0, 22.0),
        ],
        "observed": 100,
        "plan": {"horizon": 2, "hold": 5, "safety_weight": 1.0, "information": "jsd"},
    },
]


def borderline(u: float, what: str) -> dict:
    """One constant plan (U^R = {u}) at the edge of feasibility: with a human closing in,
    the φ* that follow closest (small time_gap) overlap first as u brakes harder, and
    the prior gives them masses below and above the feasibility threshold 10⁻³."""
    return {
        "name": f"features over time_gap, the constant plan {u}: {what}",
        "config": {
            "dt": 0.1,
            "parameters": [{"name": "time_gap", "min": 0.2, "max": 3.0, "count": 8}],
            "human": {"actions": {"min": -9, "max": 2, "count": 23}},
            "robot": {"actions": {"min": u, "max": u, "count": 1}},
            "belief": {"prior": [5e-4, 0.03, 0.1, 0.2, 0.2, 0.2, 0.2, 0.0695]},
        },
        "vehicles": [car("av", "robot", 0, 110.0, 18.0), car("h", "human", 0, 100.0, 24.0)],
        "observed": 0,
        "plan": {"horizon": 2, "hold": 10, "safety_weight": 1.0, "information": "jsd"},
    }


CASES += [
    borderline(-5.0, "only the φ* of mass 5·10⁻⁴ overlaps, which does not make it infeasible"),
    borderline(-5.25, "the φ* of mass 0.03 overlaps too: infeasible"),
]


def build(server: Server, case: dict) -> dict:
    """The case's session on `server`, observed, and the server's exhaustive answer."""
    created = server.ok("POST", "/v1/sessions", case["config"])
    session = f"/v1/sessions/{created['id']}"
    config = server.ok("GET", session)["config"]
    vehicles = case["vehicles"]
    if case["observed"]:
        background = dict(ex.BACKGROUND_DEFAULTS, **config["background"])
        observations, vehicles = reference.passive_observations(
            vehicles, config["dt"], background, steps=case["observed"]
        )
        server.ok("POST", f"{session}/observations", {"observations": observations})
    view = server.ok("GET", session)
    reference.check_hypotheses(view["config"], view["hypotheses"])
    plan = dict(case["plan"], mode="probe", solver="exhaustive", state={"vehicles": vehicles})
    status, answer = server.call("POST", f"{session}/plan", plan)
    if status == 200:
        expected = {k: answer[k] for k in ("actions", "value", "info_gain", "safety_cost")}
    else:
        expected = {"status": status, "type": answer.get("type")}
    return {
        "name": case["name"],
        **reference.session_fields(view),
        "state": plan["state"],
        **case["plan"],
        "server": expected,
    }


def main(argv: list[str]) -> int:
    binary = argv[1] if len(argv) > 1 else "target/release/coax"
    with Server(binary) as server:
        instances = [build(server, case) for case in CASES]
    out = HERE / "fixtures" / "server.json"
    out.parent.mkdir(exist_ok=True)
    about = (f"Coax's exhaustive answers from {pathlib.Path(binary).name}; "
             "regenerate with benches/numpy_baseline/make_fixture.py BINARY")
    out.write_text(json.dumps({"about": about, "instances": instances}, indent=1) + "\n")
    for i in instances:
        print(i["name"], "->", i["server"])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
