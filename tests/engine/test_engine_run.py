"""A whole run on the fakes: states, schedule before the first trial, hooks, determinism, participant state."""

import numpy as np
import pytest

import fakes_engine
from softlab.hookspecs import hookimpl
from softlab.store.read import read_store


def test_run_done_records_every_trial_and_stream(start, tmp_path):
    seen_states = []
    h = start(observers=[lambda d: seen_states.append(d["type"])])
    assert h.wait(30) == "done"
    with read_store(tmp_path / "store.sqlite") as r:
        info = r.run(h.run_id)
        trials = r.trials(h.run_id)
        pose = r.stream(h.run_id, "pose")
    assert info["status"] == "done" and len(info["schedule"]) == 8
    assert list(trials["status"]) == ["done"] * 8 and trials["final"].all()
    # 20 ticks at 100 Hz → each trial records 20 rows and lasts 0.2 s of virtual time
    assert len(pose) == 8 * 20
    assert trials["m.duration"].tolist() == pytest.approx([0.2] * 8)
    assert trials["m.x"].tolist() == pytest.approx([20 * 0.01 * 0.05] * 8)
    assert seen_states[0] == "run-start" and seen_states[-1] == "run-stop"


def test_schedule_is_stored_before_the_first_trial(start, tmp_path):
    counts = []

    def obs(d):
        if d["type"] == "trial-start" and d["index"] == 0:
            with read_store(tmp_path / "store.sqlite") as r:
                counts.append(len(r.run(d["run"])["schedule"]))

    h = start(observers=[obs])
    assert h.wait(30) == "done"
    assert counts == [8]


def test_same_seed_same_results_other_seed_differs(start, tmp_path):
    a = start(store=tmp_path / "a.sqlite")
    a.wait(30)
    b = start(store=tmp_path / "b.sqlite")
    b.wait(30)
    c = start(store=tmp_path / "c.sqlite", seed=99)
    c.wait(30)
    ta = read_store(tmp_path / "a.sqlite").trials(a.run_id)
    tb = read_store(tmp_path / "b.sqlite").trials(b.run_id)
    tc = read_store(tmp_path / "c.sqlite").trials(c.run_id)
    assert ta["m.draw"].tolist() == tb["m.draw"].tolist()
    assert ta["m.draw"].tolist() != tc["m.draw"].tolist()


def test_participant_state_counts_completed_trials_of_that_participant(start, tmp_path):
    h = start()
    h.wait(30)
    t = read_store(tmp_path / "store.sqlite").trials(h.run_id)
    # 4 trials per participant: practice = 0, 1, 2, 3 for each
    assert t.groupby("participant")["m.practice"].apply(list).tolist() == [[0, 1, 2, 3], [0, 1, 2, 3]]


def test_hooks_fire_in_order(pm, start):
    calls = []

    class Observer:
        @hookimpl
        def run_started(self, run):
            calls.append(("started", run.run_id))

        @hookimpl
        def trial_finished(self, run, trial, result):
            calls.append(("trial", trial.index))

        @hookimpl
        def run_finished(self, run):
            calls.append(("finished", run.status))

    pm.add(Observer(), name="observer")
    h = start()
    assert h.wait(30) == "done"
    assert calls[0] == ("started", h.run_id)
    assert [c[1] for c in calls[1:-1]] == list(range(8))
    assert calls[-1] == ("finished", "done")


def test_states_and_the_rig_is_safe_and_closed_at_the_end(start):
    h = start()
    assert h.state in ("running", "paused", "done")
    assert h.wait(30) == "done"
    arm = fakes_engine.FakeArm.instances[-1]
    assert arm.closed and arm.safe_calls >= 8


def test_a_broken_observer_does_not_stop_the_run(start):
    def bad(d):
        raise RuntimeError("boom")

    h = start(observers=[bad])
    assert h.wait(30) == "done"
    assert h.bus.errors and "boom" in h.bus.errors[0]


def test_trial_rng_is_from_the_trial_seed():
    from softlab.engine.context import trial_rng

    assert trial_rng(5, 0).random() == np.random.default_rng(5).random()
    assert trial_rng(5, 1).random() != trial_rng(5, 0).random()
