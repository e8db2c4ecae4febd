"""``scenario1 --humans N``: the draws, the pairing, and one small
population study in SUMO against the real server."""

import json
import statistics

import pytest

from coax_client.sumo.__main__ import _parser, config_from_args, main
from coax_client.sumo.network import write_scenario
from coax_client.sumo.population import (
    POLICIES,
    draw,
    metric_rows,
    metrics,
    plan_runs,
    population,
    summarise,
)

from conftest import require_plan


# -- the draws and the pairing ------------------------------------------------


def test_the_draws_are_determined_by_the_seed_and_the_index_alone():
    a = population(seed=1, humans=6)
    assert a == population(seed=1, humans=6)
    assert population(seed=1, humans=3) == a[:3]  # human i does not depend on N
    assert draw(1, 4) == a[4]
    assert population(seed=2, humans=6) != a
    assert [h.index for h in a] == list(range(6))
    # Pinned: the same seed gives these numbers on every machine and Python ≥ 3.9.
    assert (round(a[0].v0, 6), round(a[0].time_gap, 6), round(a[0].a_max, 6), round(a[0].b, 6)) == (
        31.118175, 1.537851, 0.967414, 1.323225)


def test_the_draws_cover_the_rust_studys_ranges():
    people = population(seed=7, humans=400)
    for h in people:
        assert 20 <= h.v0 < 32 and 1 <= h.time_gap < 2 and 0.6 <= h.a_max < 1.2 and 1.2 <= h.b < 2.0
    v0 = [h.v0 for h in people]
    assert statistics.mean(v0) == pytest.approx(26, abs=0.6)
    assert min(v0) < 21 and max(v0) > 31


def test_each_draw_reaches_both_policies_as_the_sumo_humans_vtype(tmp_path):
    base = config_from_args(_parser().parse_args(
        ["scenario1", "--server", "http://127.0.0.1:9", "--humans", "3", "--human-min-gap", "2.5"]))
    people = population(seed=1, humans=3)
    runs = plan_runs(base, people)
    assert [(h.index, p) for h, p, _ in runs] == [(i, p) for i in range(3) for p in POLICIES]
    for h, policy, c in runs:
        assert c.approach == policy
        assert (c.human.max_speed, c.human.tau, c.human.accel, c.human.decel) == (h.v0, h.time_gap, h.a_max, h.b)
        # What is not drawn stays the command line's, the same for every run.
        assert c.human.min_gap == 2.5 and c.human.lc_speed_gain == base.human.lc_speed_gain
        assert c.layout == base.layout and c.background == base.background and c.duration == base.duration
    for i in range(3):
        (_, _, active), (_, _, passive) = runs[2 * i], runs[2 * i + 1]
        assert active.human == passive.human
        _, routes = write_scenario(tmp_path / f"h{i}", active.layout, active.human, active.background, 5.0, 5000.0)
        xml = routes.read_text()
        h = people[i]
        assert (f'accel="{h.a_max}" decel="{h.b}"' in xml and f'tau="{h.time_gap}"' in xml
                and f'maxSpeed="{h.v0}" speedFactor="1" speedDev="0"' in xml)


def _run(human, policy, truth, influence, correct, map_v, idm, merged):
    return {"human": human, "policy": policy, "truth": truth, "merged": merged,
            "merge_time_s": 30.0 if merged else None, "merged_before_decision": False, "collisions": [],
            "robot_speed_min": 17.0, "robot_speed_max": 21.0,
            "robot_speed_gathering_min": 19.0, "robot_speed_gathering_max": 21.0,
            "decision": {"influence": influence, "t": 20.0 if influence else 60.0, "correct": correct,
                         "map": map_v, "mean": map_v, "entropy": 0.5, "models": {"features": 1 - idm, "idm": idm}}}


