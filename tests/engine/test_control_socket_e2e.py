"""The control socket end to end: a real `softlab run --headless` process, driven from this one.

This test process is the second terminal: `softlab control` (in-process CLI)
and ControlClient connections pause, resume, note, e-stop and stop the run
(a headless run has no operator to resume after an e-stop: it ends stopped);
a third process that dies mid-line changes nothing; the events name each
action's origin; the socket goes with the run; a killed run's stale socket
is reported, then replaced by `softlab resume`.
"""

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import fakes_engine
from cli_run import cli
from softlab.engine.control import ControlClient, entry_path, read_pointer
from softlab.store.read import read_store

TESTS = Path(__file__).resolve().parents[1]
WAIT = 60  # seconds any wait may take before the test fails (never a timed assertion)
# slow trials: a run of 2 x 2 x 25 trials lasts minutes unless stopped, so it is live for every request
OPTS = "{sleep_s: 0.2, ticks: 5}"


def _env(runtime: str) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(TESTS), env.get("PYTHONPATH", "")])
    env["SOFTLAB_PLUGINS"] = "criteria"
    env["SOFTLAB_EXTRA_PLUGINS"] = "fakes_engine"
    env["XDG_RUNTIME_DIR"] = runtime
    return env


def _start(cmd, env, err_path):
    err = open(err_path, "w")
    p = subprocess.Popen([sys.executable, "-m", "softlab", *cmd], stdout=subprocess.PIPE, stderr=err, env=env,
                         text=True)
    p._err = err
    return p


def _events(store, run_id, kinds):
    with read_store(store) as r:
        return [e for e in r.events(run_id) if e["kind"] in kinds]


def test_a_second_process_drives_a_headless_run_through_its_socket(tmp_path, capsys, monkeypatch):
    runtime = str(tmp_path / "rt")
    os.mkdir(runtime, 0o700)
    monkeypatch.setenv("XDG_RUNTIME_DIR", runtime)
    proto = tmp_path / "p.yaml"
    proto.write_text(fakes_engine.protocol_text(method_options=OPTS, participants=2, reps=25))
    store = tmp_path / "s.sqlite"
    env = _env(runtime)
    p = _start(["run", str(proto), "--store", str(store), "--headless"], env, tmp_path / "err.txt")
    try:
        run_id = p.stdout.readline().strip()  # printed once the socket is open
        assert run_id.startswith("fake-run-"), (tmp_path / "err.txt").read_text()
        entry = entry_path(store, run_id)
        sock_path = entry if stat.S_ISSOCK(os.lstat(entry).st_mode) else read_pointer(entry)
        assert stat.S_IMODE(os.lstat(sock_path).st_mode) == 0o600
        assert stat.S_IMODE(os.lstat(entry).st_mode) == 0o600

        # a client that dies mid-line: the half request (a stop) is never acted on
        half = subprocess.Popen([sys.executable, "-c", (
            "import socket, sys, time\n"
            "s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)\n"
            f"s.connect({str(sock_path)!r})\n"
            "s.sendall(b'{\"op\": \"stop\", \"who\": \"half\"')\n"
            "print('sent', flush=True)\n"
            "time.sleep(600)\n")], stdout=subprocess.PIPE, text=True)
        assert half.stdout.readline().strip() == "sent"
        half.send_signal(signal.SIGKILL)
        half.wait(WAIT)

        code, out, err = cli(capsys, "control", run_id[:16], "pause", "--store", store, "--who", "alice")
        assert code == 0 and "paused" in out, err
        # two clients connected at once, each acting
        bob = ControlClient(store, run_id, who="bob").connect()
        carol = ControlClient(store, run_id, who="carol").connect()
        try:
            carol.note("from the second screen")
            assert bob.state == "paused"
            bob.resume()
            assert carol.state == "running"
        finally:
            bob.close()
            carol.close()
        # the e-stop aborts the trial in progress; a headless run has no operator to resume after it: stopped
        code, out, err = cli(capsys, "control", run_id, "estop", "--store", store, "--who", "dave")
        assert code == 0, err
        assert p.wait(WAIT) == 1  # stopped: resumable
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(WAIT)
        p._err.close()
    assert "stopped" in (tmp_path / "err.txt").read_text()
    assert not os.path.lexists(entry) and not os.path.lexists(sock_path)  # the socket went with the run
    code, _, err = cli(capsys, "control", run_id, "pause", "--store", store)
    assert code == 2 and "is not live: it ended stopped" in err and err.count("\n") == 1

    ev = _events(store, run_id, {"pause", "resume", "note", "estop", "stop"})
    origin = [(e["kind"], e["data"].get("origin", "").split(" (pid")[0]) for e in ev]
    assert origin[:4] == [("pause", "control socket: alice"), ("note", "control socket: carol"),
                          ("resume", "control socket: bob"), ("estop", "control socket: dave")], origin
    assert not any(e["data"].get("origin", "").startswith("control socket: half") for e in ev)
    with read_store(store) as r:
        rows = r.trial_rows(run_id)
    assert [t["status"] for t in rows].count("aborted") == 1


def test_a_killed_runs_stale_socket_is_reported_then_replaced_by_resume(tmp_path, capsys, monkeypatch):
    runtime = str(tmp_path / "rt")
    os.mkdir(runtime, 0o700)
    monkeypatch.setenv("XDG_RUNTIME_DIR", runtime)
    proto = tmp_path / "p.yaml"
    proto.write_text(fakes_engine.protocol_text(method_options=OPTS, participants=2, reps=25))
    store = tmp_path / "s.sqlite"
    env = _env(runtime)
    p = _start(["run", str(proto), "--store", str(store), "--headless"], env, tmp_path / "err1.txt")
    run_id = p.stdout.readline().strip()
    p.send_signal(signal.SIGKILL)
    p.wait(WAIT)
    p._err.close()
    entry = entry_path(store, run_id)
    assert os.path.lexists(entry)  # kill -9: nobody removed it
    code, _, err = cli(capsys, "control", run_id, "status", "--store", store)
    assert code == 2 and "is not live" in err and "stale" in err and err.count("\n") == 1

    r = _start(["resume", run_id, "--store", str(store), "--headless"], env, tmp_path / "err2.txt")
    try:
        deadline = time.monotonic() + WAIT
        while "stale control socket" not in (tmp_path / "err2.txt").read_text():
            assert r.poll() is None and time.monotonic() < deadline, (tmp_path / "err2.txt").read_text()
            time.sleep(0.05)
        code, out, err = cli(capsys, "control", run_id, "status", "--store", store)
        assert code == 0 and f"run {run_id}: running" in out, err
        code, out, err = cli(capsys, "control", run_id, "stop", "--store", store, "--who", "erin")
        assert code == 0, err
        assert r.wait(WAIT) == 1
    finally:
        if r.poll() is None:
            r.kill()
            r.wait(WAIT)
        r._err.close()
    assert not os.path.lexists(entry)
    stops = _events(store, run_id, {"stop"})
    assert len(stops) == 1 and stops[0]["data"]["origin"].startswith("control socket: erin (pid ")
    with read_store(store) as rd:
        info = rd.run(run_id, schedule=False)
    assert info["status"] == "stopped" and "erin" in info["reason"]
