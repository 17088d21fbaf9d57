"""The control socket in-process: a real UNIX socket served for an engine of the test fakes.

The e-stop's ordering (safe state before the control step in progress ends),
where the socket is and its mode, bad requests, another uid, stale sockets.
The two-process tests are in test_control_socket_e2e.py.
"""

import json
import os
import shutil
import socket
import stat
import tempfile
import threading
import time

import pytest

import fakes_engine
from softlab.engine import control, control_client
from softlab.engine.control import ControlClient, ControlRefused, ControlServer, ControlUnavailable, entry_path
from softlab.store.read import read_store

WAIT = 30  # seconds any wait may take before the test fails (never a timed assertion)


@pytest.fixture
def short_dir(monkeypatch):
    """A short private directory, also the runtime directory: sockets bound there fit AF_UNIX's limit."""
    d = tempfile.mkdtemp(prefix="slc")
    monkeypatch.setenv("XDG_RUNTIME_DIR", d)
    yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture
def held(start, short_dir, tmp_path):
    """held(store=None) -> (handle, server, release): a run whose first trial waits at its first checkpoint
    until release() (so requests meet a live run), served on its control socket."""
    gate = threading.Event()
    made = []

    def hook(ctx, i):
        if ctx.trial.index == 0 and i == 0:
            gate.wait(WAIT)

    def go(store=None, **kw):
        fakes_engine.FakeMethod.on_checkpoint = hook
        h = start(method_options="{checkpoints: 2}", participants=1, reps=1, store=store, **kw)
        server = ControlServer(h).start()
        made.append((h, server))
        return h, server, gate.set

    yield go
    gate.set()
    for h, server in made:
        h.wait(WAIT)
        server.close()


def _events(store, run_id, kinds):
    with read_store(store) as r:
        return [e for e in r.events(run_id) if e["kind"] in kinds]


def _raw(server):
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.settimeout(WAIT)
    s.connect(str(server.path))
    return s


def _ask(s, line: bytes) -> dict:
    s.sendall(line)
    buf = b""
    while not buf.endswith(b"\n"):
        chunk = s.recv(65536)
        assert chunk, "the server closed the connection"
        buf += chunk
    return json.loads(buf)


def test_estop_from_a_client_is_applied_before_the_control_step_in_progress_completes(
        start, short_dir, tmp_path, monkeypatch):
    """The control step in progress is held open while a client sends estop: the safe state must come
    first, on the server's thread, or it would not reach the rig within one control cycle."""
    log = []
    in_step, go = threading.Event(), threading.Event()
    orig_cmd, orig_safe = fakes_engine.FakeArmDevice.command_twist, fakes_engine.FakeArmDevice.safe_state
    calls = {"n": 0}

    def command_twist(self, twist):
        calls["n"] += 1
        n = calls["n"]
        if n == 5:  # the fifth control step of the first trial: held until the client has its reply
            in_step.set()
            go.wait(WAIT)
        orig_cmd(self, twist)
        log.append(("step done", n))

    def safe_state(self):
        log.append(("safe", threading.current_thread().name))
        orig_safe(self)

    monkeypatch.setattr(fakes_engine.FakeArmDevice, "command_twist", command_twist)
    monkeypatch.setattr(fakes_engine.FakeArmDevice, "safe_state", safe_state)
    h = start(method_options="{ticks: 20}", participants=1, reps=1)
    server = ControlServer(h).start()
    try:
        assert in_step.wait(WAIT)
        with ControlClient(tmp_path / "store.sqlite", h.run_id, who="tester") as client:
            log.append(("request", None))
            client.emergency_stop()
            log.append(("reply", None))
            go.set()
            for _ in range(int(WAIT / 0.05)):  # the engine pauses after an e-stop: resume it
                if client.state == "paused":
                    break
                time.sleep(0.05)
            client.resume()
        assert h.wait(WAIT) == "done"
    finally:
        go.set()
        server.close()
    at = log.index(("request", None))
    assert log[at + 1][0] == "safe" and log[at + 1][1] == "softlab-control-client", log[at:at + 3]
    assert log[at + 2] == ("reply", None)
    assert ("step done", 5) in log[at + 2:], "the held step finished before the safe state"
    estop = _events(tmp_path / "store.sqlite", h.run_id, {"estop"})
    assert len(estop) == 1 and estop[0]["data"]["origin"].startswith("control socket: tester (pid ")
    assert estop[0]["index"] == 0


def test_several_clients_act_and_each_action_names_its_origin(held, tmp_path):
    h, server, release = held()
    a = ControlClient(tmp_path / "store.sqlite", h.run_id, who="alice").connect()
    b = ControlClient(tmp_path / "store.sqlite", h.run_id, who="bob\nsecond line\x1b[2J").connect()
    try:
        a.pause()
        assert b.state == "paused"
        b.note("checked the cable")
        status = a.status()
        assert status["run"] == h.run_id and status["pid"] == os.getpid()
        b.resume()
        release()
        assert h.wait(WAIT) == "done"
    finally:
        a.close()
        b.close()
    ev = {e["kind"]: e for e in _events(tmp_path / "store.sqlite", h.run_id, {"pause", "note", "resume"})}
    assert ev["pause"]["data"]["origin"].startswith("control socket: alice (pid ")
    # the client's own name for itself is kept printable and on one line
    assert ev["note"]["data"]["origin"].startswith("control socket: bob second line [2J (pid ")
    assert ev["note"]["message"] == "checked the cable"
    assert ev["resume"]["data"]["origin"] == ev["note"]["data"]["origin"]


