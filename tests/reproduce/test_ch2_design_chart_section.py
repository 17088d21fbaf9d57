"""The ch. 2 design-chart section of ``softlab report``: it renders with alt text, its numbers are the chart's and show's."""

import json
from pathlib import Path

import pytest
from cli_run import cli

ROOT = Path(__file__).resolve().parents[2]
SMALL = {  # 2 magnets x 1 coil x 3 displacements, 6 draws each: a few seconds
    "variables.current.levels": [0.41], "variables.turns.levels": [1200],
    "variables.grade.levels": ["N35", "N52_thesis"], "variables.magnet.levels": ["10x5"],
    "method.options.samples": 6,
}


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    from softlab.engine.campaign import CampaignJob, run_job

    store = tmp_path_factory.mktemp("ch2") / "s.sqlite"
    run_id = run_job(CampaignJob(ROOT / "protocols" / "ch2_design_sweep.yaml", overrides=SMALL), store=store)
    return store, run_id


def _section(store, run_id):
    from softlab.plugins import get_plugin_manager
    from softlab.report.build import build_report
    from softlab.store.read import read_store

    with read_store(store) as r:
        rep = build_report(r, [run_id], get_plugin_manager())
    sections = [s for s in rep.runs[0].sections if s.title.startswith("Design chart")]
    assert len(sections) == 1, [s.title for s in rep.runs[0].sections]
    return rep, sections[0]


def test_the_section_s_table_is_the_chart_s_points_and_show_json_s_metric(sweep, capsys):
    from softlab.store.read import read_store
    from softlab_plugins.methods.magnetic_actuation.chart import chart_series, chart_table

    store, run_id = sweep
    _, s = _section(store, run_id)
    (table,) = s.tables
    with read_store(store) as r:
        series = chart_series(chart_table(r.trials(run_id), run_id))
    charted = [(x["grade"], x["magnet"], x["current"], d, p) for x in series for d, p, _ in x["points"]]
    col = {c: i for i, c in enumerate(table.columns)}
    shown = [(row[col["grade"]], row[col["magnet (mm)"]], row[col["current (A)"]], row[col["|r| (mm)"]],
              row[col["P(success)"]]) for row in table.rows]
    assert shown == charted and len(shown) == 6
    code, out, _ = cli(capsys, "show", run_id, "--store", store, "--json")
    assert code == 0
    show = json.loads(out)
    def levels(cell):
        return dict(part.split("=") for part in cell.split(","))

    p_by_cell = {m["cell"]: m["mean"] for m in show["metrics"] if m["metric"] == "p_success"}
    assert len(p_by_cell) == 6
    for grade, magnet, current, d, p in shown:
        (cell,) = [c for c in p_by_cell if levels(c)["grade"] == grade and float(levels(c)["displacement_mm"]) == d
                   and levels(c)["magnet"] == magnet and float(levels(c)["current"]) == current]
        assert p_by_cell[cell] == p
    em = {m["mean"] for m in show["metrics"] if m["metric"] == "moment_em"}
    assert {row[col["m_em (A·m²)"]] for row in table.rows} == em


def test_the_section_renders_with_alt_text_in_html_and_markdown(sweep, tmp_path):
    from softlab.report.render import write_report

    store, run_id = sweep
    rep, s = _section(store, run_id)
    (fig,) = s.figures
    assert "probability that guidance succeeds" in fig.alt and "2 panel(s)" in fig.alt
    page = write_report(rep, tmp_path, "html").read_text()
    assert f'alt="{fig.alt}"' in page and "Design chart of magnetic guidance" in page
    md = write_report(rep, tmp_path, "md").read_text()
    assert f"![{fig.alt}](" in md
    assert any(p.suffix == ".png" and p.stat().st_size > 1000 for p in tmp_path.iterdir())


def test_a_sweep_with_no_finished_design_says_so():
    import pandas as pd

    from softlab_plugins.methods.magnetic_actuation.report import design_chart_section

    class Run:
        id = "r"
        method = "magnetic_design_sweep"

        def final_trials(self):
            return pd.DataFrame()

    s = design_chart_section(Run())
    assert s.text.startswith("No chart: run r is not a design sweep") and not s.figures
