"""`softlab report`: each section's numbers are `softlab show --json`'s, a stopped run says so at the top,
the HTML page is self-contained with alt text on every image, the Markdown's images exist, and bad
input is one error line with exit code 2."""

import json
import math
import re
import threading
from html.parser import HTMLParser
from pathlib import Path

import pytest

from cli_run import cli
from softlab.report.build import build_report, fmt
from softlab.store.read import read_store


def _show(capsys, store, rid):
    code, out, err = cli(capsys, "show", rid, "--json", "--store", store)
    assert code == 0, err
    return json.loads(out)


def _report(store, rid):
    with read_store(store) as reader:
        return build_report(reader, [rid])


def _section(part, title):
    found = [s for s in part.sections if s.title.startswith(title)]
    assert found, f"no section '{title}' in {[s.title for s in part.sections]}"
    return found[0]


def _same(a, b):
    """Equal as the JSON document gives them (None for NaN)."""
    if isinstance(a, float) and math.isnan(a):
        a = None
    if isinstance(b, float) and math.isnan(b):
        b = None
    return a == b if not isinstance(a, float) or not isinstance(b, float) else a == pytest.approx(b, rel=1e-12)


def _rows_match(table, expected_rows):
    assert len(table.rows) == len(expected_rows)
    for got, want in zip(table.rows, expected_rows):
        assert len(got) == len(want)
        assert all(_same(g, w) for g, w in zip(got, want)), (got, want)


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.imgs, self.links = [], [], []
        self.style = ""
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag == "img":
            self.imgs.append(a)
        for key in ("src", "href", "srcset", "data", "action", "poster"):
            if key in a:
                self.links.append(a[key] or "")
        self._in_style = tag == "style"

    def handle_endtag(self, tag):
        if tag == "style":
            self._in_style = False

    def handle_data(self, data):
        if self._in_style:
            self.style += data


def test_core_sections_are_the_show_documents_numbers(runs, capsys, tmp_path):
    store, ids = runs
    for label in ("ch1", "ch4", "ch5_exp2"):
        rid = ids[label]
        show = _show(capsys, store, rid)
        (part,) = _report(store, rid).runs
        success = _section(part, "Success per cell").tables[0]
        _rows_match(success, [[x["phase"], x["cell"], x["trials"], x["judged"], x["successes"], x["rate"],
                               x["ci_low"], x["ci_high"]] for x in show["success"]])
        (bars,) = _section(part, "Success per cell").figures  # the bars are the rates, the whiskers Wilson's
        ax = bars.figure.axes[0]
        judged = [x for x in show["success"] if x["judged"]]
        assert [p.get_height() for p in ax.patches] == pytest.approx([x["rate"] for x in judged], rel=1e-12)
        assert "Wilson 95 % interval" in bars.alt
        metrics = _section(part, "Metrics").tables[0]
        _rows_match(metrics, [[x["phase"], x["cell"], x["metric"], x["n"], x["mean"], x["std"], x["min"], x["max"]]
                              for x in show["metrics"]])
        assert dict(part.provenance)["seed"] == str(show["run"]["seed"])
        assert dict(part.provenance)["backend"] == show["run"]["backend"]
        # the page prints those numbers as the table formats them
        code, out, err = cli(capsys, "report", rid, "--store", store, "--out", tmp_path / label)
        assert code == 0, err
        page = (tmp_path / label / "report.html").read_text()
        for x in show["success"]:
            for key in ("rate", "ci_low", "ci_high"):
                assert f">{fmt(x[key])}<" in page, (label, key)
        for x in show["metrics"][:20]:
            assert f">{fmt(x['mean'])}<" in page, (label, x["metric"])


def test_questionnaire_percentages_are_the_show_documents(runs, capsys):
    store, ids = runs
    show = _show(capsys, store, ids["ch5_exp2"])
    assert show["questionnaires"], "the Exp. 2 protocol has a questionnaire"
    (part,) = _report(store, ids["ch5_exp2"]).runs
    tables = _section(part, "Questionnaires").tables
    assert len(tables) == len(show["questionnaires"])
    for t, q in zip(tables, show["questionnaires"]):
        assert t.title.startswith(f"{q['questionnaire']}.{q['item']}")
        _rows_match(t, [[k, v] for k, v in q["percent"].items()])
        assert f"n = {q['n']}" in t.note


def test_ch4_fig_4_7_table_and_trajectories(runs, capsys):
    store, ids = runs
    show = _show(capsys, store, ids["ch4"])
    (part,) = _report(store, ids["ch4"]).runs
    sec = _section(part, "Characterization (Fig. 4.7)")
    rows = show["method"]["characterization"]
    expected = []
    for r in rows:
        row = [r["task"], r["controller"].upper(), r["n"]]
        for k in ("t", "f", "m", "v", "w"):
            row += [r[k]["mean"], r[k]["std"]]
        expected.append(row + r["diff"] + r["maxstd"])
    _rows_match(sec.tables[0], expected)
    # one trajectory figure per task and controller (Figs. 4.5/4.6), each a PNG with alt text
    assert len(sec.figures) == len(rows) == 2
    for f in sec.figures:
        assert f.png_bytes().startswith(b"\x89PNG") and "x, y and z" in f.alt


