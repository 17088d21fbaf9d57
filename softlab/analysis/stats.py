"""Statistics for comparing conditions: paired (within-subject) and independent (between-group) tests.

Generic on purpose: nothing here knows a chapter, a hand or a metric. Arrays
in, small result records out; scipy does the distributions.

The procedure for paired data is the one usual in HCI studies (and the
thesis's ch. 5): average each participant's instances first (one value per
participant and condition), then look at the paired differences:

1. Shapiro–Wilk on the differences (normal when p > alpha) and a boxplot check
   for *extreme* outliers (beyond 3 IQR from the quartiles, SPSS's "extreme"
   boxplot points);
2. both fine → paired t-test; otherwise a non-parametric test on the
   differences.

Non-parametric choice. "Wilcoxon Sign test" is ambiguous: the *sign test*
uses only the signs of the differences; the *Wilcoxon signed-rank test*
(Wilcoxon 1945) also uses their ranks and assumes the differences are
symmetric about their median. softlab uses the signed-rank test by default:
it is the test that carries Wilcoxon's name, it is SPSS's default for two
related samples (the thesis's tool), and its asymptotic relative efficiency
against the t-test is 0.955 under normality versus 0.637 for the sign test.
Where the differences are clearly asymmetric (the signed-rank test's own
assumption fails) ``nonparametric="sign"`` selects the sign test.

Effect size: Cohen's d for paired data, d_z = mean(diff) / sd(diff) (sample
sd, ddof = 1), so t = d_z·√n. For independent groups, Cohen's d with the
pooled sd.

Independent groups: Welch's t-test by default. It does not assume equal
variances, its type-I error stays at the nominal rate when variances and
group sizes both differ (25 vs 15 participants in a typical follow-up), and
its power loss against Student's test when variances are equal is negligible
(Delacre, Lakens & Leys 2017). Student's test is available (``equal_var=True``).
The reported spread of the difference is its standard error, the quantity
whose ratio to the difference is t.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np


@dataclass
class TestResult:
    """One comparison: which test, why, the statistic, p, effect size and sample sizes."""

    test: str  # "paired_t", "wilcoxon_signed_rank", "sign", "welch_t", "student_t", "none"
    reason: str
    statistic: float
    p: float
    d: float  # Cohen's d_z (paired) or pooled-sd d (independent)
    n: int  # pairs (paired) or total participants (independent)
    mean_diff: float  # mean of (b - a) for paired, mean(b) - mean(a) for independent
    spread: float  # sd of the differences (paired) or standard error of the difference (independent)
    df: float = float("nan")
    shapiro_p: float = float("nan")
    extreme_outliers: int = 0
    n_a: int = 0
    n_b: int = 0
    mean_a: float = float("nan")
    mean_b: float = float("nan")
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict:
        out = asdict(self)
        for k, v in list(out.items()):
            if isinstance(v, float) and not math.isfinite(v):
                out[k] = None
        return out

    @property
    def significant(self) -> bool:
        return bool(math.isfinite(self.p) and self.p < 0.05)


def _clean(x: Iterable[float]) -> np.ndarray:
    a = np.asarray(list(x) if not isinstance(x, np.ndarray) else x, dtype=float).ravel()
    return a


# -- building blocks ------------------------------------------------------------------
def extreme_outliers(x: Sequence[float], k: float = 3.0) -> np.ndarray:
    """Mask of values beyond ``k`` IQR below Q1 or above Q3 (k = 3: boxplot "extreme" points).

    Quartiles are the linear-interpolation ones (numpy's default); SPSS draws
    its boxplots with Tukey's hinges, which differ from them by less than one
    order statistic, so a borderline point may be classed differently.
    """
    a = _clean(x)
    if a.size < 4:
        return np.zeros(a.shape, dtype=bool)
    q1, q3 = np.percentile(a, [25, 75])
    iqr = q3 - q1
    return (a < q1 - k * iqr) | (a > q3 + k * iqr)


def cohens_dz(diff: Sequence[float]) -> float:
    """Cohen's d for paired data: mean(diff) / sd(diff), sample sd (ddof = 1)."""
    d = _clean(diff)
    if d.size < 2:
        return float("nan")
    sd = d.std(ddof=1)
    if sd == 0:
        return float("nan") if d.mean() == 0 else math.copysign(float("inf"), d.mean())
    return float(d.mean() / sd)


def cohens_d_independent(a: Sequence[float], b: Sequence[float]) -> float:
    """Cohen's d for two independent groups: (mean b − mean a) / pooled sd."""
    x, y = _clean(a), _clean(b)
    nx, ny = x.size, y.size
    if nx < 2 or ny < 2:
        return float("nan")
    pooled = math.sqrt(((nx - 1) * x.var(ddof=1) + (ny - 1) * y.var(ddof=1)) / (nx + ny - 2))
    return float((y.mean() - x.mean()) / pooled) if pooled > 0 else float("nan")


def sign_test(diff: Sequence[float]) -> tuple[float, float, int]:
    """Two-sided exact sign test on the differences; zeros are dropped.

    Returns (number of positive differences, p, number of non-zero differences).
    """
    from scipy import stats

    d = _clean(diff)
    d = d[d != 0]
    n = int(d.size)
    if n == 0:
        return 0.0, 1.0, 0
    k = int((d > 0).sum())
    return float(k), float(stats.binomtest(k, n, 0.5).pvalue), n


def shapiro(x: Sequence[float]) -> float:
    """Shapiro–Wilk p-value (nan below 3 values or when all values are equal)."""
    from scipy import stats

    a = _clean(x)
    if a.size < 3 or np.ptp(a) == 0:
        return float("nan")
    return float(stats.shapiro(a).pvalue)


# -- comparisons ----------------------------------------------------------------------
def paired_comparison(
    a: Sequence[float],
    b: Sequence[float],
    *,
    alpha: float = 0.05,
    outlier_k: float = 3.0,
    nonparametric: str = "signed_rank",
    force: str | None = None,
) -> TestResult:
    """Compare condition b against condition a on the same participants (differences b − a).

    ``force`` ("t", "signed_rank" or "sign") skips the choice; otherwise the
    procedure of the module docstring picks the test and says why.
    """
    from scipy import stats

    if nonparametric not in ("signed_rank", "sign"):
        raise ValueError("nonparametric must be 'signed_rank' or 'sign'")
    x, y = _clean(a), _clean(b)
    if x.shape != y.shape:
        raise ValueError(f"paired samples differ in length: {x.size} vs {y.size}")
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    diff = y - x
    n = int(diff.size)
    base = dict(
        n=n, n_a=n, n_b=n,
        mean_a=float(x.mean()) if n else float("nan"),
        mean_b=float(y.mean()) if n else float("nan"),
        mean_diff=float(diff.mean()) if n else float("nan"),
        spread=float(diff.std(ddof=1)) if n > 1 else float("nan"),
        d=cohens_dz(diff),
    )
    if n < 3:
        return TestResult("none", f"only {n} complete pairs (need 3)", float("nan"), float("nan"), **base)
    sw = shapiro(diff)
    n_out = int(extreme_outliers(diff, outlier_k).sum())
    if force:
        choice = {"t": "t", "signed_rank": "signed_rank", "sign": "sign"}[force]
        reason = f"forced {choice}"
    elif not math.isfinite(sw):
        choice, reason = nonparametric, "differences are all equal: Shapiro–Wilk undefined"
    elif sw <= alpha:
        choice, reason = nonparametric, f"Shapiro–Wilk p = {sw:.3g} ≤ {alpha}: differences not normal"
    elif n_out:
        choice, reason = nonparametric, f"{n_out} extreme outlier(s) beyond {outlier_k:g} IQR"
    else:
        choice = "t"
        reason = f"Shapiro–Wilk p = {sw:.3g} > {alpha}, no extreme outliers"
    if choice == "t":
        res = stats.ttest_rel(y, x)
        return TestResult("paired_t", reason, float(res.statistic), float(res.pvalue), df=float(n - 1),
                          shapiro_p=sw, extreme_outliers=n_out, **base)
    if choice == "sign":
        k, p, m = sign_test(diff)
        return TestResult("sign", reason, k, p, shapiro_p=sw, extreme_outliers=n_out,
                          extra={"nonzero": m}, **base)
    nz = diff[diff != 0]
    if nz.size == 0:
        return TestResult("wilcoxon_signed_rank", reason + "; all differences zero", 0.0, 1.0,
                          shapiro_p=sw, extreme_outliers=n_out, **base)
    method = signed_rank_method(diff)
    res = stats.wilcoxon(y, x, zero_method="wilcox",
                         method=stats.PermutationMethod(n_resamples=np.inf) if method == "permutation" else method)
    return TestResult("wilcoxon_signed_rank", reason, float(res.statistic), float(res.pvalue),
                      shapiro_p=sw, extreme_outliers=n_out, extra={"p_method": method}, **base)


def signed_rank_method(diff) -> str:
    """How the signed-rank p is computed for these differences (zeros counted in n).

    The rules of scipy's ``method='auto'`` (scipy 1.17), made explicit so that
    the result can say which one applied and does not change with scipy:

    - ``"exact"``: no zero and no tied |d|, n ≤ 50 — the exact null
      distribution of W+;
    - ``"permutation"``: zeros or ties and n ≤ 13 — all 2ⁿ sign flips
      enumerated: the exact distribution of W+ given the tied ranks (exact,
      not an approximation; Student's sleep data, with one zero and a tie,
      get p = 4/2¹⁰);
    - ``"asymptotic"``: otherwise — the normal approximation with the tie
      correction and no continuity correction (zeros dropped, Wilcoxon's rule).
    """
    d = np.asarray(diff, dtype=float)
    nz = np.abs(d[d != 0])
    if d.size > 50:
        return "asymptotic"
    if nz.size == d.size and np.unique(nz).size == nz.size:
        return "exact"
    return "permutation" if d.size <= 13 else "asymptotic"


def independent_comparison(
    a: Sequence[float], b: Sequence[float], *, equal_var: bool = False
) -> TestResult:
    """Compare group b against group a (independent participants): Welch (default) or Student t."""
    from scipy import stats

    x, y = _clean(a), _clean(b)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    nx, ny = int(x.size), int(y.size)
    base = dict(
        n=nx + ny, n_a=nx, n_b=ny,
        mean_a=float(x.mean()) if nx else float("nan"),
        mean_b=float(y.mean()) if ny else float("nan"),
        d=cohens_d_independent(x, y),
    )
    if nx < 2 or ny < 2:
        return TestResult("none", f"groups too small ({nx}, {ny}; need 2 each)", float("nan"), float("nan"),
                          mean_diff=float("nan"), spread=float("nan"), **base)
    vx, vy = x.var(ddof=1), y.var(ddof=1)
    if equal_var:
        sp2 = ((nx - 1) * vx + (ny - 1) * vy) / (nx + ny - 2)
        se = math.sqrt(sp2 * (1 / nx + 1 / ny))
        df = float(nx + ny - 2)
        name, reason = "student_t", "equal variances assumed (Student)"
    else:
        se = math.sqrt(vx / nx + vy / ny)
        # Welch–Satterthwaite degrees of freedom
        df = (vx / nx + vy / ny) ** 2 / ((vx / nx) ** 2 / (nx - 1) + (vy / ny) ** 2 / (ny - 1)) if se > 0 else float("nan")
        name, reason = "welch_t", "independent groups; Welch does not assume equal variances"
    res = stats.ttest_ind(y, x, equal_var=equal_var)
    return TestResult(name, reason, float(res.statistic), float(res.pvalue), df=float(df),
                      mean_diff=float(y.mean() - x.mean()), spread=float(se), **base)


# -- per-participant averaging --------------------------------------------------------------
def average_instances(df: Any, value: str, by: Sequence[str]) -> Any:
    """Mean of ``value`` per group of ``by`` columns (each participant's instances averaged first).

    ``df`` is a pandas DataFrame; rows with a missing value are dropped first.
    """
    sub = df.dropna(subset=[value])
    return sub.groupby(list(by), dropna=False, sort=True)[value].mean().reset_index()


def paired_table(df: Any, value: str, subject: str, within: str, level_a: Any, level_b: Any) -> tuple[Any, Any]:
    """Per-subject means for two levels of ``within``, aligned on subjects present in both."""
    avg = average_instances(df, value, [subject, within])
    wide = avg.pivot(index=subject, columns=within, values=value)
    keys = {str(c): c for c in wide.columns}
    ca, cb = keys.get(str(level_a)), keys.get(str(level_b))
    if ca is None or cb is None:
        import pandas as pd

        return pd.Series(dtype=float), pd.Series(dtype=float)
    wide = wide[[ca, cb]].dropna()
    return wide[ca], wide[cb]


# -- power ----------------------------------------------------------------------------
def power_paired_t(d: float, n: int, alpha: float = 0.05) -> float:
    """Power of the two-sided paired t-test: P(|T| > t_crit) with T ~ noncentral t(n−1, d·√n)."""
    from scipy import stats

    if n < 2:
        return float("nan")
    df = n - 1
    crit = stats.t.ppf(1 - alpha / 2, df)
    nc = d * math.sqrt(n)
    return float(stats.nct.sf(crit, df, nc) + stats.nct.cdf(-crit, df, nc))


def power_independent_t(d: float, n_a: int, n_b: int, alpha: float = 0.05) -> float:
    """Power of the two-sided Student t-test for two groups: noncentral t(n_a+n_b−2, d·√(n_a n_b/(n_a+n_b)))."""
    from scipy import stats

    df = n_a + n_b - 2
    if df < 1:
        return float("nan")
    crit = stats.t.ppf(1 - alpha / 2, df)
    nc = d * math.sqrt(n_a * n_b / (n_a + n_b))
    return float(stats.nct.sf(crit, df, nc) + stats.nct.cdf(-crit, df, nc))


def binomial_interval(k: int, n: int, level: float = 0.99) -> tuple[float, float]:
    """Clopper–Pearson interval for a rejection rate k/n (used to judge simulated power and size)."""
    from scipy import stats

    if n == 0:
        return 0.0, 1.0
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
    return float(ci.low), float(ci.high)


def stars(p: float) -> str:
    """'*', '**', '***' for p ≤ 0.05, 0.01, 0.001 (the convention of most figures)."""
    if not math.isfinite(p):
        return ""
    return "***" if p <= 0.001 else "**" if p <= 0.01 else "*" if p <= 0.05 else ""


# -- comparisons over a trials table ----------------------------------------------------------
def usable_trials(df: Any) -> Any:
    """Final, completed, not cut-off attempts (the rows an analysis uses; the store keeps them all)."""
    if "status" in df:
        df = df[df["status"] == "done"]
    if "final" in df:
        df = df[df["final"].astype(bool)]
    if "cutoff" in df:
        df = df[~df["cutoff"].astype(bool)]
    return df


def compare_trials(
    df: Any,
    metric: str,
    *,
    within: str | None = None,
    between: str | None = None,
    paired_by: str = "participant",
    levels: Sequence[Any] | None = None,
    by: Sequence[str] | None = None,
    alpha: float = 0.05,
    nonparametric: str = "signed_rank",
    equal_var: bool = False,
) -> list[dict]:
    """Compare ``metric`` between two levels of a variable, per cell, on a store's trials table.

    ``df`` has the store's columns (``level.<var>``, ``m.<metric>``, ``phase``,
    ``participant``; a ``run`` column when several runs are combined, since
    participants of different runs are different people). Exactly one of
    ``within`` (paired by ``paired_by``) and ``between`` (independent groups).
    ``levels`` = (A, B): the difference is A − B; by default the variable's
    two levels in order of appearance. ``by``: cell columns (names without
    the ``level.`` prefix, or ``phase``); by default ``phase`` (within only)
    and every other level column that varies. Each participant's instances
    in a cell are averaged before the test. Returns one dict per cell.
    """
    from softlab.errors import SoftlabError, did_you_mean

    if (within is None) == (between is None):
        raise SoftlabError("give exactly one of --within VAR or --between VAR")
    var = within or between
    mcol, vcol = f"m.{metric}", f"level.{var}"
    metrics = sorted(c[2:] for c in df.columns if c.startswith("m."))
    variables = sorted(c[6:] for c in df.columns if c.startswith("level."))
    if mcol not in df:
        raise SoftlabError(f"no metric '{metric}' in these runs", hint=did_you_mean(metric, metrics))
    if vcol not in df:
        raise SoftlabError(f"no variable '{var}' in these runs", hint=did_you_mean(var, variables))
    df = usable_trials(df).copy()
    df[vcol] = df[vcol].astype(str)
    present = list(dict.fromkeys(df[vcol].dropna()))
    if levels:
        lv = [str(x) for x in levels]
        if len(lv) != 2:
            raise SoftlabError(f"--levels needs two levels, got {len(lv)}", hint="e.g. --levels fingerpen,freefinger")
        for x in lv:
            if x not in present:
                raise SoftlabError(f"variable '{var}' has no level '{x}' in these runs", hint=did_you_mean(x, present))
    else:
        if len(present) != 2:
            raise SoftlabError(f"variable '{var}' has {len(present)} levels here ({', '.join(present)})",
                               hint="choose two with --levels A,B")
        lv = present
    df = df[df[vcol].isin(lv)]
    subject = paired_by
    if subject not in df:
        raise SoftlabError(f"no column '{subject}' to pair by", hint=did_you_mean(subject, list(df.columns)))
    if "run" in df and df["run"].nunique() > 1:
        df["_subject"] = df["run"].astype(str) + ":" + df[subject].astype(str)
    else:
        df["_subject"] = df[subject].astype(str)
    if by is None:
        cells = (["phase"] if within and "phase" in df else []) + [
            c for c in df.columns if c.startswith("level.") and c != vcol and df[c].astype(str).nunique() > 1
        ]
    else:
        cells = []
        for c in by:
            col = c if c in df else f"level.{c}"
            if col not in df:
                raise SoftlabError(f"no column '{c}' to split by", hint=did_you_mean(c, ["phase", *variables]))
            cells.append(col)
    rows = []
    groups = df.groupby(cells, sort=False, dropna=False) if cells else [((), df)]
    for key, cell in groups:
        key = key if isinstance(key, tuple) else (key,)
        label = {c.removeprefix("level."): (v.item() if hasattr(v, "item") else v) for c, v in zip(cells, key)}
        missing = [x for x in lv if x not in set(cell[vcol])]
        if missing:
            rows.append({"cell": label, "metric": metric, "variable": var, "a": lv[0], "b": lv[1],
                         **TestResult("none", f"no '{missing[0]}' trials in this cell", float("nan"), float("nan"),
                                      float("nan"), 0, float("nan"), float("nan")).to_dict()})
            continue
        if within:
            xa, xb = paired_table(cell, mcol, "_subject", vcol, lv[1], lv[0])
            r = paired_comparison(xa.to_numpy(), xb.to_numpy(), alpha=alpha, nonparametric=nonparametric)
        else:
            avg = average_instances(cell, mcol, ["_subject", vcol])
            ga = avg[avg[vcol] == lv[1]][mcol].to_numpy()
            gb = avg[avg[vcol] == lv[0]][mcol].to_numpy()
            r = independent_comparison(ga, gb, equal_var=equal_var)
        row = {"cell": label, "metric": metric, "variable": var, "a": lv[0], "b": lv[1]}
        row.update(r.to_dict())
        # in the result, "a"/"b" are the levels: mean_a is level A's mean, the difference is A − B
        row["mean_a"], row["mean_b"] = row.pop("mean_b"), row.pop("mean_a")
        row["n_a"], row["n_b"] = row.pop("n_b"), row.pop("n_a")
        rows.append(row)
    return rows
