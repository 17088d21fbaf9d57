"""The ch. 2 section of ``softlab report``: the design chart of a ``magnetic_design_sweep`` run (§2.2.1, §2.4).

The chart (``softlab magnet chart``'s figure: P(guidance succeeds) against
the displacement |r|, one panel per permanent magnet, one line per coil) and
a table of the same points, both drawn from :func:`.chart.chart_series` of
the run's final done trials, the rows ``softlab show --json`` summarises
(its ``p_success`` metric per cell). A run with no finished design yet gets
a section saying so. matplotlib is imported inside the figure function only.
"""

from __future__ import annotations

from typing import Any

COLUMNS = ["grade", "magnet (mm)", "turns", "current (A)", "m_em (A·m²)", "m_pm (A·m²)", "|r| (mm)",
           "P(success)", "force at start (mN)"]


def design_rows(series: list[dict]) -> list[list]:
    """One row per point of the chart, in the chart's order (magnet, coil, |r|)."""
    return [[s["grade"], s["magnet"], s["turns"], s["current"], s["moment_em"], s["moment_pm"], d, p, f]
            for s in series for d, p, f in s["points"]]


def design_chart_section(run: Any) -> Any:
    """The design chart and its table for a design-sweep run (a Section)."""
    from softlab.errors import SoftlabError
    from softlab.report import Figure, Section, Table
    from softlab_plugins.methods.magnetic_actuation.chart import chart_figure, chart_series, chart_table

    title = "Design chart of magnetic guidance (§2.2.1, §2.4)"
    try:
        df = chart_table(run.final_trials(), run.id)
    except SoftlabError as exc:
        return Section(title, f"No chart: {exc.message}.")
    series = chart_series(df)
    magnets = len({(s["grade"], s["magnet"]) for s in series})
    best = max(series, key=lambda s: (sum(p for _, p, _ in s["points"]), s["moment_pm"]))
    text = (f"{len(df)} designs: {magnets} permanent magnet(s) (grade × size) and "
            f"{len({(s['turns'], s['current']) for s in series})} electromagnet(s) (turns × current). "
            "Each point is the Monte-Carlo probability that the fingertip's electromagnet reaches the target's "
            "magnet from a displacement |r| (Eq. 2.2's damped dynamics, docs/ch2_magnetics.md). "
            f"Highest P summed over |r|: {best['grade']} {best['magnet']} mm with N = {best['turns']:g}, "
            f"i = {best['current']:g} A.")
    fig = chart_figure(series, run.id)
    alt = (f"Design chart: {magnets} panel(s), one per permanent magnet (grade and size), each plotting the "
           "probability that guidance succeeds (0 to 1) against the displacement |r| in mm, one line per "
           f"electromagnet ({len(series)} lines in all); the same points are in the table above")
    table = Table(COLUMNS, design_rows(series), "the chart's points",
                  "P(success): the trial's p_success metric (softlab show's metric table, one trial per design)")
    return Section(title, text, [table], [Figure(alt=alt, figure=fig,
                                                 caption="P(guidance succeeds) against |r|, one panel per magnet, "
                                                         "one line per coil (N i S in the legend).")])
