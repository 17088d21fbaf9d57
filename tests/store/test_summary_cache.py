"""The `show` document kept in the store when a run ends (softlab.analysis.summary): used only while the
record and the code it was computed from are unchanged, recomputed otherwise, never a traceback."""

import json
import sqlite3
from pathlib import Path

import pytest

import softlab.analysis.summary as summ
from softlab import plugin_cache
from softlab.store.read import read_store
from tests.cli_run import cli

ROOT = Path(__file__).resolve().parents[2]
MINIMAL = ROOT / "protocols" / "templates" / "minimal.yaml"


@pytest.fixture
def pinned_code(monkeypatch):
    """The source tree's key pinned: the test must not depend on files changing while it runs."""
    monkeypatch.setattr(plugin_cache, "sources_key", lambda modules: "code-v1")
    return monkeypatch


@pytest.fixture
def ran(tmp_path, capsys, pinned_code):
    store = tmp_path / "s.sqlite"
    code, out, _ = cli(capsys, "run", MINIMAL, "--headless", "--store", store)
    assert code == 0
    return store, out.strip().splitlines()[-1]


def _show(capsys, store, run_id, *extra):
    code, out, err = cli(capsys, "show", run_id, "--store", store, *extra)
    assert code == 0, err
    return out


def test_a_finished_run_keeps_its_show_document_and_show_uses_it(ran, capsys, pinned_code):
    store, run_id = ran
    fresh_text = _show_fresh(capsys, store, run_id, pinned_code)
    fresh_json = _show_fresh(capsys, store, run_id, pinned_code, "--json")

    def no_computing(*a, **k):
        raise AssertionError("show computed the summary although a valid copy is kept")

    pinned_code.setattr(summ, "summary", no_computing)
    import softlab.cli.results as results

    pinned_code.setattr(results, "summary", no_computing)
    assert _show(capsys, store, run_id) == fresh_text
    assert _show(capsys, store, run_id, "--json") == fresh_json


def _show_fresh(capsys, store, run_id, mp, *extra):
    """show with the kept copy ignored (what it printed before the copy existed)."""
    with mp.context() as m:
        m.setattr(summ, "load", lambda *a, **k: None)
        import softlab.cli.results  # noqa: F401  (show imports load from the module at call time)

        return _show(capsys, store, run_id, *extra)


def test_the_copy_is_not_used_once_the_record_changes(ran):
    store, run_id = ran
    with read_store(store) as r:
        assert summ.load(r, run_id) is not None
    con = sqlite3.connect(store)
    con.execute("UPDATE trials SET success=0 WHERE run=? AND idx=0", (run_id,))  # e.g. a verdict given later
    con.commit()
    con.close()
    with read_store(store) as r:
        assert summ.load(r, run_id) is None


def test_the_copy_is_not_used_once_an_event_is_added(ran):
    store, run_id = ran
    con = sqlite3.connect(store)
    row = con.execute("SELECT * FROM events WHERE run=? ORDER BY id LIMIT 1", (run_id,)).fetchone()
    cols = [d[1] for d in con.execute("PRAGMA table_info(events)")]
    values = dict(zip(cols, row))
    values.pop("id")
    con.execute(f"INSERT INTO events ({', '.join(values)}) VALUES ({', '.join('?' * len(values))})",
                tuple(values.values()))
    con.commit()
    con.close()
    with read_store(store) as r:
        assert summ.load(r, run_id) is None


def test_the_copy_is_not_used_once_the_code_changes(ran, pinned_code):
    store, run_id = ran
    pinned_code.setattr(plugin_cache, "sources_key", lambda modules: "code-v2")
    with read_store(store) as r:
        assert summ.load(r, run_id) is None


def test_a_garbled_copy_is_recomputed_without_a_traceback(ran, capsys):
    store, run_id = ran
    con = sqlite3.connect(store)
    con.execute("UPDATE summaries SET body='{not json' WHERE run=?", (run_id,))
    con.commit()
    con.close()
    with read_store(store) as r:
        assert summ.load(r, run_id) is None
    out = _show(capsys, store, run_id, "--json")
    assert json.loads(out)["run"]["id"] == run_id


def test_a_store_without_the_table_reads_as_before(ran, capsys):
    store, run_id = ran
    con = sqlite3.connect(store)
    con.execute("DROP TABLE summaries")
    con.commit()
    con.close()
    with read_store(store) as r:
        assert summ.load(r, run_id) is None
    assert json.loads(_show(capsys, store, run_id, "--json"))["counts"]


def test_keeping_fails_quietly_on_a_store_it_cannot_write(ran, monkeypatch):
    """A failure to keep the copy costs only speed: keep() says False and raises nothing."""
    store, run_id = ran
    import softlab.store.schema as schema

    def refuse(*a, **k):
        raise sqlite3.OperationalError("attempt to write a readonly database")

    monkeypatch.setattr(schema, "connect", refuse)
    assert summ.keep(store, run_id) is False


def test_the_kept_document_is_the_computed_one(ran):
    """What is stored is json of the cleaned summary of the same record (the numbers `show --json` prints)."""
    store, run_id = ran
    with read_store(store) as r:
        kept = summ.load(r, run_id)
        computed = json.loads(json.dumps(summ._clean(summ.summary(r, run_id)), default=str))
    assert kept == computed
    assert kept["counts"] and kept["success"]
