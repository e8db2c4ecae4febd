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
                 "robot min speed, whole run", "collision", "4 runs, 0 with a collision, 0 failed."):
        assert text in md, text
