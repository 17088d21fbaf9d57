"""The store: schema and its version, WAL, durability commits, the flusher, chunks, reading, exporting."""

import sqlite3
import time

import numpy as np
import pandas as pd
import pytest

from softlab.engine.documents import doc
from softlab.errors import SoftlabError
from softlab.store import codec, open_store, read_store
from softlab.store import writer as writer_mod
from softlab.store.schema import SCHEMA_VERSION


def _run_start(run="r1", n=3):
    sched = [{"index": i, "phase": "p", "participant": "P01", "levels": {"v": "a"}, "codes": {}, "seed": i,
              "repetition": i, "optional": False, "participant_index": 0} for i in range(n)]
    return doc("run-start", run, 0.0, protocol_name="demo", protocol_text="format: 1\n", protocol_hash="x",
               versions={"softlab": "0"}, backend="sim", seed=1, schedule=sched, participants=["P01"])


def _trial(st, run, i, attempt=0, status="done", rows=5):
    st.write(doc("trial-start", run, float(i), index=i, attempt=attempt, spec={}))
    data = np.column_stack([np.arange(rows) * 0.01 + i, np.arange(rows, dtype=float)])
    st.write(doc("samples", run, float(i), index=i, attempt=attempt, stream="s", columns=["t", "y"], data=data))
    st.write(doc("trial-stop", run, i + 0.5, index=i, attempt=attempt, status=status, success=True, outcome="ok",
                 metrics={"m": float(i)}, notes="", data={}, final=status != "cutoff"))


def test_schema_version_wal_and_no_name_field(tmp_path):
    st = open_store(tmp_path / "s.sqlite")
    st.close()
    con = sqlite3.connect(tmp_path / "s.sqlite")
    assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    cols = {r[1] for r in con.execute("PRAGMA table_info(participants)")}
    assert cols == {"run", "id", "idx", "kind"}
    tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    assert {"runs", "schedule", "trials", "events", "participants", "chunks"} <= tables
    for t in tables - {"sqlite_sequence"}:  # pseudonymous ids only: no column anywhere that could hold a person's name
        names = {r[1] for r in con.execute(f"PRAGMA table_info({t})")}
        assert not names & {"name", "first_name", "last_name", "participant_name"}


def test_other_schema_versions_and_other_files_are_refused(tmp_path):
    bad = tmp_path / "old.sqlite"
    con = sqlite3.connect(bad)
    con.execute("PRAGMA user_version=99")
    con.close()
    with pytest.raises(SoftlabError, match="schema version 99"):
        open_store(bad)
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"not a database at all" * 100)
    with pytest.raises(SoftlabError):
        open_store(junk)
    with pytest.raises(SoftlabError, match="no store"):
        read_store(tmp_path / "missing.sqlite")


def test_trial_results_are_committed_with_a_full_sync(tmp_path):
    st = open_store(tmp_path / "s.sqlite")
    log = []

    class Spy:
        def __init__(self, con):
            self.con = con

        def execute(self, sql, *a):
            log.append(sql.split()[0] + (" " + sql.split()[1] if sql.startswith("PRAGMA") else ""))
            return self.con.execute(sql, *a)

        def executemany(self, sql, *a):
            log.append("MANY")
            return self.con.executemany(sql, *a)

        def close(self):
            self.con.close()

    st._con = Spy(st._con)
    st.write(_run_start())
    log.clear()
    _trial(st, "r1", 0)
    # the trial-stop transaction: FULL set before BEGIN, samples flushed inside it, then UPDATE and COMMIT
    i = log.index("PRAGMA synchronous=FULL")
    assert log[i:i + 5] == ["PRAGMA synchronous=FULL", "BEGIN", "MANY", "UPDATE", "COMMIT"]
    assert log[i + 5] == "PRAGMA synchronous=NORMAL"
    st.close()


def test_reader_sees_committed_rows_while_a_writer_holds_the_file(tmp_path):
    st = open_store(tmp_path / "s.sqlite")
    st.write(_run_start())
    _trial(st, "r1", 0)
    st.write(doc("trial-start", "r1", 1.0, index=1, attempt=0, spec={}))
    with read_store(tmp_path / "s.sqlite") as r:
        rows = r.trial_rows("r1")
        assert [(x["index"], x["status"]) for x in rows] == [(0, "done"), (1, "running")]
        st._con.execute("BEGIN IMMEDIATE")  # a writer mid-transaction does not block readers (WAL)
        assert len(r.trial_rows("r1")) == 2
        st._con.execute("ROLLBACK")
    st.close()


