"""The wire models without a server: encoding, decoding, grids."""

import json

import pytest

from coax_client import (
    ApiError,
    FeatureTarget,
    HumanConfig,
    Observation,
    ParameterGrid,
    PlanRequest,
    PlanResponse,
    Problem,
    SessionConfig,
    SessionView,
    TrafficState,
    VehicleState,
)
from coax_client.client import _body_bytes


def two_car_state():
    return TrafficState([
        VehicleState("r", "robot", 0, 105.0, 20.0),
        VehicleState("h", "human", 0, 0.0, 20.0, length=4.5),
    ])


def test_optional_fields_left_at_none_are_omitted_so_server_defaults_apply():
    config = SessionConfig(parameters=[ParameterGrid("desired_velocity", 0, 36, 30)],
                           human=HumanConfig(rationality=2.0))
    assert config.to_dict() == {
        "parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 30}],
        "human": {"rationality": 2.0},
    }


def test_vehicle_length_is_sent_only_when_given():
    d = two_car_state().to_dict()
    assert "length" not in d["vehicles"][0]
    assert d["vehicles"][1]["length"] == 4.5


def test_a_plan_request_encodes_enums_and_objective_targets():
    req = PlanRequest(mode="influence", state=two_car_state(), horizon=5, hold=10,
                      objective={"robot_speed": FeatureTarget(17.0, 1.0)}, estimate="map")
    body = json.loads(_body_bytes(req))
    assert body["mode"] == "influence"
    assert body["objective"] == {"robot_speed": {"target": 17.0, "weight": 1.0}}
    assert "information" not in body and "solver" not in body


def test_nan_is_refused_before_it_is_sent():
    obs = Observation(step=0, state=two_car_state(), robot_action=float("nan"), human_action=0.0)
    with pytest.raises(ValueError):
        _body_bytes(obs)


def test_decoding_ignores_unknown_fields_and_keeps_them_in_extra():
    view = SessionView.from_dict({
        "id": "x", "steps": 0, "belief": [0.5, 0.5], "entropy": 0.69, "last_step": None,
        "estimate": {"map": {"desired_velocity": 0.0}, "mean": {"desired_velocity": 18.0}},
        "config": {"parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 2}], "dt": 0.1},
        "something_new": 1,
    })
    assert view.config.parameters[0].count == 2
    assert view.estimate.mean["desired_velocity"] == 18.0
    assert view.extra == {"something_new": 1}


def test_plan_response_parses_predicted_states():
    plan = PlanResponse.from_dict({
        "actions": [1, -0.5], "action": 1, "value": -3.0, "info_gain": 0.2, "safety_cost": 0.0,
        "predicted": [two_car_state().to_dict()], "stats": {"solver": "dp", "nodes": 10, "micros": 5},
    })
    assert plan.action == 1.0 and isinstance(plan.action, float)
    assert plan.predicted[0].by_role("human").id == "h"
    assert plan.stats.solver == "dp"


def test_parameter_grid_values_follow_spec_section_1():
    g = ParameterGrid("desired_velocity", 0.0, 36.0, 30)
    v = g.values()
    assert len(v) == 30 and v[0] == 0.0 and v[-1] == pytest.approx(36.0)
    assert v[16] == pytest.approx(19.86, abs=0.01) and v[19] == pytest.approx(23.59, abs=0.01)
    assert ParameterGrid("b", 1.5, 9.0, 1).values() == [1.5]


def test_api_error_message_names_status_title_and_fields():
    problem = Problem.from_dict({"type": "about:blank", "title": "Invalid configuration", "status": 422,
                                 "detail": "bad", "errors": [{"field": "parameters[0].count", "message": "≥ 1"}]})
    e = ApiError(422, problem, "POST", "http://x/v1/sessions")
    assert e.status == 422 and e.problem.errors[0].field == "parameters[0].count"
    assert "422" in str(e) and "parameters[0].count" in str(e)
