"""`softlab monitor` of a live run: its keys reach the engine through the control socket.

An in-process engine of the test fakes, served on its control socket, and
the monitor app fed from the store (as `softlab monitor RUN` builds it):
p and r pause and resume the engine, each recorded with the monitor as its
origin, and q leaves at once (the run is another process's). A finished
run, or one with no socket, gets no control: read-only as before.
"""

import asyncio
import shutil
import sys
import tempfile
import threading
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import fakes_engine  # noqa: E402
from fake_plugins import fake_plugins  # noqa: E402

pytest.importorskip("textual")

WAIT = 30


@pytest.fixture
def pm():
    with fake_plugins(fakes_engine, "fakes_engine") as m:
        yield m
    fakes_engine.FakeMethod.on_checkpoint = None


@pytest.fixture
def runtime(monkeypatch):
    d = tempfile.mkdtemp(prefix="slc")  # short: the socket beside a long tmp_path is bound here
    monkeypatch.setenv("XDG_RUNTIME_DIR", d)
    yield d
    shutil.rmtree(d, ignore_errors=True)


def _start(pm, tmp_path, gate):
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    def hold(ctx, i):  # trial 0 waits at its checkpoints (which publish the operator's events) until the gate
        while ctx.trial.index == 0 and not gate.wait(0.05):
            ctx.checkpoint()

    fakes_engine.FakeMethod.on_checkpoint = hold
    proto = tmp_path / "p.yaml"
    proto.write_text(fakes_engine.protocol_text(method_options="{checkpoints: 1}", participants=1, reps=1))
    return start_run(load_protocol(proto, pm=pm), store=tmp_path / "s.sqlite", pm=pm)


async def _until(pilot, app, test, what):
    for _ in range(int(WAIT / 0.05)):
        app.refresh_model()
        await pilot.pause()
        if test():
            return
        await asyncio.sleep(0.05)
    raise AssertionError(f"never: {what}")


async def test_the_monitors_keys_pause_and_resume_a_live_run_and_q_just_leaves(pm, tmp_path, runtime):
    from softlab.cli.monitor import _control
    from softlab.engine.control import ControlServer
    from softlab.store.read import read_store
    from softlab.tui.app import SoftlabApp
    from softlab.tui.sources import StoreSource

    gate = threading.Event()
    h = _start(pm, tmp_path, gate)
    server = ControlServer(h).start()
    store = tmp_path / "s.sqlite"
    try:
        control = _control(store, h.run_id, "running")
        assert control is not None and control.remote
        app = SoftlabApp(StoreSource(h.run_id, store, control=control), participant_view=False)
        async with app.run_test(size=(120, 32)) as pilot:
            await _until(pilot, app, lambda: app.model.status == "running", "the monitor shows the run running")
            await pilot.press("p")
            await _until(pilot, app, lambda: h.state == "paused" and app.model.status == "paused", "paused")
            await pilot.press("r")
            await _until(pilot, app, lambda: h.state == "running", "resumed")
            await pilot.press("q")  # no "stop the run?" question: the run is not this process's
            await pilot.pause()
            assert app.return_code == 0 and type(app.screen).__name__ != "QuitScreen"
        assert h.state == "running"
    finally:
        gate.set()
        server.close()
    assert h.wait(WAIT) == "done"
    with read_store(store) as r:
        ev = {e["kind"]: e for e in r.events(h.run_id) if e["kind"] in ("pause", "resume")}
    assert " via softlab monitor (pid " in ev["pause"]["data"]["origin"]
    assert ev["resume"]["data"]["origin"] == ev["pause"]["data"]["origin"]


def test_a_finished_run_or_one_without_a_socket_gets_no_control(pm, tmp_path, runtime):
    from softlab.cli.monitor import _control

    gate = threading.Event()
    h = _start(pm, tmp_path, gate)
    try:
        assert _control(tmp_path / "s.sqlite", h.run_id, "running") is None  # no server: read-only
    finally:
        gate.set()
    assert h.wait(WAIT) == "done"
    assert _control(tmp_path / "s.sqlite", h.run_id, "done") is None
