"""Summary tables of `softlab show`: Wilson intervals against a published table, counts and cells."""

import math

import pandas as pd
import pytest

from softlab.analysis.tables import metric_summary, status_counts, success_table, wilson_interval


@pytest.mark.parametrize("k,n,lo,hi", [(81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605),
                                       (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718)])
def test_wilson_interval_matches_newcombe_1998(k, n, lo, hi):
    """Newcombe (1998), Statistics in Medicine 17:857, Table I, method 3 (score interval without
    continuity correction); also scipy's binomtest(...).proportion_ci(method="wilson")."""
    a, b = wilson_interval(k, n)
    assert (round(a, 4), round(b, 4)) == (lo, hi)
    assert all(math.isnan(x) for x in wilson_interval(0, 0))


def _trials():
    rows = []
    for i, (phase, lv, status, final, succ, m) in enumerate([
        ("a", "x", "done", True, True, 1.0), ("a", "x", "failed", False, None, None),
        ("a", "x", "done", True, False, 3.0), ("a", "y", "done", True, True, 5.0),
        ("b", "y", "cutoff", False, None, None), ("b", "y", "done", True, None, 7.0),
        ("b", "y", "skipped", True, None, None),
    ]):
        rows.append({"index": i, "phase": phase, "level.v": lv, "status": status, "final": final,
                     "cutoff": status == "cutoff", "success": succ, "m.t": m})
    df = pd.DataFrame(rows)
    df["success"] = df["success"].astype("boolean")
    return df


def test_success_counts_only_final_done_trials_and_judged_ones():
    t = {(r["phase"], r["cell"]): r for r in success_table(_trials())}
    assert (t[("a", "v=x")]["successes"], t[("a", "v=x")]["judged"]) == (1, 2)
    assert t[("a", "v=y")]["rate"] == 1.0
    assert t[("b", "v=y")]["judged"] == 0 and math.isnan(t[("b", "v=y")]["rate"])


def test_metric_summary_and_status_counts():
    m = {(r["phase"], r["cell"]): r for r in metric_summary(_trials())}
    assert m[("a", "v=x")]["mean"] == 2.0 and m[("a", "v=x")]["std"] == pytest.approx(math.sqrt(2))
    assert m[("a", "v=x")]["n"] == 2
    c = status_counts(_trials())
    assert c == {"attempts": 7, "final": 5, "cutoff": 1,
                 "by_status": {"cutoff": 1, "done": 4, "failed": 1, "skipped": 1}}
