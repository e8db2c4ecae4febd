"""Holds tests/data/influence.json to its generator and the generator's sets to hand-checked
facts.

    python3 -m pytest tests/data -q
"""

from __future__ import annotations

import json
import pathlib
import sys

import numpy as np
import pytest

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import make_influence as mi  # noqa: E402
from test_make_honest import close  # noqa: E402


def test_committed_file_is_what_the_script_writes(tmp_path):
    out = tmp_path / "influence.json"
    assert mi.main(["make_influence.py", str(out)]) == 0
    close(json.loads(out.read_text()), json.loads((HERE / "influence.json").read_text()))


def test_the_followed_and_credible_sets_by_hand():
    b = np.array([0.1, 0.5, 0.0005, 0.3, 0.0995])
    # Left out after 0.5, 0.3, 0.1, 0.0995: 0.0005 ≤ 10⁻³.
    f, w = mi.followed_set(b)
    assert f == [1, 3, 0, 4] and w == pytest.approx(b[f] / b[f].sum())
    assert mi.credible_set(b, 0.8) == [1, 3]
    assert mi.credible_set(b, 0.9) == [1, 3, 0]


def test_the_followed_set_is_capped_at_64():
    f, w = mi.followed_set(np.full(100, 0.01))
    assert f == list(range(64)) and w.sum() == pytest.approx(1.0)