def test_the_summary_pairs_each_humans_two_runs():
    runs = [
        _run(0, "active", 25.0, True, True, 24.83, 0.9, True),
        _run(0, "passive", 25.0, True, True, 23.59, 0.6, True),
        _run(1, "active", 21.0, False, True, 21.10, 1.0, False),
        _run(1, "passive", 21.0, True, False, 23.59, 0.7, True),
        _run(2, "passive", 30.0, True, True, 28.0, 0.5, True),  # active missing: not paired
    ]
    summary, paired = summarise(runs, 3, ["features", "idm"])
    assert summary["active"]["decision_correct"].mean == 1.0 and summary["active"]["decision_correct"].n == 2
    assert summary["passive"]["decision_correct"].n == 3
    assert summary["active"]["model_idm_at_decision"].mean == pytest.approx(0.95)
    assert summary["active"]["decision_time_s"].n == 1  # influenced runs only
    d = paired["active-vs-passive"]
    assert d["decision_correct"].n == 2 and d["decision_correct"].mean == pytest.approx(0.5)
    assert d["abs_error_map_at_decision"].mean == pytest.approx(((0.17 - 1.41) + (0.10 - 2.59)) / 2)
    assert d["model_idm_at_decision"].mean == pytest.approx((0.3 + 0.3) / 2)
    assert d["merged"].mean == pytest.approx(-0.5)
    names = [n for n, _, _ in metric_rows(["features"])]
    assert not any(n.startswith("model_") for n in names)
    assert [n for n, _, _ in metrics(runs[0], ["features"])] == names


def test_humans_and_jobs_must_be_positive(capsys):
    for flag in ("--humans", "--jobs"):
        with pytest.raises(SystemExit) as e:
            main(["scenario1", "--server", "http://127.0.0.1:9", flag, "0"])
        assert e.value.code == 2 and f"argument {flag}" in capsys.readouterr().err


# -- one small study in SUMO ---------------------------------------------------


def test_a_two_human_study_in_sumo_writes_the_paired_tables(base_url, tmp_path):
    import libsumo  # noqa: F401 - the `sumo` extra is required: an ImportError fails this test

    # 25 s: the decision rule acts from 20 s; two worker processes (--jobs 2).
    args = ["scenario1", "--server", base_url, "--out", str(tmp_path), "--duration", "25",
            "--humans", "2", "--jobs", "2", "--models", "features,idm", "--grid-min", "1.24",
            "--grid-count", "29"]
    if require_plan():
        args.append("--require-plan")
    assert main(args) == 0
    doc = json.loads((tmp_path / "population.json").read_text())
    for key in ("seed", "humans", "policies", "models", "rule", "mapping", "population", "runs",
                "summary", "paired", "timing"):
        assert key in doc, key
    assert doc["seed"] == 1 and doc["humans"] == 2 and doc["policies"] == ["active", "passive"]
    assert "--server URL" in doc["command"] and "--out OUT" in doc["command"]
    assert doc["population"] == [
        {"index": h.index, "v0": h.v0, "time_gap": h.time_gap, "a_max": h.a_max, "b": h.b}
        for h in population(1, 2)]
    assert [(r["human"], r["policy"]) for r in doc["runs"]] == [(0, "active"), (0, "passive"),
                                                               (1, "active"), (1, "passive")]
    for r in doc["runs"]:
        assert r["failure"] is None and r["collisions"] == [] and r["steps"] == 250
        assert r["truth"] == doc["population"][r["human"]]["v0"]
        d = r["decision"]
        assert d["correct"] == (d["influence"] == (r["truth"] >= 23.0))
        assert d["influence"] == (d["map"] >= 23.0)  # the estimate the rule acted on
        assert sum(d["models"].values()) == pytest.approx(1.0, abs=1e-6)
        assert d["covered"] == (d["interval"][0] <= r["truth"] <= d["interval"][1])
        assert r["end"]["width"] == pytest.approx(r["end"]["interval"][1] - r["end"]["interval"][0])
        if require_plan():
            assert r["plan_available"] is not False
            assert (r["plan_calls"] > 0) == (r["policy"] == "active" or d["influence"])
    metric_names = {n for n, _, _ in metric_rows(["features", "idm"])}
    assert "model_idm_at_decision" in metric_names
    for p in ("active", "passive"):
        assert set(doc["summary"][p]) == metric_names
        assert doc["summary"][p]["decision_correct"]["n"] == 2
        assert set(doc["summary"][p]["collision"]) == {"mean", "ci95", "n"}
    paired = doc["paired"]["active-vs-passive"]
    assert set(paired) == metric_names and paired["entropy_at_decision"]["n"] == 2
    assert len(doc["timing"]["runs"]) == 4 and doc["timing"]["jobs"] == 2
    md = (tmp_path / "population.md").read_text()
    for text in ("## Per policy", "## Paired differences active − passive", "## Per human",
                 "decision right", "\\|MAP − truth\\| at decision", "P(idm) at decision", "human changed lanes",
                 "robot min speed, whole run", "collision", "4 runs, 0 with a collision, 0 failed.",
                 "interval covers v0 at decision", "covered at decision or flagged up to it",
                 "fit flagged at some step of the run", "evidence weight η at decision",
                 "SUMO IDM humans"):
        assert text in md, text