def test_bad_requests_get_an_error_reply_and_change_nothing(held, tmp_path):
    h, server, release = held()
    s = _raw(server)
    try:
        bad = [
            (b"not json\n", "not a JSON line"),
            (b"[1, 2]\n", "a request is a JSON object"),
            (b'{"op": "paws"}\n', "pause"),
            (b'{"op": "pause", "args": {"now": 1}}\n', "unknown argument 'now'"),
            (b'{"op": "note", "args": {"text": ""}}\n', "'text' must be a non-empty string"),
            (b'{"op": "verdict", "args": {"index": NaN, "success": true}}\n', "NaN"),
            (b'{"op": "verdict", "args": {"index": true, "success": true}}\n', "'index' must be"),
            (b'{"op": "verdict", "args": {"index": 0, "success": "yes"}}\n', "'success' must be"),
            (b'{"op": "answer", "args": {"id": "prompt-9", "value": "x"}}\n', "no pending prompt"),
            (b'\xff\xfe{"op": "pause"}\n', "not a JSON line"),
        ]
        for line, words in bad:
            reply = _ask(s, line)
            assert reply["ok"] is False and words in reply["error"], (line, reply)
        # the same connection still works
        assert _ask(s, b'{"op": "status"}\n')["state"] == "running"
        # a line over the limit: an error reply, then the connection is closed
        s.sendall(b"x" * (control.MAX_LINE + 10))
        buf = b""
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            buf += chunk
        assert json.loads(buf)["ok"] is False and "longer than" in json.loads(buf)["error"]
    finally:
        s.close()
    release()
    assert h.wait(WAIT) == "done"
    assert _events(tmp_path / "store.sqlite", h.run_id, {"pause", "stop", "verdict", "note", "answer"}) == []


def test_a_client_of_another_uid_is_refused(held, tmp_path, monkeypatch):
    h, server, release = held()
    monkeypatch.setattr(control, "peer_credentials", lambda sock: (4242, os.getuid() + 1))
    with pytest.raises(ControlRefused, match=f"runs as uid {os.getuid() + 1}"):
        ControlClient(tmp_path / "store.sqlite", h.run_id, who="mallory").pause()
    assert h.state == "running"
    monkeypatch.undo()
    # and a client will not talk to a socket served by another uid (a planted pointer, say)
    monkeypatch.setattr(control_client, "peer_credentials", lambda sock: (4242, os.getuid() + 1))
    with pytest.raises(ControlUnavailable, match="served by uid"):
        ControlClient(tmp_path / "store.sqlite", h.run_id).connect()
    monkeypatch.undo()
    release()
    assert h.wait(WAIT) == "done"
    assert _events(tmp_path / "store.sqlite", h.run_id, {"pause"}) == []


def test_a_socket_beside_a_short_store_path_is_the_entry_itself_mode_0600_and_goes_with_the_run(held, short_dir):
    store = os.path.join(short_dir, "s.sqlite")
    h, server, release = held(store=store)
    entry = entry_path(store, h.run_id)
    assert server.path == server.entry == entry and len(os.fsencode(entry)) <= control.max_socket_path()
    st = os.lstat(entry)
    assert stat.S_ISSOCK(st.st_mode) and stat.S_IMODE(st.st_mode) == 0o600 and st.st_uid == os.getuid()
    release()
    assert h.wait(WAIT) == "done"
    server._thread.join(WAIT)  # the server notices the run's end on its own (at most one poll later)
    assert server.closed and not os.path.lexists(entry)


def test_a_long_store_path_gets_a_pointer_beside_it_and_the_socket_in_the_private_runtime_dir(
        held, short_dir, tmp_path):
    deep = tmp_path / ("d" * 60) / ("e" * 60)
    deep.mkdir(parents=True)
    h, server, release = held(store=deep / "store.sqlite")
    entry = entry_path(deep / "store.sqlite", h.run_id)
    assert len(os.fsencode(entry)) > control.max_socket_path()
    st = os.lstat(entry)
    assert stat.S_ISREG(st.st_mode) and stat.S_IMODE(st.st_mode) == 0o600
    assert server.path.parent == control.runtime_dir() and str(server.path).startswith(short_dir)
    assert stat.S_IMODE(os.lstat(server.path.parent).st_mode) == 0o700
    assert stat.S_IMODE(os.lstat(server.path).st_mode) == 0o600
    with ControlClient(deep / "store.sqlite", h.run_id, who="far") as client:
        client.pause()
        client.resume()
    release()
    assert h.wait(WAIT) == "done"
    server.close()
    assert not os.path.lexists(entry) and not os.path.lexists(server.path)


