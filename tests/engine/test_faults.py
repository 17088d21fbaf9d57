"""Fault policies: retry, skip, pause, abort; the rig goes to its safe state first; faults are events."""

import threading

import fakes_engine
from softlab.store.read import read_store

from engine_helpers import Box, final_rows


def _rows(tmp_path, run_id):
    with read_store(tmp_path / "store.sqlite") as r:
        return r.trial_rows(run_id), r.events(run_id, kind="fault")


def test_retry_tries_again_up_to_retries(start, tmp_path):
    h = start(method_options="{fail_trials: [2], fail_times: 2}", policy="retry", retries=2)
    assert h.wait(30) == "done"
    rows, faults = _rows(tmp_path, h.run_id)
    t2 = [(r["attempt"], r["retry"], r["status"], r["final"]) for r in rows if r["index"] == 2]
    assert t2 == [(0, 0, "failed", False), (1, 1, "failed", False), (2, 2, "done", True)]
    assert len(faults) == 2 and faults[0]["data"]["device"] == "arm"


def test_retry_exhausted_leaves_the_trial_failed_and_goes_on(start, tmp_path):
    h = start(method_options="{fail_trials: [2], fail_times: 5}", policy="retry", retries=1)
    assert h.wait(30) == "done"
    rows, faults = _rows(tmp_path, h.run_id)
    assert [(r["status"], r["final"]) for r in rows if r["index"] == 2] == [("failed", False), ("failed", True)]
    assert len([r for r in rows if r["final"]]) == 8


def test_skip_moves_on_after_one_failure(start, tmp_path):
    h = start(method_options="{fail_trials: [0, 5]}", policy="skip")
    assert h.wait(30) == "done"
    rows = final_rows(tmp_path / "store.sqlite", h.run_id)
    assert [r["status"] for r in rows] == ["failed", "done", "done", "done", "done", "failed", "done", "done"]


def test_abort_ends_the_run_aborted(start, tmp_path):
    h = start(method_options="{fail_trials: [3]}", policy="abort")
    assert h.wait(30) == "aborted"
    rows, _ = _rows(tmp_path, h.run_id)
    assert [r["index"] for r in rows] == [0, 1, 2, 3] and rows[-1]["status"] == "failed"
    assert read_store(tmp_path / "store.sqlite").run(h.run_id)["status"] == "aborted"


def test_pause_policy_pauses_then_retries_on_resume(start, tmp_path):
    box = Box()

    def on_pause(d):
        if d["type"] == "event" and d["kind"] == "pause":
            box["state"] = box["h"].state
            threading.Thread(target=box["h"].resume).start()

    h = start(method_options="{fail_trials: [1]}", policy="pause", observers=[on_pause])
    box["h"] = h
    assert h.wait(30) == "done"
    assert box["state"] == "paused"
    rows, _ = _rows(tmp_path, h.run_id)
    assert [(r["status"], r["final"]) for r in rows if r["index"] == 1] == [("failed", False), ("done", True)]


def test_safe_state_comes_before_the_fault_is_recorded(start, tmp_path):
    box = Box()

    def on_fault(d):
        if d["type"] == "event" and d["kind"] == "fault":
            box["safe_calls"] = fakes_engine.FakeArm.instances[-1].safe_calls
            box["v"] = fakes_engine.FakeArm.instances[-1].world.v.copy()

    # trial 0 runs its loop (arm moving), then trial 1 faults at its start
    h = start(method_options="{fail_trials: [1]}", policy="skip", observers=[on_fault])
    h.wait(30)
    assert box["safe_calls"] >= 2 and not box["v"].any()


def test_any_exception_from_the_method_is_a_fault(pm, start, tmp_path):
    def boom(ctx, i):
        if ctx.trial.index == 0:
            raise ZeroDivisionError("bug in the method")

    fakes_engine.FakeMethod.on_checkpoint = boom
    h = start(method_options="{checkpoints: 1}", policy="skip")
    assert h.wait(30) == "done"
    rows, faults = _rows(tmp_path, h.run_id)
    assert rows[0]["status"] == "failed" and faults[0]["data"]["error"] == "ZeroDivisionError"


def test_a_fault_mid_trial_keeps_the_samples_recorded_before_it(start, tmp_path):
    h = start(method_options="{fail_trials: [2], fail_at_tick: 7}", policy="retry", retries=1)
    assert h.wait(30) == "done"
    with read_store(tmp_path / "store.sqlite") as r:
        pose = r.stream(h.run_id, "pose", index=2)
    counts = pose.groupby("attempt").size().to_dict()
    assert counts == {0: 7, 1: 20}  # the failed attempt's 7 rows are kept, apart from the retry's


def test_an_aborted_run_resumes_after_the_failed_trial(pm, start, tmp_path):
    from softlab.engine.runner import resume_run

    h = start(method_options="{fail_trials: [3]}", policy="abort")
    assert h.wait(30) == "aborted"
    h2 = resume_run(h.run_id, store=tmp_path / "store.sqlite", pm=pm)
    assert h2.wait(30) == "done"
    rows = final_rows(tmp_path / "store.sqlite", h.run_id)
    assert [r["status"] for r in rows] == ["done"] * 3 + ["failed"] + ["done"] * 4