def test_ch1_cs_table_and_fig_1_3(runs, capsys):
    store, ids = runs
    show = _show(capsys, store, ids["ch1"])
    (part,) = _report(store, ids["ch1"]).runs
    sec = _section(part, "Closure Signatures")
    t = sec.tables[0]
    mean = {(m["cell"], m["metric"]): m["mean"] for m in show["metrics"]}
    cells = list(dict.fromkeys(m["cell"] for m in show["metrics"]))
    assert [r[1] for r in t.rows] == cells
    for row in t.rows:
        for name, value in zip(t.columns[3:], row[3:]):
            assert _same(value, mean[(row[1], name)]), name
    assert {"v_cs_x", "o_h_x_mm", "thesis_angle_deg"} <= set(t.columns)
    assert len(sec.figures) == show["counts"]["final"] == 2
    assert all(f.png.startswith(b"\x89PNG") and "Closure Signature" in f.alt for f in sec.figures)


def test_ch5_comparisons_barplots_and_ellipses(runs, capsys):
    store, ids = runs
    show = _show(capsys, store, ids["ch5_exp2"])
    (part,) = _report(store, ids["ch5_exp2"]).runs
    sec = _section(part, "Posture comparison")
    comps = show["method"]["posture comparison (FingerPen − FreeFinger, paired)"]
    t = sec.tables[0]
    _rows_match(t, [[r.get(c) for c in t.columns] for r in comps])
    assert list(t.columns) == list(comps[0])
    desc = show["method"]["descriptives (per-participant means)"]
    d = [x for x in sec.tables if x.title.startswith("Descriptives")][0]
    _rows_match(d, [[r.get(c) for c in d.columns] for r in desc])
    (bars,) = sec.figures
    assert "FingerPen (yellow)" in bars.alt and bars.png_bytes().startswith(b"\x89PNG")
    ell = _section(part, "Velocity ellipses (Fig. 5.3)")
    assert ell.figures[0].png.startswith(b"\x89PNG") and {r[0] for r in ell.tables[0].rows} == {"FingerPen",
                                                                                                 "FreeFinger"}


def test_a_stopped_run_says_so_at_the_top(runs, capsys, tmp_path):
    store, ids = runs
    rid = ids["ch5_stopped"]
    code, out, err = cli(capsys, "report", rid, "--store", store, "--out", tmp_path)
    assert code == 0, err
    assert "stopped" in err  # and on the terminal
    page = (tmp_path / "report.html").read_text()
    body = page.split("<body>", 1)[1]
    banner = re.search(r'<div class="banner" role="alert">([^<]*)</div>', body)
    assert banner and "stopped" in banner.group(1) and "2 of 8 trials closed" in banner.group(1)
    assert banner.start() < body.index("<h2>") < body.index("Success per cell")
    code, out, err = cli(capsys, "report", rid, "--store", store, "--out", tmp_path, "--format", "md")
    assert code == 0, err
    md = (tmp_path / "report.md").read_text()
    first = md.index("> **Warning")
    assert "stopped" in md[first:first + 300] and first < md.index("## Run")
    # a finished run has no banner
    code, out, err = cli(capsys, "report", ids["ch5_exp1"], "--store", store, "--out", tmp_path / "done")
    assert code == 0 and 'class="banner"' not in (tmp_path / "done" / "report.html").read_text()


def test_the_html_page_is_self_contained_and_every_image_has_alt_text(runs, capsys, tmp_path):
    store, ids = runs
    code, out, err = cli(capsys, "report", ids["ch1"], ids["ch4"], "--store", store, "--out", tmp_path)
    assert code == 0, err
    assert out.strip() == str(tmp_path / "report.html")
    p = _Page()
    p.feed((tmp_path / "report.html").read_text())
    assert len(p.imgs) == 6  # two CS plots, two trajectory figures, a success chart per run
    for img in p.imgs:
        assert img.get("alt", "").strip(), img.get("src", "")[:40]
        assert img["src"].startswith("data:image/png;base64,")
    assert not [x for x in p.links if not x.startswith(("data:", "#"))], "the page refers to something outside it"
    tags = {t for t, _ in p.tags}
    assert "script" not in tags and not any(t == "link" for t, _ in p.tags)
    assert "@media" in p.style and "max-width: 100%" in p.style  # reflows to a phone's width
    assert any(t == "meta" and a.get("name") == "viewport" for t, a in p.tags)


