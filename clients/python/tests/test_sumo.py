"""One SUMO smoke run of scenario 1 (≤ 60 s wall): the estimate moves toward the
SUMO driver's true desired speed and nothing collides."""

import csv
import json

import httpx
import logging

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
    # SUMO's getLeader gap plus minGap is docs/model.md §2.2's gap of the state Coax was sent.
    assert summary["max_gap_discrepancy_m"] < 1e-6
    if require_plan():
        assert summary["plan_available"] and summary["plan_calls"] > 0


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


def test_each_run_logs_the_dashboard_link_of_its_session(base_url, caplog):
    caplog.set_level(logging.INFO, logger="coax_client.sumo")
    with Client(base_url) as client:
        run = Scenario1(client, Scenario1Config(duration=1.0))
        run.run()
    assert f"{base_url}/ui/#/sessions/{run.session_id}" in caplog.text


def test_a_collision_makes_the_command_exit_non_zero(base_url, tmp_path):
    # The robot starts overlapping the human: SUMO reports the collision at once.
    code = main(["scenario1", "--server", base_url, "--out", str(tmp_path), "--duration", "2",
                 "--headway", "-3"])
    assert code == 1
    summary = json.loads((tmp_path / "scenario1.json").read_text())
    assert summary["collisions"] and set(summary["collisions"][0]["vehicles"]) >= {"robot", "human"}


def test_an_unreachable_server_makes_the_command_exit_non_zero(tmp_path):
    assert main(["scenario1", "--server", "http://127.0.0.1:9", "--out", str(tmp_path), "--duration", "1"]) == 1


def test_the_command_line_writes_csv_png_and_json_with_the_model_posterior_and_the_band(base_url, tmp_path):
    # 8 s: 5 s passive, then three probe plans, with both families and a band. Without
    # the band, the same run's probe plans took the robot down to 14.0 m/s (measured),
    # so the band is what keeps it in.
    args = ["scenario1", "--server", base_url, "--out", str(tmp_path), "--duration", "8",
            "--models", "features,idm", "--robot-speed", "18:22",
            "--grid-min", "1.25", "--grid-max", "36", "--grid-count", "15"]
    if require_plan():
        args.append("--require-plan")
    assert main(args) == 0
    assert (tmp_path / "scenario1.csv").read_text().startswith("t,step,mode")
    with (tmp_path / "scenario1.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 80
    for row in rows:
        assert float(row["p_features"]) + float(row["p_idm"]) == pytest.approx(1.0, abs=2e-6)
        assert row["map_model"] in ("features", "idm")
    assert {row["p_idm"] for row in rows} != {rows[0]["p_idm"]}  # the posterior moves
    assert (tmp_path / "scenario1.png").read_bytes()[:4] == b"\x89PNG"
    summary = json.loads((tmp_path / "scenario1.json").read_text())
    assert summary["failure"] is None and summary["truth_desired_velocity"] == TRUTH
    assert summary["models"] == ["features", "idm"]
    assert sum(summary["final_models"].values()) == pytest.approx(1.0, abs=1e-9)
    assert summary["final_models"] == pytest.approx({k: float(rows[-1]["p_" + k]) for k in ("features", "idm")},
                                                    abs=1e-5)
    assert summary["final_map_model"] == rows[-1]["map_model"]
    assert summary["robot_speed_band"] == {"min": 18.0, "max": 22.0}
    speeds = [float(row["robot_v"]) for row in rows]
    assert summary["robot_speed_min"] == pytest.approx(min(speeds), abs=1e-4)
    assert summary["robot_speed_max"] == pytest.approx(max(speeds), abs=1e-4)
    if summary["plan_available"]:
        assert summary["plan_calls"] == 3 and summary["plan_infeasible"] == 0
        assert 18.0 - 1e-9 <= summary["robot_speed_min"] and summary["robot_speed_max"] <= 22.0 + 1e-9


def test_a_band_no_plan_can_keep_is_counted_and_the_robot_holds_inside_it(base_url):
    # The robot's grid has no 0 m/s², so no plan keeps a band of one speed: the
    # probe plan at 5 s is refused (422 no-feasible-plan) and the robot holds 20 m/s.
    with Client(base_url) as client:
        run = Scenario1(client, Scenario1Config(duration=6.0, robot_speed=(20.0, 20.0), require_plan=require_plan()))
        summary = run.run()
    if summary["plan_available"] is False:
        pytest.skip("this server has no /plan; set COAX_REQUIRE_PLAN=1 to fail")
    assert summary["plan_infeasible"] == 1 and summary["plan_calls"] == 0
    assert summary["robot_speed_min"] == summary["robot_speed_max"] == 20.0
    assert {r.command for r in run.records if r.mode == "probe"} == {"infeasible"}
    assert summary["final_models"] == pytest.approx({"features": 1.0}, abs=1e-12)
    assert summary["final_map_model"] == "features"


def test_a_krauss_human_runs_and_the_run_reports_its_interval_and_fit(base_url, tmp_path):
    # 6 s: the interval and the fit test (p-value from 10 residuals on) of every step.
    args = ["scenario1", "--server", base_url, "--out", str(tmp_path), "--duration", "6",
            "--car-follow-model", "krauss", "--evidence", "independent"]
    if require_plan():
        args.append("--require-plan")
    assert main(args) == 0
    summary = json.loads((tmp_path / "scenario1.json").read_text())
    assert summary["config"]["human"]["car_follow_model"] == "Krauss"
    assert summary["config"]["evidence"] == "independent"
    with (tmp_path / "scenario1.csv").open() as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        lo, hi = float(row["ci_lower"]), float(row["ci_upper"])
        assert 0.0 <= lo < hi <= 36.0 + 36.0 / 29  # whole cells of the 0…36 grid
        assert row["fit_flagged"] in ("True", "False")
        assert float(row["evidence_weight"]) == 1.0  # independent: η = 1
    assert all(row["fit_p_value"] != "" for row in rows[10:])
    h = summary["final_honesty"]
    assert h["interval"] == pytest.approx([float(rows[-1]["ci_lower"]), float(rows[-1]["ci_upper"])], abs=1e-3)
    assert h["covered"] == (h["interval"][0] <= TRUTH <= h["interval"][1])
    assert summary["fit_flagged_ever"] == any(row["fit_flagged"] == "True" for row in rows)
