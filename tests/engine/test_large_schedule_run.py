"""A run hands its schedule around as a lazy view; resume reads it back compactly and goes on unchanged."""

from softlab.protocol.trials import TrialDicts, TrialTable
from softlab.store.read import read_store


def test_run_start_carries_a_lazy_schedule_and_resume_continues_from_the_stored_one(pm, start, tmp_path):
    from softlab.engine.runner import resume_run

    seen = {}
    handle = {}

    def observer(d):
        if d["type"] == "run-start":
            seen.setdefault("schedules", []).append(d["schedule"])
        elif d["type"] == "trial-stop" and d.get("final"):
            seen.setdefault("done", []).append(d["index"])
            if len(seen["done"]) in (3, 5):  # stop after a few trials, twice
                handle["h"].stop()

    h = start(participants=30, reps=100, observers=[observer])  # 30 x 2 cells x 100 = 6000 trials
    handle["h"] = h
    assert h.wait(60) == "stopped"
    first = seen["schedules"][0]
    assert isinstance(first, TrialDicts) and not isinstance(first, list) and len(first) == 6000
    expected = [t.to_dict() for t in h.schedule.trials]
    with read_store(tmp_path / "store.sqlite") as r:
        stored = r.run(h.run_id)["schedule"]
    assert [dict(d, levels=dict(sorted(d["levels"].items()))) for d in expected] == list(stored)

    h2 = resume_run(h.run_id, store=tmp_path / "store.sqlite", pm=pm, observers=[observer])
    handle["h"] = h2
    assert h2.wait(60) == "stopped"
    assert isinstance(h2.schedule.trials, TrialTable)
    assert [t.to_dict()["seed"] for t in h2.schedule.trials] == [d["seed"] for d in expected]
    with read_store(tmp_path / "store.sqlite") as r:
        rows = r.trial_rows(h.run_id)
    finals = sorted(x["index"] for x in rows if x["final"])
    assert finals == list(range(len(finals))) and len(finals) >= 5
    # the participant's state after resume is what the uninterrupted run would give: completed trials by index
    state = h2.participant_state(h2.schedule.trials[len(finals)])
    assert [t.index for t in state.completed] == [i for i in finals
                                                  if h2.schedule.trials[i].participant == state.id]
