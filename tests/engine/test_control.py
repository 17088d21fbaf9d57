"""Operator actions through EngineControl: pause, resume, abort trial, stop, emergency stop, notes."""

import threading

import fakes_engine
from softlab.store.read import read_store

from engine_helpers import Box, final_rows

OPTS = "{checkpoints: 3}"


def _in_trial(index, action):
    """A checkpoint hook that calls action(ctx) once, in trial `index`, before its first checkpoint."""
    done = threading.Event()

    def hook(ctx, i):
        if ctx.trial.index == index and i == 0 and not done.is_set():
            done.set()
            action(ctx)

    return hook


def test_pause_blocks_at_the_next_checkpoint_and_resume_continues(start, tmp_path):
    box = Box()
    states = []

    def pause_then_resume_later(ctx):
        box["h"].pause()
        states.append(box["h"].state)
        # resume from another thread once the engine is blocked in the checkpoint
        threading.Thread(target=lambda: (box["h"].resume())).start()

    fakes_engine.FakeMethod.on_checkpoint = _in_trial(2, pause_then_resume_later)
    h = start(method_options=OPTS)
    box["h"] = h
    assert h.wait(30) == "done"
    assert states == ["paused"]
    with read_store(tmp_path / "store.sqlite") as r:
        kinds = [e["kind"] for e in r.events(h.run_id) if e["kind"] in ("pause", "resume")]
        assert kinds == ["pause", "resume"]
        assert len(r.trials(h.run_id)) == 8


def test_abort_trial_ends_it_aborted_and_the_run_goes_on(start, tmp_path):
    box = Box()
    fakes_engine.FakeMethod.on_checkpoint = _in_trial(3, lambda ctx: box["h"].abort_trial())
    h = start(method_options=OPTS)
    box["h"] = h
    assert h.wait(30) == "done"
    rows = final_rows(tmp_path / "store.sqlite", h.run_id)
    assert [r["status"] for r in rows] == ["done"] * 3 + ["aborted"] + ["done"] * 4
    assert rows[3]["success"] is None


def test_stop_cuts_the_trial_off_and_resume_reruns_it(pm, start, tmp_path):
    from softlab.engine.runner import resume_run

    box = Box()
    fakes_engine.FakeMethod.on_checkpoint = _in_trial(2, lambda ctx: box["h"].stop())
    h = start(method_options=OPTS)
    box["h"] = h
    assert h.wait(30) == "stopped"
    with read_store(tmp_path / "store.sqlite") as r:
        rows = r.trial_rows(h.run_id)
        assert r.run(h.run_id)["status"] == "stopped"
    assert [(x["index"], x["status"], x["cutoff"]) for x in rows] == [(0, "done", False), (1, "done", False),
                                                                      (2, "cutoff", True)]
    fakes_engine.FakeMethod.on_checkpoint = None
    h2 = resume_run(h.run_id, store=tmp_path / "store.sqlite", pm=pm)
    assert h2.wait(30) == "done"
    with read_store(tmp_path / "store.sqlite") as r:
        rows = r.trial_rows(h.run_id)
    assert [(x["index"], x["attempt"], x["status"]) for x in rows if x["index"] == 2] == [(2, 0, "cutoff"),
                                                                                          (2, 1, "done")]
    assert sorted(x["index"] for x in rows if x["final"]) == list(range(8))


def test_emergency_stop_goes_safe_on_the_callers_thread_aborts_and_pauses(start, tmp_path):
    box = Box(threads=[])

    def estop(ctx):
        arm = fakes_engine.FakeArm.instances[-1]
        orig = arm.safe_state

        def spy():
            box["threads"].append(threading.current_thread().name)
            orig()

        arm.safe_state = spy
        t = threading.Thread(target=box["h"].emergency_stop, name="operator")
        t.start()
        t.join()
        arm.safe_state = orig
        # the guards are latched: a command now raises EmergencyStop and never reaches the arm
        n = len(arm.commands)
        try:
            ctx.devices["arm"].command_twist([0.1, 0, 0, 0, 0, 0])
        except Exception as exc:
            box["exc"] = type(exc).__name__
        assert len(arm.commands) == n
        box["state_after"] = None

    def resume_when_paused(d):
        if d["type"] == "event" and d["kind"] == "pause":
            box["paused_state"] = box["h"].state
            threading.Thread(target=box["h"].resume).start()

    fakes_engine.FakeMethod.on_checkpoint = _in_trial(1, estop)
    h = start(method_options=OPTS, observers=[resume_when_paused])
    box["h"] = h
    assert h.wait(30) == "done"
    assert box["threads"] and box["threads"][0] == "operator"
    assert box["exc"] == "EmergencyStop"
    assert box["paused_state"] == "paused"
    rows = final_rows(tmp_path / "store.sqlite", h.run_id)
    assert rows[1]["status"] == "aborted" and all(r["status"] == "done" for r in rows if r["index"] != 1)
    with read_store(tmp_path / "store.sqlite") as r:
        kinds = [e["kind"] for e in r.events(h.run_id)]
    assert "estop" in kinds and kinds.index("estop") < kinds.index("pause")


