"""The run's state machine (softlab.states): every state × every action, and a real engine driven through it."""

import ast
import re
import threading
from pathlib import Path

import pytest

import fakes_engine
from softlab.states import (
    FINAL_STATES, FINAL_TRIAL, TRANSITIONS, Action, IllegalRequest, RunState, TrialStatus, transition,
)
from softlab.store.read import read_store

from engine_helpers import Box, final_rows

ROOT = Path(__file__).resolve().parents[2]

# Written out by hand from the design (docs/engine.md), not from TRANSITIONS: "-" is refused, "=" stays.
EXPECTED = """
action          idle     running   paused    stopping  done  stopped  aborted  failed
pause           -        paused    -         -         -     -        -        -
resume          -        -         running   -         -     -        -        -
stop            -        stopping  stopping  =         -     -        -        -
abort_trial     -        =         =         -         -     -        -        -
emergency_stop  =        =         =         =         =     =        =        =
note            =        =         =         =         -     -        -        -
verdict         =        =         =         =         =     =        =        =
answer          =        =         =         =         -     -        -        -
ready           =        =         =         =         -     -        -        -
start           running  -         -         -         -     -        -        -
hold            -        paused    =         -         -     -        -        -
finish:done     -        done      done      done      -     -        -        -
finish:stopped  -        stopped   stopped   stopped   -     -        -        -
finish:aborted  -        aborted   aborted   aborted   -     -        -        -
finish:failed   -        failed    failed    failed    -     -        -        -
"""


def _expected():
    lines = [line.split() for line in EXPECTED.strip().splitlines()]
    states = lines[0][1:]
    table = {}
    for action, *cells in lines[1:]:
        assert len(cells) == len(states), action
        for state, cell in zip(states, cells):
            table[(state, action)] = None if cell == "-" else (state if cell == "=" else cell)
    return states, [row[0] for row in lines[1:]], table


STATES, ACTIONS, TABLE = _expected()


def test_the_expected_table_names_every_state_and_every_action():
    assert sorted(STATES) == sorted(s.value for s in RunState)
    assert sorted(ACTIONS) == sorted(a.value for a in Action)
    assert sorted(TRANSITIONS) == sorted(RunState)


def test_the_values_are_the_strings_stored_runs_hold():
    """A RunState is its string: documents, the store and JSON output read as before."""
    assert [s.value for s in RunState] == ["idle", "running", "paused", "stopping", "done", "stopped", "aborted",
                                           "failed"]
    assert RunState.DONE == "done" and str(RunState.PAUSED) == "paused" and f"{RunState.STOPPED}" == "stopped"
    assert sorted(FINAL_STATES) == ["aborted", "done", "failed", "stopped"]
    assert sorted(FINAL_TRIAL) == ["aborted", "done", "failed", "skipped"]
    assert sorted(TrialStatus) == ["aborted", "cutoff", "done", "failed", "skipped"]


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("action", ACTIONS)
def test_every_state_and_action(state, action):
    want = TABLE[(state, action)]
    if want is None:
        with pytest.raises(IllegalRequest) as err:
            transition(state, action)
        assert str(err.value).startswith("cannot ")
        assert (err.value.state, err.value.action) == (state, action)
        assert err.value.exit_code == 2  # a SoftlabError: the CLI's "error: ..." line, never a traceback
    else:
        got = transition(state, action)
        assert isinstance(got, RunState) and got == want


def test_no_state_leaves_a_final_state_and_the_emergency_stop_is_never_refused():
    for s in FINAL_STATES:
        assert set(TRANSITIONS[s].values()) == {s}
    for s in RunState:
        assert transition(s, Action.EMERGENCY_STOP) == s


@pytest.mark.parametrize("state,action,message", [
    ("done", "pause", "cannot pause: the run is done"),
    ("running", "resume", "cannot resume: the run is not paused"),
    ("paused", "pause", "cannot pause: the run is already paused"),
    ("idle", "stop", "cannot stop: the run has not started"),
    ("stopping", "abort_trial", "cannot abort the trial: the run is stopping"),
    ("failed", "note", "cannot add a note: the run has failed"),
    ("stopped", "resume", "cannot resume: the run was stopped"),
])
def test_a_refusal_says_what_and_why(state, action, message):
    with pytest.raises(IllegalRequest) as err:
        transition(state, action)
    assert err.value.message == message


def test_an_unknown_state_or_action_is_an_error_not_a_pass():
    with pytest.raises(ValueError):
        transition("sleeping", "pause")
    with pytest.raises(ValueError):
        transition("running", "jump")


