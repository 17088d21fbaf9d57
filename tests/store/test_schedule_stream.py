"""A large schedule goes into the store in chunks from a lazy sequence and comes back compactly, unchanged."""

import hashlib
import json

import pandas as pd

from softlab.engine.documents import doc
from softlab.protocol.schedule import expand
from softlab.protocol.schema import Protocol
from softlab.protocol.trials import TrialDicts, TrialTable
from softlab.store import open_store, read_store
from softlab.store import writer as writer_mod
from softlab.store import export as export_mod
from softlab.store.export import export_run


def _protocol(participants: int) -> Protocol:
    return Protocol.model_validate({
        "format": 1, "name": "s", "rig": {"devices": {}}, "method": {"plugin": "m"},
        "variables": {"grp": {"levels": ["g", "h"], "between": True}, "m": {"levels": ["EP", "SP"]},
                      "n": {"levels": [1, 2.5]}},
        "participants": {"count": participants},
        "phases": [{"name": "t", "cross": ["m", "n"], "repetitions": 50}],
        "blinding": {"variables": ["m"]},
    })


TEXT = "format: 1\n"


class _Once(TrialDicts):
    """A schedule that can be iterated once only: the writer must not copy or re-read it."""

    def __init__(self, trials):
        super().__init__(trials)
        self.iterations = 0

    def __iter__(self):
        self.iterations += 1
        assert self.iterations == 1, "the schedule was iterated twice"
        return super().__iter__()


def test_schedule_streams_in_and_reads_back_compactly(tmp_path, monkeypatch):
    monkeypatch.setattr(writer_mod, "SCHEDULE_CHUNK", 1000)  # several chunks, one transaction
    s = expand(_protocol(30))  # 30 x 4 cells x 50 = 6000 trials
    sched = _Once(s.trials)
    st = open_store(tmp_path / "s.sqlite")
    st.write(doc("run-start", "r1", 0.0, protocol_name="s", protocol_text=TEXT,
                 protocol_hash=hashlib.sha256(TEXT.encode()).hexdigest(), versions={}, backend="sim", seed=s.seed,
                 schedule=sched, participants=s.participants, codes=s.codes))
    st.close()
    assert sched.iterations == 1
    with read_store(tmp_path / "s.sqlite") as r:
        info = r.run("r1")
        assert r.run("r1", schedule=False)["schedule"] is None
        back = info["schedule"]
        assert isinstance(back.trials, TrialTable) and info["n_trials"] == len(back) == 6000
        want = [{**t.to_dict(), "levels": dict(sorted(t.levels.items()))} for t in s.trials]
        assert list(back) == want
        assert back[-1] == want[-1] and back.trials.by_index(4321).to_dict() == want[4321]
        assert back.cell_summary() == s.trials.cell_summary()
        # chunks of 50: the first holds only n=1 (ints); the column is still the float the whole table is
        monkeypatch.setattr(export_mod, "SCHEDULE_CHUNK", 50)
        files = export_run(r, "r1", tmp_path / "csv", "csv")
        files += export_run(r, "r1", tmp_path / "pq", "parquet")
    csv = pd.read_csv(tmp_path / "csv" / "schedule.csv")
    pq = pd.read_parquet(tmp_path / "pq" / "schedule.parquet")
    assert len(csv) == len(pq) == 6000
    assert list(csv["seed"]) == list(pq["seed"]) == [t.seed for t in s.trials]
    assert list(pq["level.n"]) == list(csv["level.n"]) == [float(t.levels["n"]) for t in s.trials]
    assert str(pq["level.n"].dtype) == "float64"
    assert list(pq["code.m"]) == [t.codes["m"] for t in s.trials]
    assert json.loads((tmp_path / "csv" / "run.json").read_text())["n_trials"] == 6000
