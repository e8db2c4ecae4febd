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
    RobotConfig,
    SessionConfig,
    SessionView,
    SpeedBand,
    TrafficState,
    VehicleState,
)
from coax_client.models import HumanModelName, ObservationResponse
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


def test_parameter_grid_values_are_evenly_spaced_from_min_to_max():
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


def test_human_model_is_sent_as_given_a_name_or_a_list():
    assert HumanConfig(model="idm").to_dict() == {"model": "idm"}
    assert HumanConfig(model=["features", HumanModelName.IDM]).to_dict() == {"model": ["features", "idm"]}


def test_human_model_decodes_a_name_or_a_list_and_keeps_unknown_names():
    one = HumanConfig.from_dict({"model": "idm"})
    assert one.model == "idm" and one.model_names() == ["idm"]
    several = HumanConfig.from_dict({"model": ["features", "idm", "future_family"]})
    assert several.model == ["features", "idm", "future_family"]
    assert several.model[1] is HumanModelName.IDM
    assert several.model_names() == ["features", "idm", "future_family"]
    assert HumanConfig().model_names() is None
    # The round trip gives back the same JSON.
    assert HumanConfig.from_dict(several.to_dict()).to_dict() == {"model": ["features", "idm", "future_family"]}


def test_a_prior_list_still_decodes_as_numbers_and_a_name_as_a_name():
    config = SessionConfig.from_dict({"parameters": [], "belief": {"prior": [1, 2]}})
    assert config.belief.prior == [1.0, 2.0]
    assert SessionConfig.from_dict({"parameters": [], "belief": {"prior": "uniform"}}).belief.prior == "uniform"


def test_robot_speed_band_round_trips_and_an_open_top_is_left_out():
    robot = RobotConfig(speed=SpeedBand(min=15.0, max=33.0))
    assert robot.to_dict() == {"speed": {"min": 15.0, "max": 33.0}}
    assert RobotConfig.from_dict(robot.to_dict()) == robot
    # The server's default, as a session view shows it: max null = no upper bound.
    default = RobotConfig.from_dict({"actions": {"min": -3, "max": 2, "count": 9}, "speed": {"min": 0, "max": None}})
    assert default.speed == SpeedBand(min=0.0, max=None)
    assert default.speed.to_dict() == {"min": 0.0}
    assert default.speed.contains(1e6) and not default.speed.contains(-0.1)
    band = SpeedBand(15.0, 20.0)
    assert band.contains(20.0 + 1e-10) and not band.contains(20.001) and not band.contains(14.99)


def test_a_plan_request_sends_robot_speed_only_when_given():
    req = PlanRequest(mode="probe", state=two_car_state(), robot_speed=SpeedBand(min=18.0, max=22.0))
    body = json.loads(_body_bytes(req))
    assert body["robot_speed"] == {"min": 18.0, "max": 22.0}
    assert "robot_speed" not in json.loads(_body_bytes(PlanRequest(mode="probe", state=two_car_state())))


def test_the_estimate_carries_models_and_map_model():
    answer = ObservationResponse.from_dict({
        "step": 0, "belief": [0.1, 0.2, 0.3, 0.4], "entropy": 1.2, "jsd_step": 0.1, "applied": 1,
        "estimate": {"map": {"desired_velocity": 36.0}, "mean": {"desired_velocity": 26.4},
                     "models": {"features": 0.3, "idm": 0.7}, "map_model": "idm"},
    })
    assert answer.estimate.models == {"features": 0.3, "idm": 0.7}
    assert answer.estimate.map_model is HumanModelName.IDM


def test_an_estimate_from_an_older_server_without_models_still_parses():
    view = SessionView.from_dict({
        "id": "x", "steps": 0, "belief": [1.0], "entropy": 0.0,
        "estimate": {"map": {"desired_velocity": 0.0}, "mean": {"desired_velocity": 0.0}},
        "config": {"parameters": [{"name": "desired_velocity", "min": 0, "max": 0, "count": 1}],
                   "human": {"model": "features"}, "robot": {"actions": {"min": -3, "max": 2, "count": 9}}},
    })
    assert view.estimate.models is None and view.estimate.map_model is None
    assert view.config.robot.speed is None
    assert view.estimate.map == {"desired_velocity": 0.0}