def test_a_stale_socket_is_reported_by_clients_and_replaced_by_the_server(start, short_dir):
    store = os.path.join(short_dir, "s.sqlite")
    gate = threading.Event()
    fakes_engine.FakeMethod.on_checkpoint = lambda ctx, i: gate.wait(WAIT) if ctx.trial.index == 0 else None
    h = start(method_options="{checkpoints: 1}", participants=1, reps=1, store=store)
    try:
        entry = entry_path(store, h.run_id)
        dead = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)  # a crashed run's: bound, never unlinked
        dead.bind(str(entry))
        dead.close()
        with pytest.raises(ControlUnavailable, match="stale"):
            ControlClient(store, h.run_id).connect()
        server = ControlServer(h).start()
        try:
            assert server.replaced == "stale"
            with ControlClient(store, h.run_id) as client:
                assert client.state == "running"
        finally:
            server.close()
    finally:
        gate.set()
    assert h.wait(WAIT) == "done"


def test_no_socket_means_not_live(tmp_path):
    with pytest.raises(ControlUnavailable, match="has no control socket"):
        ControlClient(tmp_path / "store.sqlite", "nothing-here").connect()


def test_verdicts_and_answers_from_a_client_name_their_origin(start, short_dir, tmp_path):
    """A prompt's answer and a verdict reach the engine's thread later than the request: the origin goes
    with them into the events the engine's thread writes."""
    h = start(success="operator", headless=False, method_options="{ask: true}", participants=1, reps=1)
    server = ControlServer(h).start()
    answered = []
    try:
        with ControlClient(tmp_path / "store.sqlite", h.run_id, who="judge") as client:
            for _ in range(int(WAIT / 0.02)):
                if h.wait(0.02) == "done":
                    break
                for d in client.pending():
                    key = d["data"]["id"]
                    if key in answered:
                        continue
                    if d["kind"] == "prompt":
                        client.answer(key, "yes")
                    elif d["kind"] == "verdict-needed":
                        client.verdict(d["data"]["index"], d["data"]["index"] == 0)
                    answered.append(key)
    finally:
        server.close()
    assert h.wait(WAIT) == "done", answered
    ev = _events(tmp_path / "store.sqlite", h.run_id, {"answer", "verdict"})
    assert sorted(e["kind"] for e in ev) == ["answer", "answer", "verdict", "verdict"]
    assert all(e["data"]["source"] == "operator" and e["data"]["origin"].startswith("control socket: judge (pid ")
               for e in ev), ev
    with read_store(tmp_path / "store.sqlite") as r:
        assert [t["success"] for t in r.trial_rows(h.run_id) if t["final"]] == [True, False]


class _Recorder:
    """A stand-in engine that records each call (request parsing only: no socket, no thread)."""

    run_id = "rec-run"
    store_path = "rec.sqlite"
    state = "running"

    def __init__(self):
        self.calls = []

    def __getattr__(self, name):
        return lambda *a, **k: self.calls.append((name, a, k))


def test_request_arguments_are_checked_before_the_engine_is_called():
    rec = _Recorder()
    server = ControlServer(rec)
    ok = server.request(b'{"op": "answer", "args": {"id": "questionnaire-1", "value": {"q1": 3, "q2": ["a", "b"]}},'
                        b' "who": "x"}', pid=7)
    assert ok == {"ok": True, "state": "running"}
    assert rec.calls == [("answer", ("questionnaire-1", {"q1": 3, "q2": ["a", "b"]}),
                          {"origin": "control socket: x (pid 7)"})]
    for line, words in [
        (b'{"op": "answer", "args": {"id": "p", "value": {"q1": [1, -Infinity]}}}', "Infinity"),
        (b'{"op": "answer", "args": {"id": "p", "value": null, "extra": 1}}', "unknown argument 'extra'"),
        (b'{"op": "note", "args": {"text": "' + b"n" * (control.MAX_TEXT + 1) + b'"}}', "longer than"),
        (b'{"op": "verdict", "args": {"index": -1, "success": false}}', "'index' must be"),
        (b'{"op": "stop", "args": 5}', "'args' must be an object"),
    ]:
        reply = server.request(line)
        assert reply["ok"] is False and words in reply["error"], (line, reply)
    assert len(rec.calls) == 1  # none of the bad ones reached the engine


def test_after_the_run_ends_the_estop_is_still_taken_and_the_rest_refused():
    """The emergency stop is never refused (docs/engine.md, the state machine), not even through the socket
    in the moment between the run's end and the socket's close; a pause then is refused with a reason."""
    rec = _Recorder()
    rec.state = "done"
    server = ControlServer(rec)
    assert server.request(b'{"op": "estop", "who": "x"}', pid=7)["ok"] is True
    assert rec.calls == [("emergency_stop", (), {"origin": "control socket: x (pid 7)"})]
    reply = server.request(b'{"op": "pause", "who": "x"}', pid=7)
    assert reply["ok"] is False and "has ended" in reply["error"]
    assert len(rec.calls) == 1