def test_documents_statuses_come_from_the_states():
    from softlab.engine.documents import RUN_STATUSES, RUN_STOP_STATUSES, TRIAL_STATUSES, doc

    assert set(RUN_STOP_STATUSES) == set(FINAL_STATES)
    assert RUN_STATUSES == ("running", *RUN_STOP_STATUSES)
    assert set(TRIAL_STATUSES) == set(TrialStatus)
    d = doc("run-stop", "r", 0.0, status=RunState.STOPPED, reason="")
    assert type(d["status"]) is str and d["status"] == "stopped"
    with pytest.raises(ValueError, match="run-stop status 'paused'"):
        doc("run-stop", "r", 0.0, status="paused", reason="")
    with pytest.raises(ValueError, match="trial-stop status"):
        doc("trial-stop", "r", 0.0, status="running")


def test_the_docs_table_is_the_machine():
    """docs/engine.md's plain table (state × action) says what TRANSITIONS says."""
    text = (ROOT / "docs" / "engine.md").read_text(encoding="utf-8")
    section = text[text.index("### The state machine"):]
    section = section[:section.index("\n### ", 1)]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    header = next(line for line in section.splitlines() if line.startswith("| action |"))
    states = re.findall(r"`([a-z]+)`", header)
    assert sorted(states) == sorted(RunState)
    seen = set()
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        action = cells[0].strip("`")
        seen.add(action)
        for state, cell in zip(states, cells[1:]):
            want = TRANSITIONS[RunState(state)].get(Action(action))
            shown = None if cell == "refused" else (state if cell == "stays" else cell.strip("`"))
            assert shown == want, (state, action, cell)
    assert seen == {a.value for a in Action}
    assert "stateDiagram-v2" in section


def test_the_final_states_are_written_out_once():
    """No module of the core spells the set of final run states itself: they import softlab.states."""
    offenders = []
    for path in sorted((ROOT / "softlab").rglob("*.py")):
        if path.name == "states.py" and path.parent.name == "softlab":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.Tuple, ast.Set, ast.List)):
                words = {e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)}
                if {"stopped", "aborted"} <= words or {"aborted", "skipped"} <= words:
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not offenders, offenders


