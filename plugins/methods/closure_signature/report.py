"""The ch. 1 sections of ``softlab report``: the Closure Signature of each closure and its plot (Fig. 1.3).

The table holds the CS the trials recorded (the run's show document: v_CS,
o_h, λ_min, the fit's residual and, where the thesis gives one, the angle
and distance to its CS). The plots redraw Fig. 1.3 from the recorded
``points`` stream (initial and final reference points, the CS line at o_h,
Eq. 1.3 refitted on the stored samples) with :func:`.plot.plot_cs`.
"""

from __future__ import annotations

from typing import Any

CS_METRICS = ("v_cs_x", "v_cs_y", "v_cs_z", "o_h_x_mm", "o_h_y_mm", "o_h_z_mm", "lambda_min", "residual_mm",
              "thesis_angle_deg", "thesis_o_h_distance_mm")


def cs_table(show: dict) -> Any:
    """One row per phase and closure cell: the mean of each CS metric (one trial per cell in the thesis's design)."""
    from softlab.report import Table

    cells = list(dict.fromkeys((m["phase"], m["cell"]) for m in show.get("metrics", [])))
    value = {(m["phase"], m["cell"], m["metric"]): m["mean"] for m in show.get("metrics", [])}
    names = [n for n in CS_METRICS if any((p, c, n) in value for p, c in cells)]
    n = {(m["phase"], m["cell"]): m["n"] for m in show.get("metrics", []) if m["metric"] == "v_cs_x"}
    rows = [[p, c, n.get((p, c)), *[value.get((p, c, k)) for k in names]] for p, c in cells]
    return Table(["phase", "cell", "n", *names], rows, "Closure Signatures (means per cell)",
                 "v_CS is a unit direction (a line: its sign is arbitrary); o_h in mm in the wrist frame.")


def _points(columns) -> list[str]:
    return [c[:-2] for c in columns if c.endswith("_x") and f"{c[:-2]}_y" in columns and f"{c[:-2]}_z" in columns]


def cs_figures(run: Any) -> list:
    """Fig. 1.3 for each final done trial: top and side views of the points and the CS."""
    import tempfile
    from pathlib import Path

    import numpy as np

    from softlab.report import Figure

    from .model import closure_signature
    from .plot import plot_cs

    if "points" not in run.streams():
        return []
    df = run.final_trials()
    stream = run.stream("points")
    figures = []
    for _, r in df.sort_values("index").iterrows():
        s = stream[(stream["index"] == r["index"]) & (stream["attempt"] == r["attempt"])]
        s = s.dropna(axis=1, how="all")  # the stream holds every closure's points; this trial tracked its own
        names = _points(list(s.columns))
        if len(s) < 3 or not names:
            continue
        traj = np.stack([s[[f"{n}_{a}" for a in "xyz"]].to_numpy(float) for n in names], axis=1)
        if not np.isfinite(traj).all():
            continue
        cs = closure_signature(traj, points=names)
        closure = r.get("level.closure", "")
        with tempfile.TemporaryDirectory() as tmp:
            path = plot_cs(traj, cs, Path(tmp) / "cs.png", title=f"trial {int(r['index'])}: {closure}", points=names)
            png = path.read_bytes()
        figures.append(Figure(
            alt=f"Closure Signature of trial {int(r['index'])} ({closure}): top (x-y) and side (x-z) views in mm of "
                f"{len(names)} reference points, initial positions as circles, final as stars, and the CS line "
                "through o_h",
            png=png,
            caption=f"Trial {int(r['index'])}, {closure}: as Fig. 1.3 (CS refitted on the {len(s)} stored frames)."))
    return figures


def sections(run: Any) -> list:
    """The ch. 1 section of a run of ``closure_signature``."""
    from softlab.report import Section

    return [Section("Closure Signatures (Fig. 1.3)",
                    "Each closure's CS: the direction v_CS and the point o_h of Eq. 1.3, from the tracked reference "
                    "points; the thesis's CS where it reports one for this hand and closure.",
                    [cs_table(run.show)], cs_figures(run))]