def test_the_markdown_variant_writes_its_images_beside_it(runs, capsys, tmp_path):
    store, ids = runs
    code, out, err = cli(capsys, "report", ids["ch4"], "--store", store, "--out", tmp_path, "--format", "md")
    assert code == 0, err
    md = (tmp_path / "report.md").read_text()
    images = re.findall(r"!\[([^\]]*)\]\(([^)]+)\)", md)
    assert len(images) == 3  # the success chart and the trajectories of SP and EP
    for alt, name in images:
        assert alt.strip() and "/" not in name
        assert (tmp_path / name).read_bytes().startswith(b"\x89PNG")
    assert "| task | controller | n |" in md


def test_several_runs_get_compares_statistics(runs, capsys):
    store, ids = runs
    a, b = ids["ch5_exp1"], ids["ch5_stopped"]
    with read_store(store) as reader:
        rep = build_report(reader, [a, b])
    assert [p.run.id for p in rep.runs] == [a, b]
    titles = [s.title for s in rep.comparisons]
    assert "Comparison between the runs" in titles and "Comparison within 'posture'" in titles
    within = rep.comparisons[titles.index("Comparison within 'posture'")]
    code, out, err = cli(capsys, "compare", a, b, "--metric", "height", "--within", "posture", "--store", store,
                         "--json")
    assert code == 0, err
    want = json.loads(out)
    (t,) = [x for x in within.tables if x.title.startswith("height:")]
    assert len(t.rows) == len(want)
    for row, w in zip(t.rows, want):
        assert row[1] == w["test"] and _same(row[2], w["statistic"]) and _same(row[3], w["p"])
        assert _same(row[8], w["mean_diff"]) and row[5] == w["n"]


@pytest.mark.parametrize("args, needle", [
    (["no-such-run"], "no run 'no-such-run'"),
    (["{ch1}", "--format", "pdf"], "--format must be html or md"),
    (["{ch1}", "--out", "{file}/sub"], "cannot create the folder --out"),
    (["{ch1}", "--out", "{file}"], "is a file, not a folder"),
    (["{ch1}", "--name", "../x"], "not a plain file name"),
])
def test_bad_input_is_one_error_line_and_exit_code_2(runs, capsys, tmp_path, args, needle):
    store, ids = runs
    f = tmp_path / "a-file"
    f.write_text("")
    args = [x.format(ch1=ids["ch1"], file=f) for x in args]
    code, out, err = cli(capsys, "report", *args, "--store", store)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], err
    assert not (tmp_path / "report.html").exists()


class _BrokenReportPlugin:
    """A plugin whose report hook raises, and one returning something that is not a Section."""

    from softlab.hookspecs import hookimpl

    @staticmethod
    @hookimpl
    def report_sections(run):
        raise RuntimeError("no figure today")


class _WrongTypePlugin:
    from softlab.hookspecs import hookimpl

    @staticmethod
    @hookimpl
    def report_sections(run):
        return [{"title": "a dict, not a Section"}]


def test_a_failing_plugin_section_is_reported_and_the_others_stay(runs):
    from softlab.plugins import PluginManager

    store, ids = runs
    pm = PluginManager(extra=[("broken_report", _BrokenReportPlugin()), ("wrong_report", _WrongTypePlugin())])
    with read_store(store) as reader:
        (part,) = build_report(reader, [ids["ch1"]], pm=pm).runs
    failed = {s.source: s.text for s in part.sections if s.title.startswith("Plugin '")}
    assert "RuntimeError: no figure today" in failed["broken_report"]
    assert "instead of softlab.report.Section" in failed["wrong_report"]
    assert _section(part, "Closure Signatures").figures  # the ch. 1 section is still there


def test_a_method_without_report_sections_gets_its_summarize_tables(runs, capsys, monkeypatch):
    import softlab.report.build as build

    store, ids = runs
    show = _show(capsys, store, ids["ch5_exp1"])
    monkeypatch.setattr(build, "plugin_sections", lambda run, pm: [])
    (part,) = _report(store, ids["ch5_exp1"]).runs
    sec = _section(part, "Method tables")
    (t,) = [x for x in sec.tables if x.title.startswith("descriptives")]
    _rows_match(t, [[r.get(c) for c in t.columns] for r in show["method"]["descriptives (per-participant means)"]])


def test_a_run_stopped_before_any_trial_closed_still_gets_a_report(tmp_path, capsys):
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    root = Path(__file__).resolve().parents[2]
    box = {}
    known = threading.Event()

    def stop_at_first_trial(doc):
        if doc["type"] == "trial-start":
            # on the engine's thread: the first trial may start before start_run has returned the handle
            assert known.wait(30)
            box["h"].stop()

    store = tmp_path / "s.sqlite"
    h = start_run(load_protocol(root / "protocols" / "ch1_closures_rbo_hand2.yaml"), store=store,
                  observers=[stop_at_first_trial])
    box["h"] = h
    known.set()
    assert h.wait(60) == "stopped"
    code, out, err = cli(capsys, "report", h.run_id, "--store", store, "--out", tmp_path, "--format", "md")
    assert code == 0, err
    md = (tmp_path / "report.md").read_text()
    assert "0 of 2 trials closed" in md[:md.index("## Run")]
    assert "No trial has closed" in md
