"""The nuisance parameters estimated (``--estimate time_gap,a_max,b``): the grids the
SUMO driver puts after the desired speed's, so that the belief estimates the T, a and
b the population draws instead of assuming the family's fixed values
(docs/model.md §1.1). They are the Rust study's (``coax-sim study --estimate``):
5 values each over the population's range of the draw (``population.py``)."""

from __future__ import annotations

import argparse
from typing import Dict, List, Sequence, Tuple

from ..models import ParameterGrid

NUISANCE_COUNT = 5
"""Values per nuisance grid."""

NUISANCE_RANGES: Dict[str, Tuple[float, float]] = {
    "time_gap": (1.0, 2.0),  # T, s: the population's U(1, 2)
    "a_max": (0.6, 1.2),     # a, m/s²: U(0.6, 1.2)
    "b": (1.2, 2.0),         # b, m/s²: U(1.2, 2.0)
}
"""Each nuisance parameter's grid range: the population's range of its draw."""


def parse_estimate(text: str) -> List[str]:
    """``--estimate NAME[,NAME]`` (an argparse ``type``): known names, each once."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    known = ", ".join(NUISANCE_RANGES)
    if not names:
        raise argparse.ArgumentTypeError(f"no parameter given (known: {known})")
    for n in names:
        if n not in NUISANCE_RANGES:
            raise argparse.ArgumentTypeError(f"{n!r} is not a nuisance parameter (known: {known})")
        if names.count(n) > 1:
            raise argparse.ArgumentTypeError(f"{n!r} is listed twice")
    return names


def nuisance_axes(names: Sequence[str]) -> List[ParameterGrid]:
    """The session's grids of the estimated nuisance parameters, in the order named."""
    return [ParameterGrid(n, *NUISANCE_RANGES[n], NUISANCE_COUNT) for n in names]
