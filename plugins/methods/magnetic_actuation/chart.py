"""The design chart of a ``ch2_design_sweep`` run (``softlab magnet chart RUN --out chart.png``).

One panel per permanent magnet (grade × size); in each, P(guidance succeeds)
against the displacement |r|, one line per electromagnet (turns × current,
labelled with its moment N i S). matplotlib is imported inside
:func:`plot_chart` only (never at the CLI's start-up).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from softlab.errors import SoftlabError

NEEDED = ("level.current", "level.turns", "level.grade", "level.magnet", "level.displacement_mm", "m.p_success")


def chart_table(trials: Any, run_id: str):
    """The sweep's designs: one row per design (last attempt of each trial), the columns the chart needs."""
    missing = [c for c in NEEDED if c not in trials.columns]
    if trials.empty or missing:
        raise SoftlabError(f"run {run_id} is not a design sweep: it lacks {', '.join(missing) or 'trials'}",
                           hint="chart a run of protocols/ch2_design_sweep.yaml (method magnetic_design_sweep)")
    done = trials[trials["status"] == "done"].sort_values(["index", "attempt"]).drop_duplicates("index", keep="last")
    if done.empty:
        raise SoftlabError(f"run {run_id} has no finished design yet", hint="let the run finish, or resume it")
    return done


def plot_chart(trials: Any, run_id: str, out: str | Path) -> Path:
    """Write the chart (PNG, PDF or SVG by the suffix); returns the path."""
    out = Path(out)
    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise SoftlabError(f"--out {out}: the chart must be .png, .pdf or .svg")
    if not out.parent.exists():
        raise SoftlabError(f"--out {out}: the folder {out.parent} does not exist")
    df = chart_table(trials, run_id)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    magnets = sorted({(str(g), str(s)) for g, s in zip(df["level.grade"], df["level.magnet"])})
    cols = min(3, len(magnets))
    rows = -(-len(magnets) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False, sharex=True, sharey=True)
    for ax, (grade, size) in zip(axes.flat, magnets):
        sub = df[(df["level.grade"].astype(str) == grade) & (df["level.magnet"].astype(str) == size)]
        for (turns, current), g in sorted(sub.groupby(["level.turns", "level.current"])):
            g = g.sort_values("level.displacement_mm")
            m = g["m.moment_em"].iloc[0] if "m.moment_em" in g else float("nan")
            ax.plot(g["level.displacement_mm"], g["m.p_success"], marker="o",
                    label=f"N={turns:g}, i={current:g} A ({m:.3g} A·m²)")
        ax.set_title(f"{grade}, {size} mm", fontsize=9)
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(magnets):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("displacement |r| (mm)")
    for ax in axes[:, 0]:
        ax.set_ylabel("P(guidance succeeds)")
    axes.flat[0].legend(fontsize=6, loc="lower left")
    fig.suptitle(f"Magnetic guidance design chart — {run_id}", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def chart_command(run: str, out: Path, store: Path | None) -> str:
    """What ``softlab magnet chart`` does: read the run, write the chart; returns the line to print."""
    from softlab.store.read import read_store

    with read_store(store) as r:
        run_id = r.resolve(run)
        trials = r.trials(run_id)
    path = plot_chart(trials, run_id, out)
    return f"design chart of {run_id} ({len(chart_table(trials, run_id))} designs) written to {path}"
