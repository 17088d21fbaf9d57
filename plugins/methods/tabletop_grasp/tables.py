"""The tables ``softlab show`` prints for a tabletop-grasp run (as the thesis's Tables 1.2–1.4 count them).

One row per object (and alignment, and closure where the run varies them):
successes over the trials that closed, the rate, and how many trials ended
with each outcome label (:data:`.judge.LABELS`; ``error`` counts trials that
failed with a fault). A second table sums per alignment (Exp. 2: CS 90 % vs
S 42.5 %), a third per phase. Only final attempts count.
"""

from __future__ import annotations

from typing import Any

from .judge import LABELS

TITLE = "grasps per object (thesis Tables 1.2-1.4; simulation untuned)"


def _final(trials: Any) -> Any:
    df = trials
    if "final" in df:
        df = df[df["final"].fillna(False).astype(bool)]
    return df


def _row(t: Any, labels: list[str]) -> dict:
    done = t[t["status"] == "done"] if "status" in t else t
    ok = int(sum(bool(x) for x in done["success"].dropna())) if "success" in done else 0
    row: dict[str, Any] = {"successes": f"{ok}/{len(t)}", "rate": round(ok / len(t), 3) if len(t) else None}
    outcome = t["outcome"].fillna("") if "outcome" in t else None
    for lab in labels:
        row[lab] = int((outcome == lab).sum()) if outcome is not None else 0
    if outcome is not None:
        errors = int((~outcome.isin(LABELS)).sum())
        if errors:
            row["error"] = errors
    return row


def summarize(trials: Any, by: tuple[str, ...] = ("object", "alignment", "closure")) -> dict:
    """The tables of the module docstring from the store's trials DataFrame."""
    if trials is None or len(trials) == 0:
        return {}
    df = _final(trials)
    if len(df) == 0:
        return {}
    present = set(df["outcome"].fillna("")) if "outcome" in df else set()
    labels = [lab for lab in LABELS if lab in present and lab != "success"]
    keys = [f"level.{k}" for k in by if f"level.{k}" in df]
    out: dict[str, Any] = {}
    rows = []
    groups = df.groupby(keys, sort=False) if keys else [((), df)]
    for key, t in groups:
        key = key if isinstance(key, tuple) else (key,)
        rows.append({**{c[len("level."):]: v for c, v in zip(keys, key)}, **_row(t, labels)})
    out[TITLE] = rows
    if "level.alignment" in df:
        out["per alignment"] = [{"alignment": a, **_row(t, labels)} for a, t in df.groupby("level.alignment", sort=False)]
    if "phase" in df and df["phase"].nunique() > 1:
        out["per phase"] = [{"phase": p, **_row(t, labels)} for p, t in df.groupby("phase", sort=False)]
    out["total"] = _row(df, labels)["successes"]
    return out
