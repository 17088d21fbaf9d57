"""Summary tables of a run's trials: status counts, success per phase and cell, metric means and spreads.

Inputs are the DataFrame of ``StoreReader.trials(run)`` (one row per
attempt). Success and metrics are summarised over *final* attempts with
status "done" (a retried trial counts once, cut-off attempts never); status
counts cover every attempt. The success interval is Wilson's score interval
(95 %), which stays inside [0, 1] and behaves at 0/n and n/n, unlike the
normal approximation.
"""

from __future__ import annotations

import math
from typing import Any

Z95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion; (nan, nan) when n = 0."""
    if n <= 0:
        return (math.nan, math.nan)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def level_columns(trials) -> list[str]:
    return [c for c in trials.columns if str(c).startswith("level.")]


def metric_columns(trials) -> list[str]:
    return [c for c in trials.columns if str(c).startswith("m.")]


def with_cell(trials):
    """A copy with a "cell" column: the trial's levels as "var=level,..." (empty when no variables)."""
    df = trials.copy()
    cols = level_columns(df)
    if cols:
        df["cell"] = df[cols].astype(str).apply(
            lambda r: ",".join(f"{c[len('level.'):]}={v}" for c, v in zip(cols, r)), axis=1)
    else:
        df["cell"] = ""
    return df


def finished(trials):
    """Final attempts that ran to the end (status "done")."""
    if trials.empty:
        return trials
    return trials[(trials["final"] == True) & (trials["status"] == "done")]  # noqa: E712


def status_counts(trials) -> dict[str, Any]:
    """Counts of every attempt's status, plus trials closed (final) and cut-off attempts."""
    if trials.empty:
        return {"attempts": 0, "final": 0, "cutoff": 0, "by_status": {}}
    return {
        "attempts": int(len(trials)),
        "final": int(trials["final"].sum()),
        "cutoff": int(trials["cutoff"].sum()),
        "by_status": {str(k): int(v) for k, v in trials["status"].value_counts().sort_index().items()},
    }


def success_table(trials) -> list[dict]:
    """Per phase and cell: trials judged, successes, rate and its Wilson 95 % interval."""
    df = with_cell(finished(trials))
    rows = []
    if df.empty:
        return rows
    for (phase, cell), g in df.groupby(["phase", "cell"], sort=False):
        judged = g["success"].dropna()
        n, k = int(len(judged)), int(judged.astype(bool).sum())
        lo, hi = wilson_interval(k, n)
        rows.append({"phase": phase, "cell": cell, "trials": int(len(g)), "judged": n, "successes": k,
                     "rate": (k / n) if n else math.nan, "ci_low": lo, "ci_high": hi})
    return rows


def metric_summary(trials) -> list[dict]:
    """Per phase, cell and metric: n, mean, standard deviation (ddof=1), min and max."""
    df = with_cell(finished(trials))
    rows = []
    if df.empty:
        return rows
    mcols = metric_columns(df)
    for (phase, cell), g in df.groupby(["phase", "cell"], sort=False):
        for c in mcols:
            v = g[c].astype(float).dropna()
            if v.empty:
                continue
            rows.append({"phase": phase, "cell": cell, "metric": c[2:], "n": int(len(v)), "mean": float(v.mean()),
                         "std": float(v.std(ddof=1)) if len(v) > 1 else math.nan, "min": float(v.min()),
                         "max": float(v.max())})
    return rows