def test_the_engine_changes_state_only_through_the_checked_transition():
    """Every assignment to the run's state in the core is in OperatorControl._move (or the engine's first, idle)."""
    places = []
    for path in sorted((ROOT / "softlab").rglob("*.py")):
        name = path.name
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef):
                continue
            for node in ast.walk(fn):
                targets = node.targets if isinstance(node, ast.Assign) else \
                    [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else []
                for t in targets:
                    if isinstance(t, ast.Attribute) and t.attr == "_state":
                        places.append((name, fn.name, ast.unparse(node.value)))
    assert sorted(places) == [("engine.py", "__init__", "RunState.IDLE"),
                              ("operator.py", "_move", "transition(self._state, action)")]


# -- a real engine ------------------------------------------------------------------------------------------
OPTS = "{checkpoints: 3}"


def _refused(fn, *args):
    """The refusal's message, or None when the call was accepted (kept for the test's thread to assert)."""
    try:
        fn(*args)
    except IllegalRequest as exc:
        return exc.message
    return None


def _kinds(store, run_id):
    with read_store(store) as r:
        return [e["kind"] for e in r.events(run_id)]


def test_pause_resume_and_stop_through_the_machine_with_refusals_on_the_way(start, tmp_path):
    box = Box(got={})

    def hook(ctx, i):
        h, got = box["h"], box["got"]
        if ctx.trial.index == 1 and i == 0 and "paused" not in got:
            got["resume while running"] = _refused(h.resume)
            h.pause()
            got["paused"] = h.state
            got["pause while paused"] = _refused(h.pause)
            threading.Thread(target=h.resume).start()  # the checkpoint blocks until this thread resumes
        elif ctx.trial.index == 2 and i == 0 and "stopping" not in got:
            h.stop()
            got["stopping"] = h.state
            got["second stop"] = _refused(h.stop, "terminated by signal SIGTERM")
            got["pause while stopping"] = _refused(h.pause)
            got["resume while stopping"] = _refused(h.resume)
            got["abort while stopping"] = _refused(h.abort_trial)

    fakes_engine.FakeMethod.on_checkpoint = hook
    h = start(method_options=OPTS)
    box["h"] = h
    assert h.wait(30) == "stopped" and h.state is RunState.STOPPED
    got = box["got"]
    assert got["resume while running"] == "cannot resume: the run is not paused"
    assert got["paused"] == "paused"
    assert got["pause while paused"] == "cannot pause: the run is already paused"
    assert got["stopping"] == "stopping"
    assert got["second stop"] is None  # accepted, and the first stop's reason stands
    assert got["pause while stopping"] == "cannot pause: the run is stopping"
    assert got["resume while stopping"] == "cannot resume: the run is stopping"
    assert got["abort while stopping"] == "cannot abort the trial: the run is stopping"
    store = tmp_path / "store.sqlite"
    assert [k for k in _kinds(store, h.run_id) if k in ("pause", "resume", "stop")] == ["pause", "resume", "stop"]
    with read_store(store) as r:
        assert r.run(h.run_id)["reason"] == "stopped by the operator"
    # the run is over: every request but the emergency stop and a late verdict is refused, and nothing is written
    n = len(_kinds(store, h.run_id))
    for name, args in (("pause", ()), ("resume", ()), ("stop", ()), ("abort_trial", ()), ("note", ("late",)),
                       ("answer", ("prompt-1", "yes")), ("ready", ())):
        assert _refused(getattr(h, name), *args) == f"cannot {_verb(name)}: the run was stopped", name
    assert len(_kinds(store, h.run_id)) == n
    assert h.state == "stopped"


def _verb(name):
    return {"abort_trial": "abort the trial", "note": "add a note", "ready": "mark the participant ready"}.get(name,
                                                                                                            name)


def test_abort_between_trials_is_refused_with_why(start, tmp_path):
    box = Box(got={})

    def obs(d):
        if d["type"] == "trial-stop" and d["index"] == 0 and "estop" not in box["got"]:
            box["got"]["estop"] = box["h"].emergency_stop()  # between trials: the run pauses before trial 1
        if d["type"] == "event" and d["kind"] == "pause" and "abort" not in box["got"]:
            box["got"]["abort"] = _refused(box["h"].abort_trial)
            box["got"]["state"] = box["h"].state
            threading.Thread(target=box["h"].resume).start()

    h = start(observers=[obs])
    box["h"] = h
    assert h.wait(30) == "done"
    assert box["got"]["abort"] == "cannot abort the trial: no trial is running"
    assert box["got"]["state"] == "paused"
    assert box["got"]["estop"] == "emergency stop: rig in its safe state"
    assert [r["status"] for r in final_rows(tmp_path / "store.sqlite", h.run_id)] == ["done"] * 8


def _built(pm, write_protocol, tmp_path, observers=()):
    """An engine built and checked but not started (state idle), as start_run makes it."""
    from softlab.engine.engine import Engine
    from softlab.protocol.loader import load_protocol
    from softlab.protocol.schedule import expand
    from softlab.store import open_store

    loaded = load_protocol(write_protocol(), pm=pm)
    seed = loaded.protocol.seed
    e = Engine(loaded, expand(loaded.protocol, seed), open_store(tmp_path / "store.sqlite"), "run-idle", seed=seed,
               pm=pm)
    for fn in observers:
        e.bus.subscribe(fn)
    return e


def test_emergency_stop_before_the_start_pauses_the_run_before_its_first_trial(pm, write_protocol, tmp_path):
    box = Box()

    def obs(d):
        if d["type"] == "event" and d["kind"] == "pause":
            box["paused_before"] = not box.get("trials")
            threading.Thread(target=box["h"].resume).start()
        if d["type"] == "trial-start":
            box["trials"] = True

    e = _built(pm, write_protocol, tmp_path, observers=[obs])
    box["h"] = e
    assert e.state is RunState.IDLE
    arm = fakes_engine.FakeArm.instances[-1]
    calls = arm.safe_calls
    assert e.emergency_stop() == "emergency stop: rig in its safe state"
    assert arm.safe_calls == calls + 1 and e.state == "idle"
    assert _refused(e.pause) == "cannot pause: the run has not started"
    assert _refused(e.stop) == "cannot stop: the run has not started"
    e.start()
    assert e.wait(30) == "done"
    assert box["paused_before"] is True
    kinds = _kinds(tmp_path / "store.sqlite", e.run_id)
    assert "estop" in kinds and kinds.index("estop") < kinds.index("pause")


@pytest.mark.parametrize("state", ["running", "paused", "stopping"])
def test_emergency_stop_in_a_trial_from_every_live_state(start, tmp_path, state):
    """Accepted whatever the run is doing: the trial ends aborted; the run pauses, or still stops when stopping."""
    box = Box(got={})

    def hook(ctx, i):
        h = box["h"]
        if ctx.trial.index != 1 or i != 0 or "before" in box["got"]:
            return
        if state == "paused":
            h.pause()
        elif state == "stopping":
            h.stop()
        box["got"]["before"] = h.state
        box["got"]["message"] = h.emergency_stop()
        box["got"]["after"] = h.state

    def resume_on_estop_pause(d):
        if d["type"] == "event" and d["kind"] == "pause" and d["data"].get("reason") == "estop":
            threading.Thread(target=box["h"].resume).start()

    fakes_engine.FakeMethod.on_checkpoint = hook
    h = start(method_options=OPTS, observers=[resume_on_estop_pause])
    box["h"] = h
    end = h.wait(30)
    assert box["got"]["before"] == state and box["got"]["after"] == state
    assert box["got"]["message"] == "emergency stop: rig in its safe state"
    rows = {r["index"]: r["status"] for r in final_rows(tmp_path / "store.sqlite", h.run_id)}
    assert rows[1] == "aborted"
    kinds = _kinds(tmp_path / "store.sqlite", h.run_id)
    assert "estop" in kinds
    if state == "stopping":
        assert end == "stopped" and sorted(rows) == [0, 1]
    else:
        assert end == "done" and list(rows.values()) == ["done", "aborted"] + ["done"] * 6


@pytest.mark.parametrize("end", ["done", "stopped", "aborted", "failed"])
def test_emergency_stop_after_the_run_is_never_refused(pm, start, tmp_path, end):
    box = Box()
    kw = {}
    if end == "stopped":
        fakes_engine.FakeMethod.on_checkpoint = lambda ctx, i: box["h"].stop() if ctx.trial.index == 1 else None
        kw = {"method_options": OPTS}
    elif end == "aborted":
        kw = {"method_options": "{fail_trials: [2]}", "policy": "abort"}
    orig = fakes_engine.FakeMethod.setup
    if end == "failed":
        def broken(self, run):
            raise RuntimeError("cannot set up")

        fakes_engine.FakeMethod.setup = broken
    try:
        h = start(**kw)
        box["h"] = h
        assert h.wait(30) == end
    finally:
        fakes_engine.FakeMethod.setup = orig
    arm = fakes_engine.FakeArm.instances[-1]
    calls = arm.safe_calls
    n = len(_kinds(tmp_path / "store.sqlite", h.run_id))
    message = h.emergency_stop()
    assert message == f"emergency stop: rig in its safe state (the run is already {end}: nothing else to stop)"
    assert arm.safe_calls == calls + 1  # the rig goes safe again: safety first, whatever the record says
    assert h.state == end and len(_kinds(tmp_path / "store.sqlite", h.run_id)) == n
    assert _refused(h.pause) == f"cannot pause: the run {_said(end)}"


def _said(end):
    return {"done": "is done", "stopped": "was stopped", "aborted": "was aborted", "failed": "has failed"}[end]


def test_a_stop_that_races_the_runs_end_is_not_an_error_for_the_cli(start):
    """softlab run's Ctrl-C / SIGTERM stop: the run ended meanwhile, so there is nothing to stop (no error)."""
    from softlab.cli.run import _stop

    h = start()
    assert h.wait(30) == "done"
    _stop(h, "terminated by signal SIGTERM")  # no IllegalRequest
    assert h.state == "done"


def test_a_refused_stop_of_a_live_run_is_the_clis_error(pm, write_protocol, tmp_path):
    """Any other refusal reaches the CLI as a SoftlabError (its `error: ...` line, exit 2)."""
    from softlab.cli.run import _stop

    e = _built(pm, write_protocol, tmp_path)
    try:
        with pytest.raises(IllegalRequest, match="cannot stop: the run has not started"):
            _stop(e, "stopped by the operator (Ctrl-C)")
    finally:
        e.rig.close()
        e.store.close()


def test_softlab_control_shows_a_refusal_as_one_error_line_exit_2(start, tmp_path, monkeypatch, capsys):
    """`softlab control RUN resume` on a run that is not paused: the engine's refusal, word for word."""
    import shutil
    import tempfile

    from cli_run import cli
    from softlab.engine.control import ControlServer

    short = tempfile.mkdtemp(prefix="sls")  # AF_UNIX paths are short: the socket's runtime directory
    monkeypatch.setenv("XDG_RUNTIME_DIR", short)
    gate = threading.Event()
    fakes_engine.FakeMethod.on_checkpoint = lambda ctx, i: gate.wait(30) if ctx.trial.index == 0 else None
    h = start(method_options="{checkpoints: 1}", participants=1, reps=1)
    server = ControlServer(h).start()
    try:
        code, out, err = cli(capsys, "control", h.run_id, "resume", "--store", tmp_path / "store.sqlite")
    finally:
        gate.set()
        h.wait(30)
        server.close()
        shutil.rmtree(short, ignore_errors=True)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and "cannot resume: the run is not paused" in err and err.count("\n") == 1
