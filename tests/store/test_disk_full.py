"""A store whose disk fills up mid-run: the run ends with one clear "disk full" line (no traceback), what
was committed stays intact, and `softlab resume` completes the run once there is room again.

The full disk is SQLite's own: ``PRAGMA max_page_count`` caps the writer's file
so that SQLite itself answers SQLITE_FULL ("database or disk is full"), exactly
as on a full file system, wherever the test runs (no mount, no root needed).
"""

import pytest

import fakes_engine
from softlab.cli.app import main
from softlab.store import writer


from cli_run import cli as run_cli


def cap_pages_after_start(monkeypatch, extra, seen):
    """Every new run's store may grow by ``extra`` pages after its start (None: no cap, only measure)."""
    start = writer.Store._on_run_start

    def capped(self, d):
        start(self, d)
        pages = self._con.execute("PRAGMA page_count").fetchone()[0]
        seen["start"] = pages
        if extra is not None:
            self._con.execute(f"PRAGMA max_page_count={pages + extra}")

    monkeypatch.setattr(writer.Store, "_on_run_start", capped)


def final_trials(store, run_id):
    from softlab.store.read import read_store

    with read_store(store) as r:
        rows = [t for t in r.trial_rows(run_id) if t["final"]]
        assert not r.damage
    return {t["index"]: (t["status"], t["metrics"]["draw"]) for t in rows}


def test_disk_full_mid_run_keeps_what_was_committed_and_resume_completes(pm, tmp_path, capsys, monkeypatch):
    import sqlite3

    protocol = tmp_path / "p.yaml"
    protocol.write_text(fakes_engine.protocol_text(participants=2, reps=5, method_options="{record_rows: 50}"))
    # the same run with room to spare: the pages it needs after its start, and its results
    ref, seen = tmp_path / "ref.sqlite", {}
    with monkeypatch.context() as m:
        cap_pages_after_start(m, None, seen)
        code, out, _ = run_cli(capsys, "run", protocol, "--store", ref, "--headless")
    assert code == 0
    expected = final_trials(ref, out.strip().splitlines()[0])
    assert len(expected) == 20
    con = sqlite3.connect(ref)
    need = con.execute("PRAGMA page_count").fetchone()[0] - seen["start"]
    con.close()
    assert need >= 4

    # a disk with room for half of that
    store = tmp_path / "s.sqlite"
    with monkeypatch.context() as m:
        cap_pages_after_start(m, need // 2, seen)
        code, out, err = run_cli(capsys, "run", protocol, "--store", store, "--headless")
    run_id = out.strip().splitlines()[0]
    assert code == 1
    assert "disk full" in err and str(store) in err and f"softlab resume {run_id}" in err
    assert err.count("disk full") == 1, err  # said once, not again by the run's end lines
    assert f"softlab resume {run_id}" in err.strip().splitlines()[-1]  # the last line says how to go on
    kept = final_trials(store, run_id)
    assert 0 < len(kept) < 20
    assert kept == {i: expected[i] for i in kept}  # committed trials intact, exactly as with room

    # room again: resume finishes the run, and every trial is as in the run that had room
    code, out, err = run_cli(capsys, "resume", run_id, "--store", store, "--headless")
    assert code == 0, err
    assert final_trials(store, run_id) == expected


def test_a_full_disk_before_the_first_trial_is_one_line(pm, tmp_path, capsys, monkeypatch):
    protocol = tmp_path / "p.yaml"
    protocol.write_text(fakes_engine.protocol_text(participants=10, reps=10))  # 200 scheduled trials: new pages
    real = writer.connect

    def full(path, **kw):
        con = real(path, **kw)
        con.execute(f"PRAGMA max_page_count={con.execute('PRAGMA page_count').fetchone()[0]}")
        return con

    monkeypatch.setattr(writer, "connect", full)
    code, out, err = run_cli(capsys, "run", protocol, "--store", tmp_path / "s.sqlite", "--headless")
    assert code == 2 and err.startswith("error: disk full") and len(err.strip().splitlines()) == 1, err
    assert "run it again" in err or "free space" in err
    monkeypatch.undo()
    code, out, _ = run_cli(capsys, "runs", "--store", tmp_path / "s.sqlite")
    assert code == 0 and out.strip() == "no runs"  # nothing half-written: the start was one transaction


def test_a_failed_flush_keeps_its_samples_for_the_next_commit(tmp_path, monkeypatch):
    """Samples buffered when a flush fails (disk full for a moment) are written by the next commit."""
    import numpy as np

    from softlab.engine.documents import doc
    from softlab.store import open_store, read_store
    from softlab.store.guard import StoreFull

    sched = [{"index": 0, "phase": "p", "participant": "P01", "levels": {}, "codes": {}, "seed": 0}]
    st = open_store(tmp_path / "s.sqlite")
    st.write(doc("run-start", "r1", 0.0, protocol_name="d", protocol_text="x", protocol_hash="h", versions={},
                 backend="sim", seed=1, schedule=sched, participants=["P01"]))
    st.write(doc("trial-start", "r1", 0.0, index=0, attempt=0, spec={}))
    rows = np.random.default_rng(3).random((5000, 3))  # incompressible: needs new pages
    st.write(doc("samples", "r1", 0.0, index=0, attempt=0, stream="s", columns=["t", "a", "b"], data=rows))
    pages = st._con.execute("PRAGMA page_count").fetchone()[0]
    st._con.execute(f"PRAGMA max_page_count={pages}")
    with pytest.raises(StoreFull, match="disk full"):
        st.flush()
    st._con.execute("PRAGMA max_page_count=1073741823")  # room again
    st.write(doc("trial-stop", "r1", 1.0, index=0, attempt=0, status="done", success=True, metrics={}))
    st.close()
    with read_store(tmp_path / "s.sqlite") as r:
        assert np.array_equal(r.stream("r1", "s")[["t", "a", "b"]].to_numpy(), rows)