def test_flusher_writes_samples_without_waiting_for_the_trial_end(tmp_path, monkeypatch):
    monkeypatch.setattr(writer_mod, "FLUSH_INTERVAL", 0.01)
    st = open_store(tmp_path / "s.sqlite")
    st.write(_run_start())
    st.write(doc("trial-start", "r1", 0.0, index=0, attempt=0, spec={}))
    st.write(doc("samples", "r1", 0.0, index=0, attempt=0, stream="s", columns=["t", "y"],
                 data=np.array([[0.0, 1.0], [0.1, 2.0]])))
    st.start_flusher()
    with read_store(tmp_path / "s.sqlite") as r:
        for _ in range(1000):  # a guard against hanging, not a timing assertion
            if r.streams("r1"):
                break
            time.sleep(0.01)
        assert r.stream("r1", "s")["y"].tolist() == [1.0, 2.0]
    st.close()


def test_codec_round_trip_and_stream_reading(tmp_path):
    a = np.random.default_rng(0).normal(size=(50, 4))
    assert np.array_equal(codec.decode(codec.encode(a), 50, 4), a)
    st = open_store(tmp_path / "s.sqlite")
    st.write(_run_start())
    for i in range(3):
        _trial(st, "r1", i)
    st.close()
    with read_store(tmp_path / "s.sqlite") as r:
        s = r.stream("r1", "s")
        assert list(s.columns) == ["t", "y", "index", "attempt"] and len(s) == 15
        assert r.stream("r1", "s", index=2)["t"].iloc[0] == 2.0
        assert len(r.latest_samples("r1", "s", max_rows=7)) == 7
        assert r.latest_samples("r1", "s", max_rows=7)["index"].iloc[-1] == 2
        with pytest.raises(SoftlabError, match="did you mean 's'"):
            r.stream("r1", "ss")
        t = r.trials("r1")
        assert t["m.m"].tolist() == [0.0, 1.0, 2.0] and t["level.v"].tolist() == ["a"] * 3
        assert str(t["success"].dtype) == "boolean"


def test_run_ids_resolve_by_prefix_with_nearest_match(tmp_path):
    st = open_store(tmp_path / "s.sqlite")
    st.write(_run_start("demo-20260101-aaaa"))
    st.write(_run_start("demo-20260101-bbbb"))
    st.close()
    with read_store(tmp_path / "s.sqlite") as r:
        assert r.resolve("demo-20260101-a") == "demo-20260101-aaaa"
        with pytest.raises(SoftlabError, match="ambiguous"):
            r.resolve("demo")
        with pytest.raises(SoftlabError) as e:
            r.resolve("demo-20260101-bbbx")
        assert "demo-20260101-bbbb" in e.value.hint


def test_cutoff_marking(tmp_path):
    st = open_store(tmp_path / "s.sqlite")
    st.write(_run_start())
    _trial(st, "r1", 0)
    st.write(doc("trial-start", "r1", 1.0, index=1, attempt=0, spec={}))
    assert st.mark_cutoff("r1") == 1
    st.close()
    rows = read_store(tmp_path / "s.sqlite").trial_rows("r1")
    assert (rows[1]["status"], rows[1]["cutoff"], rows[1]["final"]) == ("cutoff", True, False)


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_export(tmp_path, fmt):
    from softlab.store.export import export_run

    st = open_store(tmp_path / "s.sqlite")
    st.write(_run_start())
    for i in range(3):
        _trial(st, "r1", i)
    st.write(doc("run-stop", "r1", 4.0, status="done", reason=""))
    st.close()
    with read_store(tmp_path / "s.sqlite") as r:
        files = export_run(r, "r1", tmp_path / "out", fmt)
    names = sorted(f.name for f in files)
    assert names == sorted([f"trials.{fmt}", f"schedule.{fmt}", f"events.{fmt}", f"stream-s.{fmt}", "run.json"])
    read = pd.read_csv if fmt == "csv" else pd.read_parquet
    assert len(read(tmp_path / "out" / f"trials.{fmt}")) == 3
    assert read(tmp_path / "out" / f"stream-s.{fmt}")["y"].sum() == 3 * sum(range(5))


def test_a_store_path_that_cannot_be_opened_is_bad_input(tmp_path):
    with pytest.raises(SoftlabError, match="cannot open the store"):
        open_store(tmp_path)  # a directory
    with pytest.raises(SoftlabError, match="cannot open the store"):
        open_store(tmp_path / "missing-dir" / "s.sqlite")
