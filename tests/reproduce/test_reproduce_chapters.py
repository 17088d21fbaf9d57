"""The built-in chapters' data files against real runs: chapters 2 and 5 with ``--quick`` (a few seconds each).

Chapters 2 and 5 simulate fast; every row of theirs must find its number in
the show document of its run (a renamed table or cell would make it "no
value"), and the numbers must be show --json's. Chapter 2 goes through the
command and its report; chapter 5's runs are checked without the report (its
figures cost more than its runs).
"""

import json
from pathlib import Path

from cli_run import cli

ROOT = Path(__file__).resolve().parents[2]


def test_quick_chapter_2_finds_every_number_in_show_json(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(capsys, "reproduce", "thesis", "--chapters", "2", "--quick", "--executor", "inprocess",
                         "--store", "s.sqlite", "--out", "out", "--protocols", ROOT / "protocols")
    assert code == 0, err
    doc = json.loads((tmp_path / "out" / "reproduce.json").read_text())
    assert {r["chapter"] for r in doc["rows"]} == {2}
    assert {o["how"] for o in doc["runs"]} == {"ran"} and len(doc["runs"]) == 4
    bad = [(r["quantity"], r["verdict"], r["why"]) for r in doc["rows"] if r["softlab"] is None]
    assert not bad, bad
    assert all(r["verdict"] in ("within", "outside") for r in doc["rows"])
    runs = {o["key"]: o["run_id"] for o in doc["runs"]}
    code, out, _ = cli(capsys, "show", runs["guidance"], "--store", "s.sqlite", "--json")
    show = json.loads(out)
    em = next(m["mean"] for m in show["metrics"]
              if m["metric"] == "moment_em" and m["cell"] == "current=0.41,scenario=guidance")
    row = next(r for r in doc["rows"] if r["quantity"].startswith("electromagnet moment"))
    assert row["softlab"] == em and row["verdict"] == "within"  # Eq. 2.6 with the thesis's N, i, S
    links = [r["docs"] for r in doc["rows"]]
    assert all(x.startswith("docs/ch2_magnetics.md#") for x in links)
    page = (tmp_path / "out" / "reproduce.html").read_text()
    assert "Design chart of magnetic guidance" in page  # the ch. 2 section among the runs' own
    import re

    hrefs = set(re.findall(r'href="([^"#]+)#results-beside-the-thesis-untuned"', page))
    assert hrefs and all((tmp_path / "out" / h).resolve() == ROOT / "docs" / "ch2_magnetics.md" for h in hrefs)


def test_quick_chapter_5_finds_every_number_in_show_json(capsys, tmp_path):
    from softlab.plugins import get_plugin_manager
    from softlab.report.build import load_run
    from softlab.reproduce import collect_chapters
    from softlab.reproduce.report import rows_for
    from softlab.reproduce.run import plan_jobs, run_jobs
    from softlab.store.read import read_store

    pm = get_plugin_manager()
    (ch,) = [c for c in collect_chapters(pm) if c.number == 5]
    store = str(tmp_path / "s.sqlite")
    jobs, order, known = plan_jobs([ch], ROOT / "protocols", store, quick=True)
    assert len(jobs) == 3
    run_jobs(jobs, known, "inprocess", pm=pm, quiet=True)
    assert {o.status for o in order} == {"done"}
    with read_store(store) as r:
        shows = {o.run_id: load_run(r, o.run_id, pm).show for o in order}
    rows = rows_for(ch, known, shows, tmp_path, ROOT)
    bad = [(x["quantity"], x["verdict"], x["why"]) for x in rows if x["softlab"] is None]
    assert not bad, bad
    code, out, _ = cli(capsys, "show", known[(5, "exp2_precision")].run_id, "--store", store, "--json")
    fp1 = next(q for q in json.loads(out)["questionnaires"] if q["item"] == "FP1")["percent"]["at the beginning"]
    assert next(x for x in rows if x["quantity"].startswith("FP1 difficult"))["softlab"] == fp1
