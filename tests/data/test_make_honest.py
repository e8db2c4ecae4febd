"""Holds tests/data/honest.json to its generator and the generator to hand-checkable facts.

    python3 -m pytest tests/data -q
"""

from __future__ import annotations

import json
import math
import pathlib
import sys

import pytest

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import make_honest as mh  # noqa: E402

DV = {"min": 0, "max": 36, "count": 30, "scale": "linear"}
STEP = 36 / 29


def close(a, b, path="") -> None:
    """Same structure; numbers equal to 1e-12 relative (numpy's summation order may
    differ by an ulp between builds)."""
    assert type(a) is type(b) or {type(a), type(b)} <= {int, float}, path
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            close(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=1e-12, abs=1e-300), path
    else:
        assert a == b, path


def test_committed_file_is_what_the_script_writes(tmp_path):
    out = tmp_path / "honest.json"
    assert mh.main(["make_honest.py", str(out)]) == 0
    close(json.loads(out.read_text()), json.loads((HERE / "honest.json").read_text()))


def test_a_point_mass_gives_its_cell():
    m = [0.0] * 30
    m[16] = 1.0
    iv = mh.interval(DV, m, 0.9)
    assert iv["lower"] == pytest.approx(15.5 * STEP)
    assert iv["upper"] == pytest.approx(16.5 * STEP)
    assert iv["sd"] == 0.0


def test_the_lowest_cell_is_cut_at_zero_and_the_highest_is_not():
    lo, hi = mh.cells(DV, cut_at_zero=True)
    assert lo[0] == 0.0 and hi[0] == pytest.approx(STEP / 2)
    assert hi[-1] == pytest.approx(36 + STEP / 2)
    a_lo, a_hi = mh.cells(mh.ACTIONS, cut_at_zero=False)
    assert a_lo[0] == pytest.approx(-4.125) and a_hi[-1] == pytest.approx(2.125)


def test_a_log_grid_and_its_geometric_cells():
    g = {"min": 0.1, "max": 10, "count": 5, "scale": "log"}
    assert list(mh.grid_values(g)) == pytest.approx([0.1, 10**-0.5, 1, 10**0.5, 10])
    assert mh.grid_values(g)[-1] == 10.0
    lo, hi = mh.cells(g, cut_at_zero=True)
    assert lo[2] == pytest.approx(10**-0.25) and hi[2] == pytest.approx(10**0.25)
    assert lo[0] == pytest.approx(10**-1.25) and hi[-1] == pytest.approx(10**1.25)


def test_the_docs_interval_example():
    m = [0.0] * 30
    m[17], m[18], m[19], m[20] = 0.04, 0.06, 0.80, 0.10
    iv = mh.interval(DV, m, 0.9)
    assert (iv["lower"], iv["upper"]) == pytest.approx((17.5 * STEP, 20.5 * STEP))


def test_pit_of_a_true_value_spreads_a_cell_uniformly():
    m = [0.0] * 30
    m[10] = 1.0
    assert mh.pit_of_true_value(DV, m, 10 * STEP) == pytest.approx(0.5)
    assert mh.pit_of_true_value(DV, m, 9.5 * STEP) == pytest.approx(0.0)
    assert mh.pit_of_true_value(DV, m, 36.0) == pytest.approx(1.0)


def test_fit_examples_by_hand():
    # Σz² = 50 on 50 degrees of freedom; Σz = 0.
    assert mh.fit_p_value([1.0, -1.0] * 25) == pytest.approx(2 * 0.473398468556, rel=1e-9)
    # Σz = 40: 2·min(...) of the two-sided normal tail at 40/√50.
    assert mh.fit_p_value([0.8] * 50) == pytest.approx(4 * 0.5 * math.erfc(40 / math.sqrt(50) / math.sqrt(2)))


def test_evidence_example_by_hand():
    # docs/model.md §4.6: 21 residuals of 1 make two batches with S = 20, V = 1.
    e = mh.evidence([1.0] * 21)
    tau = (2 * 20 + 10) / (2 * 1 + 10)
    assert e["weight"] == pytest.approx(1 / tau) == pytest.approx(0.24)
    assert e["correlation"] == pytest.approx((tau - 1) / (tau + 1))
    # Before the first batch, τ̂ = 1 whatever the residuals.
    assert mh.evidence([0.5, 0.4, -0.2]) == pytest.approx({"correlation": 0.0, "weight": 1.0})
    assert mh.evidence([]) == pytest.approx({"correlation": 0.0, "weight": 1.0})


def test_sessions_show_the_out_of_grid_action_and_eta_one_when_independent():
    doc = json.loads((HERE / "honest.json").read_text())
    a, b, c = doc["sessions"]
    warned = [s["observation"]["human_action"] for s in b["steps"] if s["expected"]["out_of_grid_warning"]]
    assert warned == [2.6]
    assert all(s["expected"]["estimate"]["evidence"]["weight"] == 1.0 for s in c["steps"])
    for session in doc["sessions"]:
        for n, step in enumerate(session["steps"], start=1):
            fit = step["expected"]["estimate"]["fit"]
            assert fit["observations"] == n and ("p_value" in fit) == (n >= 10)
            assert sum(step["expected"]["belief"]) == pytest.approx(1.0)