# -- the vType, for every SUMO model -------------------------------------------


def test_the_default_human_vtype_is_todays_idm_exactly():
    from coax_client.sumo.network import IdmType

    assert IdmType().xml("h", "0,0,1") == (
        '  <vType id="h" vClass="passenger" carFollowModel="IDM" accel="0.73" decel="1.67" '
        'emergencyDecel="9.0" tau="1.5" minGap="2.0" delta="4.0" maxSpeed="25.0" speedFactor="1" '
        'speedDev="0" sigma="0.0" length="5.0" laneChangeModel="LC2013" lcSpeedGain="1.0" '
        'lcKeepRight="1.0" lcAssertive="1.0" color="0,0,1"/>\n')


@pytest.mark.parametrize("model", ["IDM", "IDMM", "EIDM", "Krauss", "KraussOrig1", "KraussPS", "KraussX",
                                   "SmartSK", "Daniel1", "PWagner2009", "BKerner", "Wiedemann", "W99",
                                   "ACC", "CACC", "CC"])
def test_every_model_gets_the_common_attributes_and_only_the_idm_family_gets_delta(model):
    from coax_client.sumo.network import IdmType

    xml = IdmType(accel=1.1, decel=1.9, tau=1.2, max_speed=27.5, sigma=0.5, delta=3.0,
                  car_follow_model=model).xml("h", "0,0,1")
    assert f'carFollowModel="{model}"' in xml
    for attr in ('accel="1.1"', 'decel="1.9"', 'tau="1.2"', 'maxSpeed="27.5"', 'sigma="0.5"', 'minGap="2.0"',
                 'emergencyDecel="9.0"'):
        assert attr in xml, (model, attr)
    assert ('delta="3.0"' in xml) == (model in ("IDM", "IDMM", "EIDM"))
    assert ('lanesCount="2"' in xml) == (model == "CC")  # SUMO refuses CC without it


def test_an_unknown_or_unrunnable_model_is_refused_where_the_vtype_is_made():
    from coax_client.sumo.network import IdmType

    with pytest.raises(ValueError, match="unknown SUMO car-following model 'krauss'"):
        IdmType(car_follow_model="krauss")  # SUMO's spelling only; the CLI maps letter case
    with pytest.raises(ValueError, match="Euler"):
        IdmType(car_follow_model="Rail")


# -- honesty: the interval, the fit test, the evidence weight -------------------


def _estimate(lo=None, hi=None, flagged=None, p=None, weight=None):
    from coax_client import Estimate

    d = {"map": {"desired_velocity": 24.0}, "mean": {"desired_velocity": 24.0}}
    if lo is not None:
        d["level"] = 0.9
        d["intervals"] = {"desired_velocity": {"lower": lo, "upper": hi}}
    if flagged is not None:
        d["fit"] = {"window": 50, "observations": 50, "flagged": flagged, "out_of_grid": 0,
                    **({} if p is None else {"p_value": p})}
    if weight is not None:
        d["evidence"] = {"correlation": 0.9, "weight": weight}
    return Estimate.from_dict(d)


def test_each_step_records_the_estimates_interval_fit_and_evidence_weight_or_nan_without_them():
    import math

    from coax_client.sumo.scenario1 import honesty_of

    assert honesty_of(_estimate(21.7, 25.4, True, 0.003, 0.05)) == {
        "ci_lower": 21.7, "ci_upper": 25.4, "fit_flagged": True, "fit_p_value": 0.003, "evidence_weight": 0.05}
    early = honesty_of(_estimate(21.7, 25.4, False, None, 1.0))  # no p-value before 10 residuals
    assert early["fit_flagged"] is False and math.isnan(early["fit_p_value"])
    old = honesty_of(_estimate())  # a server without intervals, fit or evidence
    assert old["fit_flagged"] is False
    assert all(math.isnan(old[k]) for k in ("ci_lower", "ci_upper", "fit_p_value", "evidence_weight"))


def _records(truth, rows):
    """StepRecords of a run: rows of (map, lower, upper, flagged)."""
    from coax_client.sumo.scenario1 import StepRecord

    return [StepRecord(t=round(0.1 * n, 6), step=n, mode="passive", command="hold", robot_x=0.0, robot_v=20.0,
                       robot_a=0.0, human_x=0.0, human_v=20.0, human_a=0.0, human_a_sumo=0.0, human_lane=0,
                       human_leader="", human_gap=float("nan"), map=m, mean=m, entropy=0.5, jsd_step=0.0,
                       truth=truth, ci_lower=lo, ci_upper=hi, fit_flagged=f,
                       fit_p_value=0.001 if f else 0.5, evidence_weight=0.1)
            for n, (m, lo, hi, f) in enumerate(rows)]


