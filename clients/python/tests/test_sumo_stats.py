"""The population study's confidence intervals (``coax_client.sumo.stats``) against
the same known values as coax-sim's ``study/stats.rs`` tests."""

import math

import pytest

from coax_client.sumo import stats


def close(a, b, tol):
    return abs(a - b) <= tol


@pytest.mark.parametrize("nu, q", [
    (1, 12.706204736), (2, 4.302652730), (4, 2.776445105), (9, 2.262157163),
    (29, 2.045229642), (100, 1.983971519),
])
def test_t_quantiles_match_the_tables(nu, q):
    assert close(stats.t_quantile(0.975, nu), q, 1e-8)
    assert close(stats.t_quantile(0.025, nu), -q, 1e-8)


def test_the_t_interval_of_a_small_known_sample():
    # 1…5: mean 3, s = √2.5, s/√5 = 0.707107, t(0.975, 4) = 2.776445.
    i = stats.mean_ci([1.0, 2.0, 3.0, 4.0, 5.0])
    assert i.mean == 3.0 and i.n == 5
    assert close(i.ci95[0], 1.036757, 1e-6) and close(i.ci95[1], 4.963243, 1e-6)
    assert stats.mean_ci([2.0]) == stats.Interval(2.0, None, 1)
    assert stats.mean_ci([math.nan, None]).n == 0
    assert stats.mean_ci([1.0, 1.0, 1.0]).ci95 == (1.0, 1.0)


def test_wilson_intervals_match_hand_computation():
    lo, hi = stats.wilson(27, 30).ci95
    assert close(lo, 0.743789174, 1e-8) and close(hi, 0.965400111, 1e-8)
    lo, hi = stats.wilson(24, 30).ci95
    assert close(lo, 0.626943036, 1e-8) and close(hi, 0.904948928, 1e-8)
    lo, hi = stats.wilson(0, 10).ci95
    assert lo == 0.0 and close(hi, 0.277532800, 1e-8)
    lo, hi = stats.wilson(10, 10).ci95
    assert close(lo, 0.722467200, 1e-8) and close(hi, 1.0, 1e-12)
    assert stats.wilson(0, 0) == stats.EMPTY
    p = stats.proportion([1.0, 0.0, 1.0, math.nan])
    assert p.n == 3 and p.mean == pytest.approx(2 / 3)


def test_paired_differences_use_only_humans_both_policies_ran():
    i = stats.paired([3.0, 5.0, math.nan, 4.0], [1.0, 4.0, 2.0, 1.0])
    assert i.n == 3 and close(i.mean, 2.0, 1e-12)
    assert stats.paired([1.0, 4.0], [1.0, 4.0]).ci95 == (0.0, 0.0)
