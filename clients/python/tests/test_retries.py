"""When the client sends a request again, against scripted answers (no server):
``Retry-After`` is honoured up to ``max_retry_after``, 429 is retried, a plan that
may have run is never sent twice, and NaN is refused before sending, naming the
field."""

import math

import httpx
import pytest

from coax_client import ApiError, Client, Observation, PlanRequest, TrafficState, TransportError, VehicleState
from coax_client import client as client_module

SID = "5b0c3c53-0d5e-4d6c-9a3e-6f1f0f6b9a10"
OBS_ANSWER = {"step": 0, "applied": 1, "belief": [1.0], "estimate": {"map": {}, "mean": {}}, "entropy": 0.0,
              "jsd_step": 0.0}
PLAN_ANSWER = {"action": 0.0, "actions": [0.0], "value": 0.0, "predicted": []}


def problem(status, **headers):
    body = {"type": "about:blank", "title": "x", "status": status, "detail": "scripted"}
    return httpx.Response(status, json=body, headers=headers)


class Script(httpx.BaseTransport):
    """Answers each request with the next scripted answer (a Response, or an
    exception to raise); counts what was sent."""

    def __init__(self, *answers):
        self.answers = list(answers)
        self.sent = 0

    def handle_request(self, request):
        self.sent += 1
        answer = self.answers.pop(0)
        if isinstance(answer, Exception):
            raise answer
        return answer


@pytest.fixture
def waits(monkeypatch):
    """The client's sleeps, recorded instead of slept."""
    slept = []
    monkeypatch.setattr(client_module.time, "sleep", slept.append)
    return slept


def state(v_human=20.0):
    return TrafficState([VehicleState("r", "robot", 0, 100.0, 20.0), VehicleState("h", "human", 0, 0.0, v_human)])


def obs(v_human=20.0):
    return Observation(step=0, state=state(v_human), robot_action=0.0, human_action=0.1)


def client(script, **kwargs):
    return Client("http://coax.test", transport=script, backoff=0.05, **kwargs)


def test_retry_after_is_waited_for_not_the_short_backoff(waits):
    script = Script(problem(503, **{"retry-after": "1"}), problem(503, **{"retry-after": "2"}),
                    httpx.Response(200, json=OBS_ANSWER))
    assert client(script).observe(SID, obs()).applied == 1
    assert script.sent == 3 and waits == [1.0, 2.0]


def test_429_is_retried_after_its_retry_after(waits):
    script = Script(problem(429, **{"retry-after": "1"}), httpx.Response(200, json=OBS_ANSWER))
    assert client(script).observe(SID, obs()).applied == 1
    assert script.sent == 2 and waits == [1.0]


def test_a_retry_after_over_the_maximum_is_raised_at_once(waits):
    script = Script(problem(429, **{"retry-after": "3600"}))
    with pytest.raises(ApiError) as e:
        client(script).observe(SID, obs())
    assert e.value.status == 429 and script.sent == 1 and waits == []
    script = Script(problem(503, **{"retry-after": "7"}), httpx.Response(200, json=OBS_ANSWER))
    assert client(script, max_retry_after=10).observe(SID, obs()).applied == 1 and waits == [7.0]


def test_without_retry_after_the_backoff_doubles(waits):
    script = Script(problem(503), problem(502), httpx.Response(200, json=OBS_ANSWER))
    client(script).observe(SID, obs())
    assert waits == pytest.approx([0.05, 0.1])


def test_a_plan_that_hit_the_request_timeout_is_not_run_again(waits):
    # The server's request timeout: 503 without Retry-After (docs/security.md).
    script = Script(problem(503), httpx.Response(200, json=PLAN_ANSWER))
    with pytest.raises(ApiError) as e:
        client(script).plan(SID, PlanRequest(mode="probe", state=state()))
    assert e.value.status == 503 and script.sent == 1
    # Nor one this client timed out on, nor a 5xx after it started.
    for answer in (httpx.ReadTimeout("slow"), problem(500), problem(504)):
        script = Script(answer, httpx.Response(200, json=PLAN_ANSWER))
        with pytest.raises((ApiError, TransportError)):
            client(script).plan(SID, PlanRequest(mode="probe", state=state()))
        assert script.sent == 1, answer


def test_a_plan_refused_before_it_ran_is_retried(waits):
    # A full planner queue: 503 with Retry-After; and a connection never made.
    script = Script(problem(503, **{"retry-after": "1"}), httpx.ConnectError("refused"),
                    httpx.Response(200, json=PLAN_ANSWER))
    assert client(script).plan(SID, PlanRequest(mode="probe", state=state())).action == 0.0
    assert script.sent == 3 and waits == [1.0, 0.1]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nan_or_infinity_is_refused_before_sending_naming_the_field(bad):
    script = Script()
    with pytest.raises(ValueError, match=r"state\.vehicles\[1\]\.v"):
        client(script).observe(SID, obs(v_human=bad))
    good = obs().to_dict()
    with pytest.raises(ValueError, match=r"observations\[1\]\.human_action"):
        client(script).observe_batch(SID, [good, dict(good, step=1, human_action=bad)])
    with pytest.raises(ValueError, match=r"robot_speed\.max"):
        client(script).plan(SID, {"mode": "probe", "state": state().to_dict(), "robot_speed": {"min": 0, "max": bad}})
    assert script.sent == 0
