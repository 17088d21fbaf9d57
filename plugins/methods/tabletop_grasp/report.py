"""The ch. 1 tabletop section of ``softlab report``: success per object (and alignment) as bars, with the labels.

Numbers come from the run's show document (the method's ``summarize``
tables, so report and ``softlab show`` agree): the table of grasps per
object with the count of each outcome label, and a bar chart of the success
rate per object, one bar per alignment where the run compares them (Table
1.3's CS vs S). matplotlib is imported inside the figure function only.
"""

from __future__ import annotations

from typing import Any

from .tables import TITLE


def success_bars(rows: list[dict]) -> Any:
    """Bars of the success rate per object, grouped by alignment; each bar says successes/trials."""
    from matplotlib.figure import Figure

    objects = list(dict.fromkeys(str(r.get("object", "")) for r in rows))
    aligns = list(dict.fromkeys(str(r.get("alignment", "")) for r in rows))
    width = 0.8 / max(1, len(aligns))
    fig = Figure(figsize=(max(5.0, 0.8 * len(objects) * max(1, len(aligns)) + 1.5), 3.6))
    ax = fig.add_subplot()
    for j, a in enumerate(aligns):
        xs, hs, texts = [], [], []
        for i, obj in enumerate(objects):
            r = next((r for r in rows if str(r.get("object", "")) == obj and str(r.get("alignment", "")) == a), None)
            if r is None or r.get("rate") is None:
                continue
            xs.append(i + (j - (len(aligns) - 1) / 2) * width)
            hs.append(float(r["rate"]))
            texts.append(str(r["successes"]))
        ax.bar(xs, hs, width=width * 0.95, label=(a.upper() + "-alignment") if a else None)
        for x, h, s in zip(xs, hs, texts):
            ax.text(x, h + 0.02, s, ha="center", va="bottom", fontsize=7)
    ax.set_xticks(range(len(objects)), [o.replace("_", "\n") for o in objects], fontsize=7)
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("success rate")
    ax.grid(True, axis="y", alpha=0.3)
    if any(aligns):
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def sections(run: Any) -> list:
    """The ch. 1 tabletop section of a run of ``tabletop_grasp``."""
    from softlab.report import Figure, Section, Table

    method = run.show.get("method") or {}
    rows = method.get(TITLE) or []
    if not rows:
        return [Section("Tabletop grasps (Tables 1.2-1.4)", "No trial of this run has closed yet.")]
    tables = [Table.from_records(rows, "Grasps per object",
                                 "successes / trials that closed; the other columns count the trials that ended "
                                 "with each outcome label (error: a fault ended the trial)")]
    if method.get("per alignment"):
        tables.append(Table.from_records(method["per alignment"], "Per alignment"))
    n = len(rows)
    fig = Figure(alt=f"Bar chart of the success rate of {n} object/alignment cell(s), each bar labelled with its "
                     "successes over trials", figure=success_bars(rows),
                 caption="Success per object (held during the whole lift, §1.3.2); one bar per alignment.")
    return [Section("Tabletop grasps (Tables 1.2-1.4)",
                    f"{method.get('total', '')} grasps held during the lift. Each failure carries the label of the "
                    "first failure mode of §1.4.1 its evidence meets (see the method's judge).", tables, [fig])]
