"""The nuisance parameters estimated (``--estimate time_gap,a_max,b``): the grids the
SUMO driver puts after the desired speed's, so that the belief estimates the T, a and
b the population draws instead of assuming the family's fixed values
(docs/model.md §1.1). They are the Rust study's (``coax-sim study --estimate``):
5 values each over the population's range of the draw (``population.py``)."""

from __future__ import annotations

from typing import Dict, List, Sequence, Tuple

from ..models import ParameterGrid
from .names import parse_names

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
    return parse_names(text, NUISANCE_RANGES, "nuisance parameter", "time_gap,a_max,b")


def nuisance_axes(names: Sequence[str]) -> List[ParameterGrid]:
    """The session's grids of the estimated nuisance parameters, in the order named."""
    return [ParameterGrid(n, *NUISANCE_RANGES[n], NUISANCE_COUNT) for n in names]
