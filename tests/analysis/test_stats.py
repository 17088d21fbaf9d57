"""Golden tests for softlab.analysis.stats against published statistics and hand formulas."""

import math

import numpy as np
import pytest

from softlab.analysis import stats as S

# Student (1908), "The probable error of a mean", Biometrika 6: Cushny & Peebles'
# hours of extra sleep for 10 patients under two drugs (R's `sleep` dataset).
SLEEP_1 = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0]
SLEEP_2 = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4]


def test_paired_t_sleep_published():
    """Published: R `t.test(extra ~ group, data = sleep, paired = TRUE)` → t = -4.0621, df = 9,
    p = 0.002833, mean difference -1.58 (Student 1908 reports the same mean 1.58 h).
    Here b − a = group 2 − group 1, so t = +4.0621."""
    r = S.paired_comparison(SLEEP_1, SLEEP_2, force="t")
    assert r.test == "paired_t"
    assert r.statistic == pytest.approx(4.0621, abs=1e-4)
    assert r.p == pytest.approx(0.002833, abs=2e-6)
    assert r.df == 9
    assert r.mean_diff == pytest.approx(1.58)
    # by hand: t = mean/(sd/sqrt(n)), and d_z = t/sqrt(n)
    d = np.subtract(SLEEP_2, SLEEP_1)
    t_hand = d.mean() / (d.std(ddof=1) / math.sqrt(d.size))
    assert r.statistic == pytest.approx(t_hand, rel=1e-12)
    assert r.d == pytest.approx(t_hand / math.sqrt(10), rel=1e-12)


def test_independent_sleep_published():
    """Published: R `t.test(extra ~ group, data = sleep)` (Welch) → t = -1.8608, df = 17.776,
    p = 0.07939; with `var.equal = TRUE` (Student) t = -1.8608, df = 18, p = 0.07919."""
    w = S.independent_comparison(SLEEP_1, SLEEP_2)
    assert w.test == "welch_t"
    assert w.statistic == pytest.approx(1.8608, abs=1e-4)
    assert w.df == pytest.approx(17.776, abs=1e-3)
    assert w.p == pytest.approx(0.07939, abs=1e-5)
    # the spread reported is the standard error: mean difference / SE = t
    assert w.mean_diff / w.spread == pytest.approx(w.statistic, rel=1e-12)
    s = S.independent_comparison(SLEEP_1, SLEEP_2, equal_var=True)
    assert s.test == "student_t" and s.df == 18
    assert s.p == pytest.approx(0.07919, abs=1e-5)


def test_thesis_pen_se_reading():
    """facts.md: the thesis's pen comparison prints 37.6 ± 11.4 with t = 3.3, so its ± is a
    standard error. Build two groups with that difference and SE and check t = diff/SE."""
    rng = np.random.default_rng(1)
    a = rng.normal(0, 1, 25)
    b = rng.normal(0, 1, 15)
    a = (a - a.mean()) / a.std(ddof=1)
    b = (b - b.mean()) / b.std(ddof=1)
    # equal sds s: SE = s*sqrt(1/25 + 1/15)
    s = 11.4 / math.sqrt(1 / 25 + 1 / 15)
    r = S.independent_comparison(a * s, b * s + 37.6)
    assert r.spread == pytest.approx(11.4, rel=1e-9)
    assert r.statistic == pytest.approx(37.6 / 11.4, rel=1e-9)  # 3.30


def test_sign_test_by_hand():
    """Sign test: two-sided binomial p = 2·Σ_{k≤min} C(n,k)/2^n, zeros dropped."""
    diff = [1.0, 2.0, -0.5, 3.0, 0.0, 4.0, 1.5, -1.0, 2.5, 0.7]
    k, p, n = S.sign_test(diff)
    assert (k, n) == (7, 9)
    hand = 2 * sum(math.comb(9, i) for i in range(0, 3)) / 2**9
    assert p == pytest.approx(hand, rel=1e-12)


