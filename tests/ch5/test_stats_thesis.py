"""The thesis's printed statistics (§5.4.1, §5.5) are consistent with the formulas softlab uses.

Only summary numbers are published (no raw data), so these tests rebuild datasets with exactly the
printed mean difference and spread and check that softlab's tests give the printed t, p and d.
"""

import math

import numpy as np
import pytest

from softlab.analysis import stats as S


def with_moments(n, mean, sd, seed=0):
    z = np.random.default_rng(seed).standard_normal(n)
    z = (z - z.mean()) / z.std(ddof=1)
    return mean + sd * z


@pytest.mark.parametrize("mean, sd, t, p, d", [
    (-10.3, 21.6, -2.38, 0.026, -0.5),   # §5.4.1 text height: "10.3 ± 21.6 px", p = 0.026, t = -2.38, d = -0.5
    (-17.1, 30.8, -2.77, 0.01, -0.6),    # §5.4.1 text width: "17.1 ± 30.8 px", p = 0.01, t = -2.77, d = -0.6
])
def test_exp1_printed_statistics_read_as_mean_and_sd_of_differences(mean, sd, t, p, d):
    """With n = 25 and "±" the sd of the paired differences: t = mean/(sd/5), d_z = mean/sd = t/5
    (facts.md: t ≈ d·√25). The printed t, p and d come out to their printed precision."""
    diff = with_moments(25, mean, sd)
    r = S.paired_comparison(np.zeros(25), diff, force="t")
    assert r.statistic == pytest.approx(t, abs=0.01)
    assert r.p == pytest.approx(p, abs=0.001)
    assert round(r.d, 1) == d
    assert r.statistic == pytest.approx(r.d * math.sqrt(25), rel=1e-12)


def test_pen_comparison_plus_minus_is_a_standard_error():
    """§5.5: "37.6 ± 11.4, p = 0.003, t = 3.3" for 25 FingerPen vs 15 Pen participants. As an SE,
    37.6/11.4 = 3.30 = t; with Welch's df (between 13 and 38 whatever the variances) p lies in
    [0.0021, 0.0056], which holds the printed 0.003; read as an sd, t would be far larger."""
    s = 11.4 / math.sqrt(1 / 25 + 1 / 15)
    fp = with_moments(25, 0.0, s, 1)
    pen = with_moments(15, -37.6, s, 2)
    r = S.independent_comparison(pen, fp)  # FingerPen − Pen, the width the pen saves
    assert r.spread == pytest.approx(11.4, rel=1e-9)
    assert r.statistic == pytest.approx(3.3, abs=0.01)
    from scipy import stats

    lo, hi = 2 * stats.t.sf(3.298, 38), 2 * stats.t.sf(3.298, 13)
    assert lo <= 0.003 <= hi
    assert lo <= r.p <= hi
