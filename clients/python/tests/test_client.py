"""The sync client against a real Coax server (started by the fixture)."""

import httpx
import pytest

from coax_client import (
    ApiError,
    Client,
    FeatureTarget,
    HumanConfig,
    Observation,
    ParameterGrid,
    PlanRequest,
    RobotConfig,
    SessionConfig,
    SpeedBand,
    TrafficState,
    TransportError,
    VehicleState,
)

from conftest import require_plan


def state(x_human=0.0, v_human=20.0):
    return TrafficState([
        VehicleState("robot", "robot", 0, x_human + 105.0, 20.0),
        VehicleState("human", "human", 0, x_human, v_human),
        VehicleState("bg0", "background", 1, x_human + 30.0, 24.0),
    ])


def obs(step, u_h=0.3, u_r=0.0):
    return Observation(step=step, state=state(x_human=2.0 * step), robot_action=u_r, human_action=u_h)


def test_health_readiness_metrics_and_openapi_answer(client):
    assert client.healthz().status == "ok"
    assert client.readyz().status == "ok"
    assert "coax_sessions_live" in client.metrics()
    doc = client.openapi()
    assert "/v1/sessions" in doc["paths"]


def test_create_fills_every_default_and_starts_uniform(client, session):
    assert len(session.belief) == 30
    assert session.belief[0] == pytest.approx(1 / 30)
    assert session.steps == 0 and session.last_step is None
    assert session.config.human.rationality is not None
    assert session.config.robot.actions.count >= 1
    assert session.estimate.mean["desired_velocity"] == pytest.approx(18.0)
    # Ties go to the lowest index.
    assert session.estimate.map["desired_velocity"] == 0.0


def test_get_then_delete_then_get_is_404_with_a_problem_document(client, velocity_config):
    view = client.create_session(velocity_config)
    assert client.get_session(view.id).id == view.id
    client.delete_session(view.id)
    with pytest.raises(ApiError) as e:
        client.get_session(view.id)
    assert e.value.status == 404 and e.value.problem.status == 404
    assert e.value.problem.title


def test_an_invalid_config_is_422_naming_the_field(client):
    with pytest.raises(ApiError) as e:
        client.create_session(SessionConfig(parameters=[ParameterGrid("desired_velocity", 0, 36, 0)]))
    assert e.value.status == 422
    assert any("count" in fe.field for fe in e.value.problem.errors), e.value.problem


def test_a_state_without_a_human_is_refused_and_changes_nothing(client, session):
    bad = Observation(step=0, state=TrafficState([VehicleState("robot", "robot", 0, 0, 20)]),
                      robot_action=0.0, human_action=0.0)
    with pytest.raises(ApiError) as e:
        client.observe(session.id, bad)
    assert 400 <= e.value.status < 500
    assert client.get_session(session.id).steps == 0


def test_an_observation_moves_the_belief_and_a_resend_is_replayed(client, session):
    first = client.observe(session.id, obs(0))
    assert first.step == 0 and first.applied == 1
    assert first.jsd_step > 0 and first.belief != session.belief
    again = client.observe(session.id, obs(0))
    assert again.applied == 0 and again.belief == first.belief
    view = client.get_session(session.id)
    assert view.steps == 1 and view.last_step == 0


def test_same_step_with_another_body_or_an_older_step_is_409(client, session):
    client.observe(session.id, obs(0))
    client.observe(session.id, obs(1))
    with pytest.raises(ApiError) as e:
        client.observe(session.id, obs(1, u_h=-1.0))
    assert e.value.status == 409
    with pytest.raises(ApiError) as e:
        client.observe(session.id, obs(0))
    assert e.value.status == 409
    assert client.get_session(session.id).steps == 2


def test_a_batch_equals_the_same_observations_one_by_one(client, velocity_config):
    a = client.create_session(velocity_config)
    b = client.create_session(velocity_config)
    batch = [obs(k, u_h=0.1 * k) for k in range(5)]
    together = client.observe_batch(a.id, batch)
    for o in batch:
        single = client.observe(b.id, o)
    assert together.step == 4 and together.applied == 5
    assert together.belief == pytest.approx(single.belief, abs=1e-12)
    client.delete_session(a.id)
    client.delete_session(b.id)