def test_a_run_reports_coverage_width_and_fit_at_the_decision_and_at_the_end():
    from coax_client.sumo.population import Human, measure
    from coax_client.sumo.scenario1 import Scenario1, Scenario1Config

    human = Human(0, 26.0, 1.5, 0.73, 1.67)
    run = Scenario1(client=None, config=Scenario1Config(duration=0.5, decide_min_s=0.0))
    # The decision at t = 0.3 s acts on the estimate after step 2's observation: it
    # covers 26; the fit test flagged at step 1 (before it), not at step 2; the end
    # (step 4) is [27, 30], which does not cover 26, flagged again.
    run.records = _records(26.0, [(20.0, 15.0, 33.0, False), (22.0, 19.0, 27.0, True),
                                  (24.0, 23.0, 27.5, False), (28.0, 26.5, 30.0, False),
                                  (28.5, 27.0, 30.0, True)])
    run.decision_t = 0.3
    r = measure(run, run.summary(), human, "active", None)
    d = r["decision"]
    assert d["interval"] == [23.0, 27.5] and d["covered"] is True and d["width"] == pytest.approx(4.5)
    assert d["fit_flagged"] is False and d["fit_flagged_by"] is True and d["fit_p_value"] == 0.5
    assert d["evidence_weight"] == 0.1
    assert r["end"]["covered"] is False and r["end"]["interval"] == [27.0, 30.0] and r["end"]["fit_flagged"]
    assert r["fit_flagged_ever"] is True
    values = {name: v for name, _, v in metrics(r, ["features"])}
    assert values["covered_at_decision"] == 1.0 and values["covered_end"] == 0.0
    assert values["fit_flagged_at_decision"] == 0.0 and values["fit_flagged_by_decision"] == 1.0
    assert values["covered_or_flagged"] == 1.0 and values["fit_flagged_ever"] == 1.0
    assert values["width_end"] == pytest.approx(3.0)
    summary = run.summary()
    assert summary["fit_flagged_ever"] is True and summary["fit_flagged_first_t"] == pytest.approx(0.1)
    assert summary["final_honesty"]["covered"] is False


def _honest_run(human, policy, covered, flagged_by, width=4.0):
    r = _run(human, policy, 25.0, True, True, 24.83, 0.9, True)
    r["decision"].update({"interval": [20.0, 20.0 + width], "covered": covered, "width": width,
                          "fit_flagged": flagged_by, "fit_flagged_by": flagged_by, "fit_p_value": 0.2,
                          "evidence_weight": 0.1})
    r["end"] = {"interval": [20.0, 24.0], "covered": covered, "width": 4.0, "fit_flagged": False,
                "fit_p_value": 0.3, "evidence_weight": 0.1}
    r["fit_flagged_ever"] = flagged_by
    return r


def test_the_summary_gives_coverage_and_covered_or_flagged_with_wilson_intervals_and_pairs_them():
    from coax_client.sumo.stats import wilson

    runs = []
    # Active: covered, covered, flagged (not covered), neither; passive: none covered, one flagged.
    for i, (a_cov, a_flag, p_cov, p_flag) in enumerate([(True, False, False, False), (True, False, False, True),
                                                        (False, True, False, False), (False, False, False, False)]):
        runs += [_honest_run(i, "active", a_cov, a_flag, 3.0), _honest_run(i, "passive", p_cov, p_flag, 6.0)]
    summary, paired = summarise(runs, 4, ["features"])
    assert summary["active"]["covered_at_decision"] == wilson(2, 4)
    assert summary["active"]["covered_or_flagged"] == wilson(3, 4)
    assert summary["passive"]["covered_or_flagged"] == wilson(1, 4)
    assert summary["active"]["width_at_decision"].mean == pytest.approx(3.0)
    d = paired["active-vs-passive"]
    assert d["covered_at_decision"].mean == pytest.approx(0.5) and d["covered_at_decision"].n == 4
    assert d["width_at_decision"].mean == pytest.approx(-3.0)
    # A run recorded without honesty fields (an older server) counts as having none.
    old = _run(0, "active", 25.0, True, True, 24.83, 0.9, True)
    values = {name: v for name, _, v in metrics(old, ["features"])}
    assert values["covered_at_decision"] != values["covered_at_decision"]  # NaN
    assert values["covered_or_flagged"] != values["covered_or_flagged"]
