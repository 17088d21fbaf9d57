"""The ch. 5 sections of ``softlab report``: the posture comparisons with Fig. 5.7's barplots, and Fig. 5.3's ellipses.

The tables are :mod:`.tables`' (read from the run's show document, so
report and show agree). The barplots draw the descriptives (mean and sd
across participants, after averaging each participant's instances) per
phase and figure, FingerPen in yellow and FreeFinger in blue as the thesis
colours them, with the paired test's stars (*, **, ***: p ≤ 0.05, 0.01,
0.001). Fig. 5.3 (the hand model's velocity ellipsoids and their
writing-plane ellipses, §5.3) is drawn by the human-hand plugin's
``manipulability_figure`` at the default posture; it does not depend on the
run. matplotlib is imported inside the figure functions only.
"""

from __future__ import annotations

from typing import Any

COLORS = {"fingerpen": "#e0a800", "freefinger": "#1f5fbf"}  # as the thesis's figures (Fig. 5.3, 5.7)
LABELS = {"fingerpen": "FingerPen", "freefinger": "FreeFinger"}
UNITS = {"mean_err": "mm", "max_err": "mm", "std_err": "mm", "time": "s", "height": "mm", "width": "mm"}
COMPARISONS = "posture comparison (FingerPen − FreeFinger, paired)"
WORKSPACE = "workspace reduction (Fig. 5.4c)"
DESCRIPTIVES = "descriptives (per-participant means)"


def _options(run: Any):
    from .method import FingerPenOptions

    try:
        return FingerPenOptions.model_validate(run.method_options)
    except Exception:  # options a newer plugin no longer accepts: the defaults name the variables
        return FingerPenOptions()


def barplot_figure(desc: list[dict], comps: list[dict], postures: list[str], figure_key: str, posture_key: str,
                   metrics: list[str], phases: list[str] = ()) -> Any:
    """One panel per metric: bars per phase and figure, one per posture, sd as error bars, stars where p ≤ 0.05."""
    import numpy as np
    from matplotlib.figure import Figure

    groups = list(dict.fromkeys((d.get("phase", ""), str(d.get(figure_key, ""))) for d in desc))
    order = {p: i for i, p in enumerate(phases)}  # the protocol's phase order (pre-training first)
    groups.sort(key=lambda g: order.get(g[0], len(order)))
    value = {(d.get("phase", ""), str(d.get(figure_key, "")), str(d.get(posture_key)), d["metric"]): d for d in desc}
    stars = {(c["phase"], str(c["figure"]), c["metric"]): c.get("sig") or "" for c in comps}
    cols = 2 if len(metrics) > 1 else 1
    rows = (len(metrics) + cols - 1) // cols
    fig = Figure(figsize=(max(7.0, 1.1 * len(groups) * cols), 3.2 * rows))
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    x = np.arange(len(groups))
    width = 0.8 / max(1, len(postures))
    for ax, m in zip(axes, metrics):
        tops = np.zeros(len(groups))
        for k, p in enumerate(postures):
            d = [value.get((ph, f, p, m)) for ph, f in groups]
            mean = np.array([np.nan if v is None or v["mean"] is None else v["mean"] for v in d], float)
            sd = np.array([np.nan if v is None or v["sd"] is None else v["sd"] for v in d], float)
            ax.bar(x + (k - (len(postures) - 1) / 2) * width, mean, width, yerr=np.nan_to_num(sd), capsize=3,
                   color=COLORS.get(p, None), label=LABELS.get(p, p))
            tops = np.fmax(tops, np.nan_to_num(mean + np.nan_to_num(sd)))
        for i, (ph, f) in enumerate(groups):
            s = stars.get((ph, f, m), "")
            if s:
                ax.text(x[i], tops[i] * 1.03, s, ha="center", va="bottom", fontsize=11)
        ax.set_xticks(x, [f"{f}\n{ph.replace('_', ' ')}" if len({g[0] for g in groups}) > 1 else f for ph, f in groups],
                      fontsize=8)
        ax.set_ylabel(f"{m} ({UNITS[m]})" if m in UNITS else m)
        ax.set_ylim(0, max(1e-9, float(np.nanmax(tops)) * 1.18 if np.isfinite(tops).any() else 1.0))
        ax.grid(True, axis="y", alpha=0.3)
    for ax in axes[len(metrics):]:
        ax.set_axis_off()
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle("mean and sd across participants; * p ≤ 0.05, ** p ≤ 0.01, *** p ≤ 0.001 (paired test)")
    fig.tight_layout()
    return fig