class LoseFirstAnswers(httpx.BaseTransport):
    """Forwards every request to the real server, but for the first `lose` requests
    raises a read error *after* the server answered: the answer is lost, the
    observation was applied."""

    def __init__(self, lose=1, status=None):
        self.inner = httpx.HTTPTransport()
        self.lose = lose
        self.status = status
        self.sent = 0

    def handle_request(self, request):
        self.sent += 1
        if self.lose > 0:
            self.lose -= 1
            if self.status is not None:
                return httpx.Response(self.status, json={"type": "about:blank", "title": "Unavailable",
                                                         "status": self.status, "detail": "test"})
            response = self.inner.handle_request(request)
            response.read()
            raise httpx.ReadError("answer lost", request=request)
        return self.inner.handle_request(request)


def test_a_lost_answer_is_retried_and_the_observation_applied_once(base_url, session):
    transport = LoseFirstAnswers(lose=1)
    with Client(base_url, transport=transport, backoff=0.001) as flaky, Client(base_url) as plain:
        answer = flaky.observe(session.id, obs(0))
        assert transport.sent == 2
        assert answer.applied == 0  # the stored answer of the first, applied, request
        view = plain.get_session(session.id)
        assert view.steps == 1 and view.belief == answer.belief


def test_503_is_retried(base_url, session):
    transport = LoseFirstAnswers(lose=2, status=503)
    with Client(base_url, transport=transport, backoff=0.001) as flaky:
        answer = flaky.observe(session.id, obs(0))
    assert transport.sent == 3 and answer.applied == 1


def test_retries_give_up_with_the_last_problem(base_url, session):
    transport = LoseFirstAnswers(lose=5, status=503)
    with Client(base_url, transport=transport, retries=2, backoff=0.001) as flaky:
        with pytest.raises(ApiError) as e:
            flaky.observe(session.id, obs(0))
    assert transport.sent == 3 and e.value.status == 503 and e.value.problem.detail == "test"


def test_creating_a_session_is_not_retried(base_url, velocity_config):
    transport = LoseFirstAnswers(lose=1)
    with Client(base_url, transport=transport, backoff=0.001) as flaky:
        with pytest.raises(TransportError):
            flaky.create_session(velocity_config)
    assert transport.sent == 1


def test_a_server_that_is_not_there_is_a_transport_error():
    with Client("http://127.0.0.1:9", retries=1, backoff=0.001, timeout=2) as nobody:
        with pytest.raises(TransportError):
            nobody.healthz()


def _plan_or_skip(client, session_id, request):
    try:
        return client.plan(session_id, request)
    except ApiError as e:
        if e.status in (404, 405) and not require_plan():
            pytest.skip(f"this server has no /plan ({e.status}); set COAX_REQUIRE_PLAN=1 to fail")
        raise


def test_a_probe_plan_has_horizon_actions_on_the_robot_grid_and_leaves_the_belief(client, session):
    client.observe(session.id, obs(0))
    before = client.get_session(session.id)
    plan = _plan_or_skip(client, session.id, PlanRequest(mode="probe", state=state(), horizon=3, hold=5,
                                                         information="jsd"))
    grid = before.config.robot.actions
    step = (grid.max - grid.min) / (grid.count - 1)
    assert len(plan.actions) == 3 and plan.action == plan.actions[0]
    for a in plan.actions:
        k = round((a - grid.min) / step)
        assert a == pytest.approx(grid.min + k * step)
    assert plan.info_gain is not None and plan.info_gain >= 0
    assert len(plan.predicted) == 3
    assert client.get_session(session.id).belief == before.belief


def test_an_influence_plan_slows_a_robot_told_to_reach_17(client, session):
    plan = _plan_or_skip(client, session.id, {
        "mode": "influence", "state": state().to_dict(), "horizon": 3, "hold": 10,
        "objective": {"robot_speed": {"target": 17.0, "weight": 1.0}}, "estimate": "map"})
    assert plan.action < 0


def robot_speeds(plan, v0, hold, dt=0.1):
    """The robot's speed after every step of ``plan`` (docs/model.md §2.3), from its actions."""
    speeds, v = [], v0
    for a in plan.actions:
        for _ in range(hold):
            v = max(0.0, v + a * dt)
            speeds.append(v)
    return speeds


@pytest.fixture
def two_model_session(client):
    """15 desired velocities 1…36 m/s under each of `features` and `idm`: |Φ| = 30."""
    view = client.create_session(SessionConfig(
        parameters=[ParameterGrid("desired_velocity", 1.0, 36.0, 15)], dt=0.1,
        human=HumanConfig(model=["features", "idm"])))
    yield view
    client.delete_session(view.id)


