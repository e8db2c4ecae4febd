"""Confidence intervals of the population study, as the Rust ``coax-sim study``
computes them (``clients/rust/coax-sim/src/study/stats.rs``), without SciPy.

- **Means** (:func:`mean_ci`): Student's t interval ``x̄ ± t_{0.975, n−1}·s/√n`` with
  ``s² = Σ(xᵢ − x̄)²/(n − 1)``; the quantile inverts the t CDF
  ``F(t) = 1 − ½·I_{ν/(ν+t²)}(ν/2, ½)`` (t ≥ 0; ``I`` the regularised incomplete
  beta function by its continued fraction) by bisection. n < 2 has no interval.
- **Proportions** (:func:`wilson`): Wilson's score interval
  ``(p̂ + z²/2n ± z·√(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n)``, z = Φ⁻¹(0.975), which
  stays inside [0, 1] and is not empty at k = 0 or k = n.
- **Paired differences** (:func:`paired`): dᵢ = aᵢ − bᵢ over the humans both have,
  then the t interval of the dᵢ (also for 0/1 metrics, dᵢ ∈ {−1, 0, 1}).

Non-finite values (NaN: a run without the value) are skipped; ``n`` counts the rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

#: Φ⁻¹(0.975).
Z95 = 1.959963984540054


@dataclass(frozen=True)
class Interval:
    """A summarised metric: the mean, its 95 % interval (None when n is too small)
    and the number of values."""

    mean: Optional[float]
    ci95: Optional[Tuple[float, float]]
    n: int

    def to_dict(self) -> Dict[str, Any]:
        return {"mean": self.mean, "ci95": None if self.ci95 is None else list(self.ci95), "n": self.n}


EMPTY = Interval(None, None, 0)


def _beta_cf(a: float, b: float, x: float) -> float:
    """The incomplete beta function's continued fraction (modified Lentz)."""
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c = 1.0
    d = 1.0 - qab * x / qap
    d = 1.0 / (tiny if abs(d) < tiny else d)
    h = d
    for m in range(1, 301):
        m2 = 2.0 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (tiny if abs(d) < tiny else d)
        c = 1.0 + aa / c
        c = tiny if abs(c) < tiny else c
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (tiny if abs(d) < tiny else d)
        c = 1.0 + aa / c
        c = tiny if abs(c) < tiny else c
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return h


def inc_beta(a: float, b: float, x: float) -> float:
    """The regularised incomplete beta function I_x(a, b), x ∈ [0, 1]."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _beta_cf(a, b, x) / a
    return 1.0 - front * _beta_cf(b, a, 1.0 - x) / b


def t_cdf(t: float, nu: float) -> float:
    """The CDF of Student's t with ``nu`` degrees of freedom."""
    tail = 0.5 * inc_beta(0.5 * nu, 0.5, nu / (nu + t * t))
    return 1.0 - tail if t >= 0 else tail


def t_quantile(p: float, nu: float) -> float:
    """The ``p`` quantile of Student's t, p ∈ (0, 1): bisection of :func:`t_cdf` to 1e-12."""
    if p < 0.5:
        return -t_quantile(1.0 - p, nu)
    lo, hi = 0.0, 1.0
    while t_cdf(hi, nu) < p:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if t_cdf(mid, nu) < p:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12:
            break
    return 0.5 * (lo + hi)


def _finite(xs: Sequence[Optional[float]]) -> List[float]:
    return [float(x) for x in xs if x is not None and math.isfinite(x)]


def mean_ci(xs: Sequence[Optional[float]]) -> Interval:
    """The mean of the finite values with its 95 % t interval."""
    xs = _finite(xs)
    n = len(xs)
    if n == 0:
        return EMPTY
    mean = sum(xs) / n
    if n < 2:
        return Interval(mean, None, n)
    var = sum((x - mean) ** 2 for x in xs) / (n - 1)
    half = t_quantile(0.975, n - 1) * math.sqrt(var / n)
    return Interval(mean, (mean - half, mean + half), n)


def wilson(k: int, n: int) -> Interval:
    """Wilson's 95 % interval for ``k`` successes in ``n`` trials."""
    if n == 0:
        return EMPTY
    p = k / n
    z2 = Z95 * Z95
    d = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / d
    half = Z95 * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / d
    return Interval(p, (max(0.0, centre - half), min(1.0, centre + half)), n)


def proportion(xs: Sequence[Optional[float]]) -> Interval:
    """0/1 values (non-finite ones skipped) with Wilson's interval."""
    xs = _finite(xs)
    return wilson(sum(1 for x in xs if x > 0.5), len(xs))


def paired(a: Sequence[Optional[float]], b: Sequence[Optional[float]]) -> Interval:
    """The paired difference ``a − b`` where both are finite, with its t interval."""
    d = [x - y for x, y in zip(a, b)
         if x is not None and y is not None and math.isfinite(x) and math.isfinite(y)]
    return mean_ci(d)
