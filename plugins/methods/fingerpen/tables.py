"""The thesis's tables of the FingerPen study from a run's trials (thesis §5.4.1, §5.4.2, Figs. 5.4, 5.7).

Input is the store's trials DataFrame (``softlab.store.read``): level columns
``level.<var>``, metrics ``m.<name>``. Only each trial's final, completed
attempt counts. Every comparison averages each participant's instances
first, then runs the paired procedure of ``softlab.analysis.stats``
(differences are FingerPen − FreeFinger, so a negative difference means
smaller/faster/more precise with FingerPen).
"""

from __future__ import annotations

from typing import Any, Sequence

WORD_METRICS = ("height", "width", "time")
TRACE_METRICS = ("mean_err", "max_err", "std_err", "time")


def _r(v: Any) -> Any:
    """Four significant digits for the tables (the store keeps full precision)."""
    import math

    return float(f"{v:.4g}") if isinstance(v, float) and math.isfinite(v) else v


def usable(trials: Any) -> Any:
    """Final, completed attempts only (cut-off and failed attempts are kept in the store, not analysed)."""
    from softlab.analysis.stats import usable_trials

    return usable_trials(trials)


def posture_comparisons(trials: Any, *, posture_var: str = "posture", postures: Sequence[str] = ("fingerpen", "freefinger"),
                        figure_var: str = "figure", metrics: Sequence[str] | None = None,
                        subject: str = "participant") -> list[dict]:
    """One row per (phase, figure, metric) where both postures were recorded: the paired comparison."""
    from softlab.analysis.stats import paired_comparison, paired_table, stars

    df = usable(trials)
    pcol, fcol = f"level.{posture_var}", f"level.{figure_var}"
    if pcol not in df or df.empty:
        return []
    a, b = postures[1], postures[0]  # differences b − a = FingerPen − FreeFinger
    rows = []
    groups = ["phase"] + ([fcol] if fcol in df else [])
    for key, cell in df.groupby(groups, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        levels = set(cell[pcol].astype(str))
        if not {str(a), str(b)} <= levels:
            continue
        names = metrics or [m[2:] for m in cell.columns if m.startswith("m.") and m[2:] in WORD_METRICS + TRACE_METRICS]
        for m in names:
            col = f"m.{m}"
            if col not in cell or cell[col].isna().all():
                continue
            xa, xb = paired_table(cell, col, subject, pcol, a, b)
            r = paired_comparison(xa.to_numpy(), xb.to_numpy())
            rows.append({
                "phase": key[0], "figure": key[1] if len(key) > 1 else "", "metric": m,
                f"mean_{b}": _r(r.mean_b), f"mean_{a}": _r(r.mean_a), "diff": _r(r.mean_diff),
                "sd_diff": _r(r.spread), "test": r.test, "statistic": _r(r.statistic), "p": _r(r.p), "d": _r(r.d),
                "n": r.n, "sig": stars(r.p), "why": r.reason,
            })
    return rows


def workspace_reduction(trials: Any, *, posture_var: str = "posture", postures: Sequence[str] = ("fingerpen", "freefinger"),
                        subject: str = "participant") -> dict:
    """Share of participants whose word's bounding-box area is smaller with the first posture (Fig. 5.4c).

    The thesis counts "experiments leading to occupied workspace reduction";
    softlab reads "occupied workspace" as the box's area (width × height).
    """
    df = usable(trials)
    pcol = f"level.{posture_var}"
    if pcol not in df or "m.width" not in df or "m.height" not in df:
        return {}
    df = df.dropna(subset=["m.width", "m.height"]).copy()
    if df.empty:
        return {}
    df["area"] = df["m.width"] * df["m.height"]
    wide = df.groupby([subject, pcol])["area"].mean().unstack()
    a, b = str(postures[0]), str(postures[1])
    wide.columns = [str(c) for c in wide.columns]
    if a not in wide or b not in wide:
        return {}
    wide = wide[[a, b]].dropna()
    smaller = int((wide[a] < wide[b]).sum())
    return {"participants": int(len(wide)), "reduced": smaller, "increased": int(len(wide) - smaller),
            "reduced_percent": 100.0 * smaller / len(wide) if len(wide) else float("nan")}


def descriptives(trials: Any, *, by: Sequence[str], metrics: Sequence[str], subject: str = "participant") -> list[dict]:
    """Mean and sd across participants (after averaging each participant's instances) per group."""
    df = usable(trials)
    cols = [c for c in by if c in df]
    rows = []
    for m in metrics:
        col = f"m.{m}"
        if col not in df:
            continue
        per = df.dropna(subset=[col]).groupby([subject, *cols])[col].mean().reset_index()
        for key, g in per.groupby(cols, sort=False) if cols else [((), per)]:
            key = key if isinstance(key, tuple) else (key,)
            row = {c.removeprefix("level."): k for c, k in zip(cols, key)}
            row.update(metric=m, mean=float(g[col].mean()), sd=float(g[col].std(ddof=1)) if len(g) > 1 else float("nan"),
                       n=int(len(g)))
            rows.append(row)
    return rows


def format_rows(rows: list[dict], columns: Sequence[str] | None = None) -> str:
    """A plain-text table (numbers to 3 significant figures)."""
    if not rows:
        return "(no rows)"
    cols = list(columns or [c for c in rows[0] if c != "why"])

    def cell(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.3g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"
        return str(v)

    body = [[cell(r.get(c, "")) for c in cols] for r in rows]
    widths = [max(len(c), *(len(b[i]) for b in body)) for i, c in enumerate(cols)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(cols, widths))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(b, widths)) for b in body]
    return "\n".join(lines)
