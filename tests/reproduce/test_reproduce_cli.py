"""``softlab reproduce thesis`` on a test chapter: its numbers are show --json's, gaps are reported, bad input exits 2."""

import json

import pytest
import reproduce_env
from cli_run import cli


@pytest.fixture
def chapter(tmp_path, monkeypatch):
    """The test chapter (98) set up in tmp_path: its protocols folder, a store, an output folder."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("FAKE_THESIS_FILES", raising=False)
    reproduce_env.protocols(tmp_path / "protocols")
    with reproduce_env.plugin_manager() as pm:
        yield pm


def _reproduce(capsys, *args):
    return cli(capsys, "reproduce", "thesis", "--store", "s.sqlite", "--out", "out", "--executor", "thread", *args)


def _show(capsys, run_id):
    code, out, _ = cli(capsys, "show", run_id, "--store", "s.sqlite", "--json")
    assert code == 0
    return json.loads(out)


def test_the_report_s_numbers_are_those_of_show_json_of_the_same_runs(chapter, capsys, tmp_path):
    code, out, err = _reproduce(capsys)
    assert code == 0, err
    assert out.strip().endswith("reproduce.html")
    assert "[6/6] done" in err and "ch98 a:" in err  # a progress line per trial, named by chapter and protocol
    doc = json.loads((tmp_path / "out" / "reproduce.json").read_text())
    rows = {r["quantity"]: r for r in doc["rows"]}
    runs = {r["key"]: r for r in doc["runs"]}
    show_a = _show(capsys, runs["a"]["run_id"])
    show_b = _show(capsys, runs["b"]["run_id"])
    # recomputed by hand from show --json, not by the code under test
    succ = sum(c["successes"] for c in show_a["success"]) / sum(c["judged"] for c in show_a["success"])
    assert rows["success over every cell of a"]["softlab"] == succ
    assert rows["mean draw of a"]["softlab"] == show_a["method"]["mean_draw"]["all"]
    fast = [m["mean"] for m in show_b["metrics"] if m["metric"] == "draw" and "speed=fast" in m["cell"]]
    assert len(fast) == 1 and rows["mean draw of b, fast cells"]["softlab"] == fast[0]
    for r in doc["rows"]:
        if r["softlab"] is not None:
            assert r["difference"] == r["softlab"] - r["thesis"]
    # each verdict follows the stated band
    r = rows["mean draw of a"]
    assert r["verdict"] == ("within" if abs(r["softlab"] - 0.5) <= 0.005 else "outside")
    assert rows["mean draw of b, fast cells"]["verdict"] == "no band"
    page = (tmp_path / "out" / "reproduce.html").read_text()
    assert "Thesis beside softlab" in page and "Chapter 98: A test chapter" in page
    assert f"{r['softlab']:.4g}" in page
    assert 'href="../docs/reproduce.md#what-a-row-says"' not in page  # no docs folder here: the path as text
    assert "docs/reproduce.md#what-a-row-says" in page
    assert f"Run {runs['a']['run_id']}" in page  # and every run's own sections follow


def test_a_missing_protocol_is_reported_not_a_crash(chapter, capsys, tmp_path):
    code, out, err = _reproduce(capsys)
    assert code == 0, err
    assert "ch98 later: not built (fake_not_built.yaml is not in protocols" in err
    doc = json.loads((tmp_path / "out" / "reproduce.json").read_text())
    later = next(r for r in doc["rows"] if r["protocol"] == "later")
    assert later["verdict"] == "not built" and later["softlab"] is None
    assert next(o for o in doc["runs"] if o["key"] == "later")["how"] == "not built"
    missing = next(r for r in doc["rows"] if r["quantity"] == "a number softlab does not compute")
    assert missing["verdict"] == "no value" and "no key 'nothing'" in missing["why"]
    page = (tmp_path / "out" / "reproduce.html").read_text()
    assert "not built: fake_not_built.yaml is not in protocols" in page


def test_a_second_reproduce_reuses_every_finished_run(chapter, capsys, tmp_path):
    from softlab.store.read import read_store

    assert _reproduce(capsys)[0] == 0
    first = json.loads((tmp_path / "out" / "reproduce.json").read_text())
    code, _, err = _reproduce(capsys)
    assert code == 0
    assert "0 to run (0 resumed), 2 reused" in err and "] done" not in err
    again = json.loads((tmp_path / "out" / "reproduce.json").read_text())
    assert [o["run_id"] for o in again["runs"]] == [o["run_id"] for o in first["runs"]]
    assert {o["how"] for o in again["runs"] if o["run_id"]} == {"reused"}
    assert [r["softlab"] for r in again["rows"]] == [r["softlab"] for r in first["rows"]]
    with read_store(tmp_path / "s.sqlite") as r:
        assert len(r.runs()) == 2
    # --quick is another protocol text: its own runs, the full ones untouched
    code, _, err = _reproduce(capsys, "--quick")
    assert code == 0 and "1 to run" in err and "1 reused" in err  # b has no quick overrides: the same run


@pytest.mark.parametrize("args, words", [
    (["--chapters", "1,x"], "--chapters '1,x': 'x' is not a chapter number"),
    (["--chapters", "97"], "no installed plugin gives chapter 97"),
    (["--chapters", ""], "is not a chapter number"),
    (["--executor", "nope"], "nope"),
    (["--workers", "0"], "--workers 0"),
    (["--format", "pdf"], "--format must be html or md"),
    (["--protocols", "nowhere"], "--protocols nowhere is not a folder"),
    (["--store", "no/such/folder/s.sqlite"], "the folder no/such/folder does not exist"),
])
def test_bad_input_is_one_error_line_and_exit_2(chapter, capsys, tmp_path, args, words):
    code, out, err = _reproduce(capsys, *args)
    assert code == 2, err
    assert words in err and err.startswith("error:"), err
    assert not (tmp_path / "s.sqlite").exists()  # nothing ran


def test_bad_chapters_with_the_built_in_plugins(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = cli(capsys, "reproduce", "thesis", "--chapters", "1,6", "--store", "s.sqlite")
    assert code == 2 and "no installed plugin gives chapter 6" in err and "chapters available: 1, 2, 3, 4, 5" in err


def test_a_broken_data_file_names_its_line(chapter, capsys, tmp_path, monkeypatch):
    bad = tmp_path / "thesis_ch97.yaml"
    bad.write_text("format: 1\nchapter: 97\ntitle: x\nprotocols: {a: {file: a.yaml, seed: -1}}\n")
    monkeypatch.setenv("FAKE_THESIS_FILES", str(bad))
    code, _, err = _reproduce(capsys)
    assert code == 2 and f"{bad}:4" in err and "protocols.a.seed" in err, err


def test_a_chapter_protocol_that_does_not_validate_is_reported_and_the_rest_runs(chapter, capsys, tmp_path):
    (tmp_path / "protocols" / "fake_b.yaml").write_text("format: 1\nname: broken\n")
    code, _, err = _reproduce(capsys)
    assert code == 1, err  # a chapter could not run: not a clean reproduction
    doc = json.loads((tmp_path / "out" / "reproduce.json").read_text())
    b = next(o for o in doc["runs"] if o["key"] == "b")
    assert b["how"] == "invalid" and "fake_b.yaml" in b["message"]
    rows = [r for r in doc["rows"] if r["protocol"] == "b"]
    assert rows and all(r["verdict"] == "not run" for r in rows)
    assert next(o for o in doc["runs"] if o["key"] == "a")["status"] == "done"
