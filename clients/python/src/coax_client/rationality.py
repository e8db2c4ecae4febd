"""β estimated: the log-spaced ``rationality`` grid that the SUMO driver and the
highway-env example put after the desired speed's, from ``--rationality-grid
MIN:MAX:COUNT`` (docs/model.md §1.1–1.2)."""

from __future__ import annotations

import argparse
import math
from typing import List, Optional, Tuple

from .models import ParameterGrid

RationalityGrid = Tuple[float, float, int]
"""(min, max, count) of β's log-spaced grid."""


def parse_rationality_grid(text: str) -> RationalityGrid:
    """``--rationality-grid MIN:MAX:COUNT`` (an argparse ``type``): 0 < MIN < MAX, COUNT ≥ 2."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        lo, hi, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected MIN:MAX:COUNT (e.g. 0.1:10:5); got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi and count >= 2):
        raise argparse.ArgumentTypeError(f"need 0 < MIN < MAX (finite) and COUNT ≥ 2; got {text!r}")
    return lo, hi, count


def rationality_axis(grid: Optional[RationalityGrid]) -> List[ParameterGrid]:
    """The session's β axis when β is estimated (none when it is fixed)."""
    if grid is None:
        return []
    lo, hi, count = grid
    return [ParameterGrid("rationality", lo, hi, count, scale="log")]
