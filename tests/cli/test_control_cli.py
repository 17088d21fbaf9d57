"""`softlab control RUN ACTION`: every refusal is one `error:` line and exit code 2, never a traceback.

The requests that reach a live run are tested end to end in
tests/engine/test_control_socket_e2e.py; here, what the CLI refuses itself.
"""

import sys
import threading
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import fakes_engine  # noqa: E402
from fake_plugins import fake_plugins  # noqa: E402
from cli_run import cli  # noqa: E402


@pytest.fixture
def pm():
    with fake_plugins(fakes_engine, "fakes_engine") as m:
        yield m
    fakes_engine.FakeMethod.on_checkpoint = None


def _start(pm, tmp_path, gate=None):
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    if gate is not None:
        fakes_engine.FakeMethod.on_checkpoint = lambda ctx, i: gate.wait(30)
    proto = tmp_path / "p.yaml"
    proto.write_text(fakes_engine.protocol_text(method_options="{checkpoints: 1}", participants=1, reps=1))
    return start_run(load_protocol(proto, pm=pm), store=tmp_path / "s.sqlite", pm=pm)


def _one_error(code, err, *words):
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1, err
    for w in words:
        assert w in err, err


def test_bad_actions_and_arguments_are_refused_before_anything_is_sent(pm, tmp_path, capsys):
    h = _start(pm, tmp_path)
    assert h.wait(30) == "done"
    store = tmp_path / "s.sqlite"
    code, _, err = cli(capsys, "control", h.run_id, "paws", "--store", store)
    _one_error(code, err, "unknown action 'paws'", "pause")
    code, _, err = cli(capsys, "control", h.run_id, "verdict", "1", "maybe", "--store", store)
    _one_error(code, err, "verdict: expected a trial index and success or failure", "usage")
    code, _, err = cli(capsys, "control", h.run_id, "pause", "now", "--store", store)
    _one_error(code, err, "pause takes no arguments")
    code, _, err = cli(capsys, "control", h.run_id, "note", "--store", store)
    _one_error(code, err, "note: no text given")


def test_a_missing_store_an_unknown_run_and_a_finished_run_are_one_line_each(pm, tmp_path, capsys):
    code, _, err = cli(capsys, "control", "x", "pause", "--store", tmp_path / "missing.sqlite")
    _one_error(code, err, "no store")
    h = _start(pm, tmp_path)
    assert h.wait(30) == "done"
    code, _, err = cli(capsys, "control", "nope", "pause", "--store", tmp_path / "s.sqlite")
    _one_error(code, err, "nope")
    code, _, err = cli(capsys, "control", h.run_id, "stop", "--store", tmp_path / "s.sqlite")
    _one_error(code, err, f"run {h.run_id} is not live: it ended done", "softlab show")


def test_a_running_run_without_a_socket_is_not_live_here(pm, tmp_path, capsys):
    """A run started in-process (not by `softlab run`) has no socket: the CLI says so, exit 2."""
    gate = threading.Event()
    h = _start(pm, tmp_path, gate)
    try:
        code, _, err = cli(capsys, "control", h.run_id, "pause", "--store", tmp_path / "s.sqlite")
        _one_error(code, err, "has no control socket", "not running on this machine")
        assert h.state == "running"
    finally:
        gate.set()
    assert h.wait(30) == "done"


def test_status_lists_what_the_run_waits_for(pm, tmp_path, capsys, monkeypatch):
    import shutil
    import tempfile

    from softlab.engine.control import ControlServer

    runtime = tempfile.mkdtemp(prefix="slc")  # short: the socket (beside a long tmp_path) goes here
    monkeypatch.setenv("XDG_RUNTIME_DIR", runtime)
    gate = threading.Event()
    h = _start(pm, tmp_path, gate)
    server = ControlServer(h).start()
    try:
        code, out, err = cli(capsys, "control", h.run_id, "status", "--store", tmp_path / "s.sqlite")
        assert code == 0 and out.startswith(f"run {h.run_id}: running (pid "), err
        code, out, err = cli(capsys, "control", h.run_id, "verdict", "0", "success", "--store", tmp_path / "s.sqlite")
        _one_error(code, err, "refused 'verdict'", "trial 0 awaits no verdict")
    finally:
        gate.set()
        server.close()
        shutil.rmtree(runtime, ignore_errors=True)
    assert h.wait(30) == "done"