def test_signed_rank_exact_by_enumeration():
    """Wilcoxon signed-rank, no ties: the exact two-sided p is the share of the 2^n sign
    assignments whose W+ is as extreme as the observed one (enumerated here by hand)."""
    diff = np.array([0.3, -1.1, 2.2, 1.7, 0.9, -0.2, 2.9, 1.4])
    ranks = np.argsort(np.argsort(np.abs(diff))) + 1
    w_plus = ranks[diff > 0].sum()
    n = diff.size
    total = n * (n + 1) / 2
    w = min(w_plus, total - w_plus)
    count = 0
    for mask in range(2**n):
        wp = sum(r for i, r in enumerate(ranks) if mask >> i & 1)
        if min(wp, total - wp) <= w:
            count += 1
    r = S.paired_comparison(np.zeros(n), diff, force="signed_rank")
    assert r.test == "wilcoxon_signed_rank"
    assert r.statistic == w
    assert r.p == pytest.approx(count / 2**n, rel=1e-12)


def test_procedure_picks_nonparametric_on_outlier_and_skew():
    """An extreme outlier (beyond 3 IQR) or non-normal differences route to the signed-rank test."""
    rng = np.random.default_rng(3)
    a = rng.normal(10, 1, 25)
    b = a + rng.normal(0.5, 1, 25)
    assert S.paired_comparison(a, b).test == "paired_t"
    b2 = b.copy()
    b2[0] = a[0] + 40.0
    r = S.paired_comparison(a, b2)
    assert r.test == "wilcoxon_signed_rank"
    assert r.extreme_outliers >= 1 or r.shapiro_p <= 0.05
    skew = a + rng.exponential(1.0, 25) ** 3
    assert S.paired_comparison(a, skew).test != "paired_t"
    assert S.paired_comparison(a, skew, nonparametric="sign").test == "sign"


def test_extreme_outliers_threshold():
    """Q1 = 1.75, Q3 = 3.25 (linear quartiles of 1..4 with repeats), IQR = 1.5: 3 IQR fence at 7.75."""
    x = [1, 2, 3, 4, 1, 2, 3, 4]
    assert not S.extreme_outliers(x + [7.7]).any()
    assert S.extreme_outliers(x + [30]).sum() == 1


def test_power_formula_limits_and_value():
    """Noncentral t: power(d=0) = alpha; n=25, d=0.5 two-sided ≈ 0.67 (G*Power reports 0.6697)."""
    # 1e-9: t.ppf and nct are iterative special functions, exact to a few 1e-16 here, not everywhere
    assert S.power_paired_t(0.0, 25) == pytest.approx(0.05, abs=1e-9)
    assert S.power_paired_t(0.5, 25) == pytest.approx(0.6697, abs=2e-3)
    assert S.power_paired_t(0.8, 40) > S.power_paired_t(0.8, 10)
    assert S.power_independent_t(0.0, 25, 15) == pytest.approx(0.05, abs=1e-9)


def _reject_rate(d, n, reps, rng):
    rej = 0
    for _ in range(reps):
        diff = rng.normal(d, 1.0, n)
        r = S.paired_comparison(np.zeros(n), diff, force="t")
        rej += r.p < 0.05
    return rej


def test_null_size_and_power_match_noncentral_t():
    """Normal differences: the rejection rate is alpha under the null and the noncentral-t power
    under d = 0.5 (n = 25), each within a 99.9 % Clopper–Pearson interval."""
    rng = np.random.default_rng(11)
    reps = 600
    k0 = _reject_rate(0.0, 25, reps, rng)
    lo, hi = S.binomial_interval(k0, reps, 0.999)
    assert lo <= 0.05 <= hi
    k1 = _reject_rate(0.5, 25, reps, rng)
    lo, hi = S.binomial_interval(k1, reps, 0.999)
    assert lo <= S.power_paired_t(0.5, 25) <= hi


def test_average_instances_and_paired_table():
    import pandas as pd

    df = pd.DataFrame({
        "participant": ["P1"] * 4 + ["P2"] * 4,
        "posture": ["a", "a", "b", "b"] * 2,
        "v": [1.0, 3.0, 5.0, 7.0, 2.0, 2.0, 4.0, np.nan],
    })
    a, b = S.paired_table(df, "v", "participant", "posture", "a", "b")
    assert list(a) == [2.0, 2.0] and list(b) == [6.0, 4.0]


