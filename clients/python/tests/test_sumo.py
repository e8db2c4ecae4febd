"""One SUMO smoke run of scenario 1 (≤ 60 s wall): the estimate moves toward the
SUMO driver's true desired speed and nothing collides."""

import json

import httpx
import pytest

pytest.importorskip("libsumo", reason="the SUMO driver needs the `sumo` extra")

from coax_client import Client  # noqa: E402
from coax_client.sumo.__main__ import main  # noqa: E402
from coax_client.sumo.scenario1 import Scenario1, Scenario1Config, ScenarioFailed  # noqa: E402

from conftest import require_plan  # noqa: E402

pytestmark = pytest.mark.sumo

TRUTH = 25.0


def test_scenario1_in_sumo_estimates_toward_the_truth_without_collisions(base_url, tmp_path):
    config = Scenario1Config(duration=30.0, require_plan=require_plan())
    with Client(base_url) as client:
        run = Scenario1(client, config, workdir=tmp_path / "sumo")
        summary = run.run()
    assert summary["collisions"] == []
    assert summary["steps"] == 300
    prior_mean = sum(run.grid.values()) / config.grid_count  # 18 m/s
    assert abs(summary["final_mean"] - TRUTH) < abs(prior_mean - TRUTH)
    assert abs(summary["final_map"] - TRUTH) < abs(run.grid.values()[0] - TRUTH) - 10  # the prior MAP is 0
    assert summary["wall_s"] < 60
    # SUMO's getLeader gap plus minGap is SPEC §2's gap of the state Coax was sent.
    assert summary["max_gap_discrepancy_m"] < 1e-6
    if require_plan():
        assert summary["plan_available"] and summary["plan_calls"] > 0


def test_the_command_line_writes_csv_png_and_json_and_exits_zero(base_url, tmp_path):
    args = ["scenario1", "--server", base_url, "--out", str(tmp_path), "--duration", "8"]
    if require_plan():
        args.append("--require-plan")
    assert main(args) == 0
    rows = (tmp_path / "scenario1.csv").read_text().splitlines()
    assert rows[0].startswith("t,step,mode") and len(rows) == 81
    assert (tmp_path / "scenario1.png").read_bytes()[:4] == b"\x89PNG"
    summary = json.loads((tmp_path / "scenario1.json").read_text())
    assert summary["failure"] is None and summary["truth_desired_velocity"] == TRUTH


class NoPlanRoute(httpx.BaseTransport):
    """The real server, except that `POST …/plan` is answered 404 as by a server
    built before the planner was merged."""

    def __init__(self):
        self.inner = httpx.HTTPTransport()

    def handle_request(self, request):
        if request.url.path.endswith("/plan"):
            return httpx.Response(404)
        return self.inner.handle_request(request)


def test_without_plan_the_robot_holds_speed_loudly_unless_plan_is_required(base_url, caplog):
    with Client(base_url, transport=NoPlanRoute()) as client:
        run = Scenario1(client, Scenario1Config(duration=7.0))
        summary = run.run()
        assert summary["plan_available"] is False and summary["plan_fallback_steps"] > 0
        assert "FALLING BACK" in caplog.text
        assert {r.command for r in run.records if r.mode == "probe"} == {"fallback"}
        with pytest.raises(ScenarioFailed, match="require-plan"):
            Scenario1(client, Scenario1Config(duration=7.0, require_plan=True)).run()


def test_a_collision_makes_the_command_exit_non_zero(base_url, tmp_path):
    # The robot starts overlapping the human: SUMO reports the collision at once.
    code = main(["scenario1", "--server", base_url, "--out", str(tmp_path), "--duration", "2",
                 "--headway", "-3"])
    assert code == 1
    summary = json.loads((tmp_path / "scenario1.json").read_text())
    assert summary["collisions"] and set(summary["collisions"][0]["vehicles"]) >= {"robot", "human"}


def test_an_unreachable_server_makes_the_command_exit_non_zero(tmp_path):
    assert main(["scenario1", "--server", "http://127.0.0.1:9", "--out", str(tmp_path), "--duration", "1"]) == 1
