"""The thesis data files: the shipped ones load, name real docs sections and valid protocols; bad ones are located."""

import re
from pathlib import Path

import pytest

from softlab.errors import ProtocolError, SoftlabError
from softlab.reproduce import PathMissing, Value, collect_chapters, extract, load_chapter, parse_chapters

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted(ROOT.glob("plugins/methods/*/thesis_*.yaml"))


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = heading.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def test_the_built_in_plugins_give_chapters_1_to_5_one_file_each():
    from softlab.plugins import get_plugin_manager

    chapters = collect_chapters(get_plugin_manager())
    assert [c.number for c in chapters] == [1, 2, 3, 4, 5]
    assert sorted(c.path.resolve() for c in chapters) == sorted(p.resolve() for p in SHIPPED)
    assert all(c.data.results for c in chapters)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_every_row_names_its_source_and_a_docs_section_that_exists(path):
    ch = load_chapter(path)
    page = ROOT / ch.data.docs
    assert page.is_file(), ch.data.docs
    for r in ch.data.results:
        assert re.search(r"§\d|Table \d|Fig\. \d", r.source), f"{r.quantity}: source {r.source!r} names no section"
        target, _, anchor = (ch.data.docs + r.docs if r.docs.startswith("#") else r.docs).partition("#")
        doc = (ROOT / target).read_text(encoding="utf-8")
        anchors = {_slug(h) for h in re.findall(r"^#+ (.+)$", doc, flags=re.M)}
        assert anchor in anchors, f"{path.name}: {r.quantity}: no heading #{anchor} in {target}"


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_every_protocol_present_validates_with_its_quick_overrides(path):
    from softlab.reproduce.run import Job, load_job

    ch = load_chapter(path)
    present = 0
    for key, entry in ch.data.protocols.items():
        file = ROOT / "protocols" / entry.file
        if not file.exists():  # a chapter's experiment still being built: reproduce says "not built"
            continue
        present += 1
        full = load_job(Job(ch.number, key, str(file), 0))
        quick = load_job(Job(ch.number, key, str(file), 0, dict(entry.quick)))
        assert len(quick.protocol.phases) == len(full.protocol.phases)
        if entry.quick:
            assert quick.sha256 != full.sha256, f"{entry.file}: the quick overrides change nothing"
    assert present, f"{path.name} names no protocol that exists"


def _write(tmp_path, text):
    p = tmp_path / "thesis_ch9.yaml"
    p.write_text(text)
    return p


GOOD = """\
format: 1
chapter: 9
title: t
protocols:
  a: {file: a.yaml}
results:
  - quantity: q
    source: Table 9.1
    thesis: 1.5
    protocol: a
    value: {path: [success, 0, rate]}
"""


def test_a_good_file_loads(tmp_path):
    ch = load_chapter(_write(tmp_path, GOOD))
    assert ch.number == 9 and ch.data.results[0].thesis == 1.5


@pytest.mark.parametrize("change, line, key, words", [
    (("thesis: 1.5", "thesis: .nan"), 9, "results[0].thesis", "finite"),
    (("source: Table 9.1", "source: Table 9.1\n    sorce: x"), 9, "results[0].sorce", "Extra inputs"),
    (("protocol: a", "protocol: b"), 10, "results[0].protocol", "not one of this file's protocols"),
    (("chapter: 9", "chapter: -1"), 2, "chapter", "greater than or equal"),
    (("value: {path: [success, 0, rate]}", "value: {path: []}"), 11, "results[0].value.path", "at least 1"),
])
def test_a_bad_file_is_one_error_with_file_line_and_key(tmp_path, change, line, key, words):
    p = _write(tmp_path, GOOD.replace(*change))
    with pytest.raises(ProtocolError) as e:
        load_chapter(p)
    text = str(e.value)
    assert f"{p}:{line}" in text and f"({key})" in text and words in text, text


SHOW = {
    "success": [{"cell": "alignment=cs,object=can", "successes": 9, "judged": 10, "rate": 0.9},
                {"cell": "alignment=s,object=can", "successes": 4, "judged": 10, "rate": 0.4},
                {"cell": "alignment=cs,object=box", "successes": 3, "judged": 5, "rate": 0.6}],
    "method": {"t": {"sp": {"mean": 12.0}}, "rows": [{"task": "x", "n": 5, "v": None}]},
}


@pytest.mark.parametrize("value, expected", [
    ({"path": ["method", "t", "sp", "mean"]}, 12.0),
    ({"path": ["success", 1, "rate"]}, 0.4),
    ({"path": ["success", {"cell": "alignment=s,object=can"}, "rate"]}, 0.4),
    ({"path": ["success", {"cell~": "alignment=cs"}, "successes"], "over": ["success", {"cell~": "alignment=cs"},
                                                                           "judged"]}, 12 / 15),
    ({"path": ["success", {}, "successes"], "reduce": "sum"}, 16.0),
    ({"path": ["success", {"cell~": "object=can"}, "rate"], "reduce": "mean"}, 0.65),
    ({"path": ["method", "rows", {"task": "x"}, "n"]}, 5.0),
    ({"path": ["method", "t*", "sp", "mean"]}, 12.0),  # a key pattern: a table's title may grow
])
def test_extract_walks_keys_indices_and_selectors(value, expected):
    assert extract(SHOW, Value(**value)) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("value, words", [
    ({"path": ["method", "nothing"]}, "no key 'nothing'"),
    ({"path": ["success", {"cell": "alignment=x"}, "rate"]}, "no item matches"),
    ({"path": ["success", {}, "rate"]}, "selects 3 numbers"),
    ({"path": ["method", "rows", 0, "v"]}, "not a finite number"),
    ({"path": ["success", 7, "rate"]}, "no item 7"),
    ({"path": ["method", "x*", "sp"]}, "no item matches x*"),
    ({"path": ["success", 0, "rate"], "over": ["success", {"cell": "alignment=s,object=can"}, "missing"]}, "no key"),
])
def test_a_path_the_show_document_lacks_is_path_missing(value, words):
    with pytest.raises(PathMissing, match=re.escape(words)):
        extract(SHOW, Value(**value))


def test_parse_chapters():
    assert parse_chapters(None, [1, 2, 5]) == [1, 2, 5]
    assert parse_chapters(" 5,1,5 ", [1, 2, 5]) == [1, 5]
    for bad, words in (("1,x", "'x' is not a chapter number"), ("7", "no installed plugin gives chapter 7"),
                       ("", "'' is not a chapter number"), ("1,,2", "'' is not"), ("²", "not a chapter number")):
        with pytest.raises(SoftlabError, match=re.escape(words)):
            parse_chapters(bad, [1, 2, 5])


def test_the_band():
    from softlab.reproduce import Band

    assert Band(abs=0.5).holds(1.0, 1.5) and not Band(abs=0.5).holds(1.0, 1.6)
    assert Band(rel=0.1).holds(-10.0, -11.0) and not Band(rel=0.1).holds(-10.0, -11.5)
    assert Band(abs=0.1, rel=0.5).holds(2.0, 2.9)  # either tolerance suffices
    assert Band(abs=0).holds(1.0, 1.0) and not Band(abs=0).holds(1.0, 0.0)