def ellipse_section() -> Any:
    """Fig. 5.3: FingerPen and FreeFinger velocity ellipsoids and their writing-plane sections and projections."""
    import tempfile
    from pathlib import Path

    from softlab.report import Figure, Section, Table
    from softlab_plugins.hands.human_hand import manipulability as m
    from softlab_plugins.hands.human_hand.plot import manipulability_figure

    reports = {p: m.analyze(p) for p in ("fingerpen", "freefinger")}
    rows = []
    for p, rep in reports.items():
        for kind in ("section", "projection"):
            e = rep.get(kind)
            if e:
                rows.append([LABELS[p], kind, 1e3 * e["semi_axes"][0], 1e3 * e["semi_axes"][1], e["major_angle_deg"],
                             1e3 * e["ray_transverse"], 1e3 * e["ray_longitudinal"]])
    with tempfile.TemporaryDirectory() as tmp:
        png = manipulability_figure(reports, Path(tmp) / "fig53.png").read_bytes()
    return Section(
        "Velocity ellipses (Fig. 5.3)",
        "The hand model's velocity ellipsoids at the index tip (Eqs. 5.1, 5.2, 5.4, 5.5) at the default postures, "
        "and their writing-plane ellipses: sections (the finger stays on the plane, solid) and projections (dashed). "
        "They come from the hand model, not from the run.",
        [Table(["posture", "ellipse", "major (mm/s)", "minor (mm/s)", "major axis angle (deg)",
                "ray transverse (mm/s)", "ray longitudinal (mm/s)"], rows, "Writing-plane ellipses",
               "semi-axes per unit joint-velocity norm (rad/s)")],
        [Figure(alt="Velocity ellipsoids of the FingerPen (a) and FreeFinger (b) postures drawn at the index tip over "
                    "the hand's bones, and (c) their writing-plane ellipses superimposed, FingerPen in yellow and "
                    "FreeFinger in blue", png=png,
                caption="As Fig. 5.3: (a) FingerPen, (b) FreeFinger, (c) the writing-plane ellipses.")])


def sections(run: Any) -> list:
    """The ch. 5 sections of a run of ``fingerpen_study``."""
    from softlab.report import Figure, Section, Table

    from .tables import TRACE_METRICS, WORD_METRICS

    o = _options(run)
    method = run.show.get("method") or {}
    comps, desc = method.get(COMPARISONS) or [], method.get(DESCRIPTIVES) or []
    out = []
    tables, figures = [], []
    if comps:
        tables.append(Table.from_records(comps, "Paired comparisons, FingerPen − FreeFinger"))
    if method.get(WORKSPACE):
        tables.append(Table.from_records(method[WORKSPACE], "Workspace reduction (Fig. 5.4c)",
                                         "occupied workspace read as the word's bounding-box area"))
    if desc:
        tables.append(Table.from_records(desc, "Descriptives (per-participant means)"))
        present = list(dict.fromkeys(d["metric"] for d in desc))
        for title, names, alt_what in (("Fig. 5.7", TRACE_METRICS, "tracing errors and time"),
                                       ("Fig. 5.4", WORD_METRICS, "word height, width and time")):
            metrics = [m for m in names if m in present]
            if not metrics or (names is WORD_METRICS and not {"height", "width"} & set(metrics)) or (
                    names is TRACE_METRICS and not {"mean_err", "max_err", "std_err"} & set(metrics)):
                continue
            figures.append(Figure(
                alt=f"Barplots of the {alt_what} ({', '.join(metrics)}) per figure and phase: mean and sd across "
                    "participants for FingerPen (yellow) and FreeFinger (blue), with stars where the paired test "
                    "finds a difference",
                figure=barplot_figure(desc, comps, list(o.postures), o.figure_variable, o.posture_variable, metrics,
                                      [p.name for p in getattr(run.protocol, "phases", None) or []]),
                caption=f"As {title}: {alt_what}, FingerPen (yellow) and FreeFinger (blue)."))
    if tables or figures:
        out.append(Section("Posture comparison (§5.4)",
                           "Each participant's instances are averaged first; then the paired procedure (Shapiro–Wilk "
                           "on the differences and an outlier check: paired t, else the non-parametric test). "
                           "Differences are FingerPen − FreeFinger.", tables, figures))
    if {"fingerpen", "freefinger"} <= set(map(str, o.postures)):
        out.append(ellipse_section())
    return out