def test_a_two_model_session_reports_each_models_posterior_summing_to_one(client, two_model_session):
    view = two_model_session
    assert view.config.human.model == ["features", "idm"]  # echoed as given
    assert len(view.belief) == 2 * 15  # model-major: features' 15, then idm's 15
    assert view.estimate.models == pytest.approx({"features": 0.5, "idm": 0.5}, abs=1e-12)
    for k in range(5):
        answer = client.observe(view.id, obs(k))
        models = answer.estimate.models
        assert set(models) == {"features", "idm"}
        assert sum(models.values()) == pytest.approx(1.0, abs=1e-12)
        # Each model's mass is its block of the model-major belief (§1.4, §4.3) ...
        assert models["features"] == pytest.approx(sum(answer.belief[:15]), abs=1e-12)
        assert models["idm"] == pytest.approx(sum(answer.belief[15:]), abs=1e-12)
        # ... and map_model is the family of the most likely hypothesis.
        h_map = max(range(30), key=lambda h: (answer.belief[h], -h))
        assert answer.estimate.map_model == ("features", "idm")[h_map // 15]
    # The observations told the families apart (the posterior left 50/50).
    assert abs(models["idm"] - 0.5) > 0.05
    got = client.get_session(view.id).estimate
    assert got.models == pytest.approx(models, abs=1e-12) and got.map_model == answer.estimate.map_model


def test_a_one_model_session_has_all_its_mass_on_that_model(client, session):
    answer = client.observe(session.id, obs(0))
    assert answer.estimate.models == pytest.approx({"features": 1.0}, abs=1e-12)
    assert answer.estimate.map_model == "features"


def test_the_session_echoes_the_robot_speed_band_and_its_default(client, velocity_config, session):
    assert session.config.robot.speed == SpeedBand(min=0.0, max=None)
    velocity_config.robot = RobotConfig(speed=SpeedBand(min=15.0, max=30.0))
    view = client.create_session(velocity_config)
    assert view.config.robot.speed == SpeedBand(min=15.0, max=30.0)
    client.delete_session(view.id)
    velocity_config.robot = RobotConfig(speed=SpeedBand(min=15.0, max=10.0))
    with pytest.raises(ApiError) as e:
        client.create_session(velocity_config)
    assert e.value.status == 422 and any(fe.field == "robot.speed.max" for fe in e.value.problem.errors)


def test_a_plan_with_robot_speed_keeps_the_robot_in_the_band(client, two_model_session):
    sid = two_model_session.id
    client.observe(sid, obs(0))
    s0 = state()
    free = _plan_or_skip(client, sid, PlanRequest(mode="probe", state=s0, horizon=3, hold=10))
    band = SpeedBand(min=19.5, max=20.5)
    # Without a band this plan leaves it (so the check below has something to catch).
    assert not all(band.contains(v) for v in robot_speeds(free, 20.0, 10))
    for mode, extra in (("probe", {}), ("influence", {"objective": {"robot_speed": FeatureTarget(17.0, 1.0)}})):
        plan = client.plan(sid, PlanRequest(mode=mode, state=s0, horizon=3, hold=10, robot_speed=band, **extra))
        assert len(plan.predicted) == 3
        predicted = [p.by_role("robot").v for p in plan.predicted]
        assert all(band.contains(v) for v in predicted), (mode, predicted)
        assert all(band.contains(v) for v in robot_speeds(plan, 20.0, 10)), (mode, plan.actions)


def test_a_plan_request_band_overrides_the_sessions(client, velocity_config):
    velocity_config.robot = RobotConfig(speed=SpeedBand(min=19.5, max=20.5))
    view = client.create_session(velocity_config)
    client.observe(view.id, obs(0))
    kept = _plan_or_skip(client, view.id, PlanRequest(mode="probe", state=state(), horizon=3, hold=10))
    assert all(SpeedBand(19.5, 20.5).contains(v) for v in robot_speeds(kept, 20.0, 10)), kept.actions
    wide = client.plan(view.id, PlanRequest(mode="probe", state=state(), horizon=3, hold=10,
                                            robot_speed=SpeedBand(min=0.0)))
    assert not all(SpeedBand(19.5, 20.5).contains(v) for v in robot_speeds(wide, 20.0, 10)), wide.actions
    client.delete_session(view.id)


def test_a_band_no_plan_can_keep_is_422_no_feasible_plan(client, session):
    # The default robot grid (−3 … 2 in 9) has no 0: every action leaves a band of one speed.
    with pytest.raises(ApiError) as e:
        _plan_or_skip(client, session.id, PlanRequest(mode="probe", state=state(), horizon=2, hold=5,
                                                      robot_speed=SpeedBand(min=20.0, max=20.0)))
    assert e.value.status == 422
    assert e.value.problem.type.endswith("no-feasible-plan"), e.value.problem
