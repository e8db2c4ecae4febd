"""Holds the numpy port to Coax's numbers, so the baseline cannot silently drift:

- tests/data/probe.json, the independent vectors tests/planner.rs checks the server
  against (every plan's info_gain to 1e-9, and the best plan);
- fixtures/server.json, tiny instances with a Coax server's `exhaustive` answers
  (make_fixture.py): value, info_gain and safety_cost to 1e-9 relative, and the plan.

    python3 -m pytest benches/numpy_baseline -q
"""

from __future__ import annotations

import json
import pathlib
import sys

import numpy as np
import pytest

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import exhaustive as ex  # noqa: E402
import work  # noqa: E402

TOLERANCE = 1e-9
PROBE_VECTORS = json.loads((HERE.parents[1] / "tests" / "data" / "probe.json").read_text())["instances"]
SERVER = json.loads((HERE / "fixtures" / "server.json").read_text())["instances"]
SEARCHES = [ex.exhaustive, ex.exhaustive_batched]


def vector_instance(obj: dict) -> ex.Instance:
    # The vectors' objective is the information alone (tests/planner.rs: λ = 0).
    return ex.instance(dict(obj, safety_weight=0.0))


def action_indices(inst: ex.Instance, plan: str) -> list[int]:
    return [int(np.argmin(np.abs(inst.robot_actions - float(u)))) for u in plan.split(",")]


def close(a: float, b: float) -> bool:
    return abs(a - b) <= TOLERANCE * max(1.0, abs(a), abs(b))


@pytest.mark.parametrize("i", range(len(PROBE_VECTORS)))
def test_every_plan_of_the_probe_vectors_has_the_independent_info_gain(i):
    obj = PROBE_VECTORS[i]
    inst = vector_instance(obj)
    for plan, want in obj["info_gain_by_plan"].items():
        e = ex.evaluate(inst, action_indices(inst, plan))
        assert e.feasible, plan
        assert abs(e.info_gain - want) <= TOLERANCE, (plan, e.info_gain, want)


@pytest.mark.parametrize("search", SEARCHES)
@pytest.mark.parametrize("i", range(len(PROBE_VECTORS)))
def test_both_searches_find_the_best_plan_of_the_probe_vectors(i, search):
    obj = PROBE_VECTORS[i]
    best = search(vector_instance(obj))
    assert best.actions == obj["best"]["actions"]
    assert abs(best.evaluation.info_gain - obj["best"]["info_gain"]) <= TOLERANCE


@pytest.mark.parametrize("search", SEARCHES)
@pytest.mark.parametrize("i", range(len(SERVER)), ids=[c["name"] for c in SERVER])
def test_both_searches_return_the_servers_exhaustive_answer(i, search):
    obj = SERVER[i]
    want = obj["server"]
    inst = ex.instance(obj)
    if "status" in want:
        assert want["type"] == "urn:coax:problem:no-feasible-plan"
        with pytest.raises(ex.NoFeasiblePlan):
            search(inst)
        return
    best = search(inst)
    assert best.actions == want["actions"]
    e = best.evaluation
    for got, expected in [(e.value, want["value"]), (e.info_gain, want["info_gain"]),
                          (e.safety_cost, want["safety_cost"])]:
        assert close(got, expected), (got, expected)


def test_the_fixture_exercises_infeasible_plans_and_the_safety_cost():
    # So that the server cases keep testing the feasibility rules and λ.
    feasible = [ex.exhaustive(ex.instance(o)).feasible_sequences for o in SERVER if "value" in o["server"]]
    sizes = [len(ex.instance(o).robot_actions) ** o["horizon"] for o in SERVER if "value" in o["server"]]
    assert any(f < n for f, n in zip(feasible, sizes))
    assert any(o["server"].get("safety_cost", 0) > 0 for o in SERVER)


def test_the_fixture_exercises_tempered_rollouts():
    # A session's rollouts weigh their evidence by its η (§4.6); the port must too,
    # on an instance whose plan carries information.
    tempered = [o for o in SERVER if o.get("evidence_weight", 1.0) < 1.0 and "value" in o["server"]]
    assert tempered and all(o["server"]["info_gain"] > 1e-3 for o in tempered)


def test_the_leader_is_the_nearest_ahead_in_the_lane_and_the_first_listed_of_equals():
    road, x, _ = ex.road_and_state({"vehicles": [
        {"role": "robot", "lane": 0, "x": 100.0, "v": 20.0},
        {"role": "human", "lane": 0, "x": 0.0, "v": 20.0},
        {"role": "background", "lane": 1, "x": 50.0, "v": 20.0},
        {"role": "background", "lane": 0, "x": 60.0, "v": 20.0},
        {"role": "background", "lane": 0, "x": 60.0, "v": 20.0},
    ]})
    leader, has = ex.leaders(road, x)
    assert has[0].tolist() == [False, True, False, True, True]
    assert leader[0, 1] == 3
    assert ex.gaps(road, x, leader)[0, 1] == 55.0


def test_a_vehicle_that_would_reverse_stops_inside_the_step():
    x, v = ex.ballistic(np.array(0.0), np.array(1.0), -20.0, 0.1)
    assert v == 0.0 and abs(x - 0.025) < 1e-15


def test_idm_does_not_accelerate_at_the_equilibrium_gap():
    p = ex.BACKGROUND_DEFAULTS
    s_e = (p["min_gap"] + 20.0 * p["time_gap"]) / np.sqrt(1 - (20.0 / p["v0"]) ** 4)
    assert abs(ex.idm_acceleration(p, 20.0, s_e, 20.0, True)) < 1e-12
    assert ex.idm_acceleration(p, 10.0, 0.0, 10.0, True) == -p["b_max"]


def test_coax_branches_are_the_distinct_response_histories():
    assert work.distinct_per_row(np.array([[3, 1, 3, 2], [5, 5, 5, 5]])).tolist() == [3, 1]