def test_note_is_recorded_with_the_current_trial(start, tmp_path):
    box = Box()
    fakes_engine.FakeMethod.on_checkpoint = _in_trial(4, lambda ctx: box["h"].note("cable loose"))
    h = start(method_options=OPTS)
    box["h"] = h
    h.wait(30)
    notes = read_store(tmp_path / "store.sqlite").events(h.run_id, kind="note")
    assert [(n["index"], n["message"]) for n in notes] == [(4, "cable loose")]


def test_operator_events_are_published_on_the_engine_thread(start):
    """Subscribers (a TUI) must never be called on the thread that made the operator call."""
    box = Box(threads=set())

    def obs(d):
        if d["type"] == "event" and d["kind"] == "note":
            box["threads"].add(threading.current_thread().name)

    def note_from_operator(ctx):
        t = threading.Thread(target=lambda: box["h"].note("x"), name="operator")
        t.start()
        t.join()

    fakes_engine.FakeMethod.on_checkpoint = _in_trial(0, note_from_operator)
    h = start(method_options=OPTS, observers=[obs])
    box["h"] = h
    h.wait(30)
    assert box["threads"] and "operator" not in box["threads"]


def test_a_running_run_cannot_be_resumed_by_another_process(pm, start, tmp_path):
    from softlab.engine.runner import resume_run
    from softlab.errors import SoftlabError

    box = Box()

    def try_resume(ctx):
        try:
            resume_run(box["h"].run_id, store=tmp_path / "store.sqlite", pm=pm)
        except SoftlabError as exc:
            box["err"] = str(exc)

    fakes_engine.FakeMethod.on_checkpoint = _in_trial(1, try_resume)
    h = start(method_options=OPTS)
    box["h"] = h
    assert h.wait(30) == "done"
    assert "running in another process" in box["err"]
    assert not list(tmp_path.glob("*.lock"))
    # nothing of the live run was marked cut off
    assert all(r["status"] == "done" for r in read_store(tmp_path / "store.sqlite").trial_rows(h.run_id))


def test_an_error_in_the_engine_or_setup_fails_the_run(pm, start, tmp_path):
    orig = fakes_engine.FakeMethod.setup

    def broken(self, run):
        raise RuntimeError("cannot set up")

    fakes_engine.FakeMethod.setup = broken
    try:
        h = start()
        assert h.wait(30) == "failed"
    finally:
        fakes_engine.FakeMethod.setup = orig
    info = read_store(tmp_path / "store.sqlite").run(h.run_id)
    assert info["status"] == "failed" and "cannot set up" in info["reason"]
    assert fakes_engine.FakeArm.instances[-1].closed


def test_cut_off_attempts_count_as_practice_only_in_practice_phases(pm, start, tmp_path):
    """ParticipantState.completed: a cut-off attempt counts in a `practice: true` phase, not otherwise."""
    from softlab.engine.runner import resume_run

    results = {}
    for practice in (False, True):
        phases = f"  - name: train\n    repetitions: 2\n    practice: {str(practice).lower()}"
        store = tmp_path / f"{practice}.sqlite"
        box = Box()
        fakes_engine.FakeMethod.on_checkpoint = _in_trial(1, lambda ctx: box["h"].stop())
        h = start(method_options=OPTS, phases=phases, participants=1, store=store)
        box["h"] = h
        assert h.wait(30) == "stopped"
        fakes_engine.FakeMethod.on_checkpoint = None
        assert resume_run(h.run_id, store=store, pm=pm).wait(30) == "done"
        rows = final_rows(store, h.run_id)
        results[practice] = [r["metrics"]["practice"] for r in rows]
    assert results[False] == [0, 1, 2, 3]
    assert results[True] == [0, 2, 3, 4]  # trial 1 saw trial 0 and its own cut-off attempt


def test_emergency_stop_between_trials_pauses_the_run(start, tmp_path):
    box = Box()

    def obs(d):
        if d["type"] == "trial-stop" and d["index"] == 0:
            box["h"].emergency_stop()
        if d["type"] == "event" and d["kind"] == "pause":
            box["state"] = box["h"].state
            threading.Thread(target=box["h"].resume).start()

    h = start(observers=[obs])
    box["h"] = h
    assert h.wait(30) == "done"
    rows = final_rows(tmp_path / "store.sqlite", h.run_id)
    # the estop came after trial 0 had finished: nothing to abort, every trial done
    assert [r["status"] for r in rows] == ["done"] * 8
    assert box["state"] == "paused"