def test_stars():
    assert S.stars(0.0005) == "***" and S.stars(0.01) == "**" and S.stars(0.05) == "*" and S.stars(0.2) == ""


def test_signed_rank_hollander_wolfe_published():
    """Hollander & Wolfe (1973), p. 29 (Hamilton depression scale, first and second visit; R's
    `wilcox.test` example): `wilcox.test(x, y, paired = TRUE, alternative = "greater")` gives
    V = 40, p = 0.01953, so the two-sided exact p is 0.0390625 (= 20/512). scipy reports
    min(W+, W−) = 5."""
    x = [1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30]
    y = [0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29]
    r = S.paired_comparison(y, x, force="signed_rank")  # differences x − y
    assert r.statistic == 5.0  # W− ; W+ = 45 − 5 = 40 = R's V
    assert r.p == pytest.approx(20 / 512, rel=1e-12)


def test_signed_rank_sleep_data_is_exact_by_enumeration():
    """Student's (1908) sleep data (Cushny & Peebles; R's `sleep`): differences with one zero and one tie
    (1.3 twice), n = 10 ≤ 13, so the p is the exhaustive permutation test (all 2¹⁰ sign flips): exact
    given the tied ranks, not the normal approximation. All nine non-zero differences are positive:
    only the all-positive and all-negative patterns of the nine are as extreme, p = 2/2⁹ (enumerated here)
    = 4/2¹⁰ (scipy flips the zero too). R's `wilcox.test(extra ~ group, data = sleep, paired = TRUE)`
    cannot do exact with ties and prints the normal approximation with continuity correction,
    V = 0, p = 0.009091."""
    from scipy import stats
    from scipy.stats import rankdata

    r = S.paired_comparison(SLEEP_1, SLEEP_2, force="signed_rank")
    assert r.extra["p_method"] == "permutation"
    assert r.statistic == 0.0
    d = np.subtract(SLEEP_2, SLEEP_1)
    nz = d[d != 0]
    ranks = rankdata(np.abs(nz))  # midranks: the tie shares 3.5
    w_obs = ranks[nz > 0].sum()
    total = ranks.sum()
    extreme = 0
    for mask in range(2 ** nz.size):
        wp = sum(rk for i, rk in enumerate(ranks) if mask >> i & 1)
        extreme += abs(wp - total / 2) >= abs(w_obs - total / 2) - 1e-9
    assert r.p == pytest.approx(extreme / 2 ** nz.size, rel=1e-9)
    assert r.p == pytest.approx(0.00390625, rel=1e-9)
    # the published R value is the normal approximation with continuity correction
    approx = stats.wilcoxon(SLEEP_2, SLEEP_1, zero_method="wilcox", method="asymptotic", correction=True)
    assert approx.pvalue == pytest.approx(0.009091, abs=5e-7)


def test_signed_rank_method_follows_zeros_ties_and_n():
    """exact without zeros or ties (n ≤ 50); permutation with them for n ≤ 13; normal approximation beyond."""
    rng = np.random.default_rng(8)
    distinct = rng.normal(1.0, 1.0, 20)
    assert S.signed_rank_method(distinct) == "exact"
    assert S.signed_rank_method(rng.normal(1.0, 1.0, 60)) == "asymptotic"
    tied = np.round(rng.normal(1.0, 1.0, 12), 1)
    tied[1] = tied[0]
    assert S.signed_rank_method(tied) == "permutation"
    with_zero = distinct.copy()
    with_zero[3] = 0.0
    assert S.signed_rank_method(with_zero) == "asymptotic"  # 20 > 13
    r = S.paired_comparison(np.zeros(20), with_zero, force="signed_rank")
    assert r.extra["p_method"] == "asymptotic"
    # the normal approximation by hand: zeros dropped, no ties here, no continuity correction
    nz = with_zero[with_zero != 0]
    n = nz.size
    ranks = np.argsort(np.argsort(np.abs(nz))) + 1
    w_plus = ranks[nz > 0].sum()
    z = (w_plus - n * (n + 1) / 4) / math.sqrt(n * (n + 1) * (2 * n + 1) / 24)
    from scipy.stats import norm

    assert r.p == pytest.approx(2 * norm.sf(abs(z)), rel=1e-9)
