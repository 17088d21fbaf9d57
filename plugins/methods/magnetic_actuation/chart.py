"""The design chart of a ``ch2_design_sweep`` run (``softlab magnet chart RUN --out chart.png``).

One panel per permanent magnet (grade × size); in each, P(guidance succeeds)
against the displacement |r|, one line per electromagnet (turns × current,
labelled with its moment N i S). matplotlib is imported inside
:func:`chart_figure` only (never at the CLI's start-up); :func:`chart_series`
is the data both the figure and the report's design-chart section
(:mod:`.report`) show.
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


def chart_series(df: Any) -> list[dict]:
    """The chart's lines: one per magnet (grade, size) and coil (turns, current), points sorted by |r|.

    Each: ``grade``, ``magnet``, ``turns``, ``current``, ``moment_em`` (A·m²),
    ``moment_pm`` (A·m²) and ``points`` [(|r| mm, P(success), force at the
    start mN)]. The figure and the report's table are both drawn from this.
    """
    out = []
    for grade, size in sorted({(str(g), str(s)) for g, s in zip(df["level.grade"], df["level.magnet"])}):
        sub = df[(df["level.grade"].astype(str) == grade) & (df["level.magnet"].astype(str) == size)]
        for (turns, current), g in sorted(sub.groupby(["level.turns", "level.current"])):
            g = g.sort_values("level.displacement_mm")
            first = g.iloc[0]
            out.append({
                "grade": grade, "magnet": size, "turns": float(turns), "current": float(current),
                "moment_em": float(first["m.moment_em"]) if "m.moment_em" in g else float("nan"),
                "moment_pm": float(first["m.moment_pm"]) if "m.moment_pm" in g else float("nan"),
                "points": [(float(d), float(p), float(f) if f == f else float("nan")) for d, p, f in
                           zip(g["level.displacement_mm"], g["m.p_success"],
                               g["m.force_start_mN"] if "m.force_start_mN" in g else [float("nan")] * len(g))],
            })
    return out


def chart_figure(series: list[dict], run_id: str):
    """The chart as a matplotlib Figure (no pyplot: safe in any process): one panel per magnet, a line per coil."""
    from matplotlib.figure import Figure

    magnets = list(dict.fromkeys((s["grade"], s["magnet"]) for s in series))
    cols = min(3, len(magnets))
    rows = -(-len(magnets) // cols)
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows))
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True)
    panel = {m: ax for m, ax in zip(magnets, axes.flat)}
    for s in series:
        ax = panel[(s["grade"], s["magnet"])]
        ax.plot([p[0] for p in s["points"]], [p[1] for p in s["points"]], marker="o",
                label=f"N={s['turns']:g}, i={s['current']:g} A ({s['moment_em']:.3g} A·m²)")
    for (grade, size), ax in panel.items():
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
    return fig


def plot_chart(trials: Any, run_id: str, out: str | Path) -> Path:
    """Write the chart (PNG, PDF or SVG by the suffix); returns the path."""
    out = Path(out)
    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise SoftlabError(f"--out {out}: the chart must be .png, .pdf or .svg")
    if not out.parent.exists():
        raise SoftlabError(f"--out {out}: the folder {out.parent} does not exist")
    fig = chart_figure(chart_series(chart_table(trials, run_id)), run_id)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    fig.savefig(out, dpi=120)
    return out


def chart_command(run: str, out: Path, store: Path | None) -> str:
    """What ``softlab magnet chart`` does: read the run, write the chart; returns the line to print."""
    from softlab.store.read import read_store

    with read_store(store) as r:
        run_id = r.resolve(run)
        trials = r.trials(run_id)
    path = plot_chart(trials, run_id, out)
    return f"design chart of {run_id} ({len(chart_table(trials, run_id))} designs) written to {path}"
