"""An interrupted ``softlab reproduce`` (kill -9, Ctrl-C) continues where it stopped: no finished trial runs again."""

import json
import signal
import subprocess
import time

import reproduce_env

from softlab.store.read import read_store

TRIALS = 8  # per protocol: 2 speeds x 4 repetitions, 0.15 s of real time each


def _start(tmp_path, executor):
    err = open(tmp_path / f"err-{time.monotonic_ns()}.txt", "w+")
    p = subprocess.Popen(reproduce_env.command("--store", "s.sqlite", "--out", "out", "--executor", executor),
                         cwd=tmp_path, env=reproduce_env.env(), stdout=subprocess.PIPE, stderr=err, text=True)
    return p, err


def _wait_for_done_lines(p, err, n, timeout=60):
    """Until both runs have started and n trials have finished."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and p.poll() is None:
        err.seek(0)
        text = err.read()
        if text.count("] done") >= n and "ch98 a: run " in text and "ch98 b: run " in text:
            return
        time.sleep(0.02)
    err.seek(0)
    raise AssertionError(f"no {n} finished trials in time:\n{err.read()}")


def _finished(store):
    """(run, index) -> (attempt, t_start, metrics) of every final attempt; and every attempt row's count."""
    out, counts = {}, {}
    with read_store(store) as r:
        for run in r.runs():
            for x in r.trial_rows(run["id"]):
                counts[(run["id"], x["index"])] = counts.get((run["id"], x["index"]), 0) + 1
                if x["final"]:
                    out[(run["id"], x["index"])] = (x["attempt"], x["t_start"], x["metrics"])
        statuses = {run["id"]: run["status"] for run in r.runs()}
    return out, counts, statuses


def _wait_until_no_run_is_running(store, timeout=20):
    """A killed caller's workers notice and stop their runs (within half a second each)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        statuses = _finished(store)[2]
        if statuses and "running" not in statuses.values():
            return statuses
        time.sleep(0.1)
    raise AssertionError(f"runs still running: {statuses}")


def _rerun_and_check(tmp_path, before, counts_before):
    p = subprocess.run(reproduce_env.command("--store", "s.sqlite", "--out", "out", "--executor", "thread"),
                       cwd=tmp_path, env=reproduce_env.env(), capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    assert "2 to run (2 resumed)" in p.stderr, p.stderr
    after, counts, statuses = _finished(tmp_path / "s.sqlite")
    assert set(statuses.values()) == {"done"} and len(statuses) == 2  # the same two runs, finished
    assert len(after) == 2 * TRIALS
    for key, row in before.items():  # a trial finished before the interruption is the same row, not re-run
        assert after[key] == row
        assert counts[key] == counts_before[key]
    done_lines = sum(line.count("] done") for line in p.stderr.splitlines())
    assert done_lines == 2 * TRIALS - len(before)  # only the trials still to run were run
    doc = json.loads((tmp_path / "out" / "reproduce.json").read_text())
    assert {o["how"] for o in doc["runs"] if o["run_id"]} == {"resumed"}
    assert {o["run_id"] for o in doc["runs"] if o["run_id"]} == set(statuses)


def test_kill_9_mid_way_then_rerun_completes_without_rerunning_finished_trials(tmp_path):
    reproduce_env.protocols(tmp_path / "protocols", sleep_s=0.15, reps=4)
    p, err = _start(tmp_path, "process")
    _wait_for_done_lines(p, err, 3)
    p.send_signal(signal.SIGKILL)
    p.wait(30)
    statuses = _wait_until_no_run_is_running(tmp_path / "s.sqlite")
    assert set(statuses.values()) == {"stopped"}  # the workers stopped their runs when their caller died
    before, counts, _ = _finished(tmp_path / "s.sqlite")
    assert 3 <= len(before) < 2 * TRIALS
    _rerun_and_check(tmp_path, before, counts)


def test_ctrl_c_stops_resumably_then_rerun_completes(tmp_path):
    reproduce_env.protocols(tmp_path / "protocols", sleep_s=0.15, reps=4)
    p, err = _start(tmp_path, "thread")
    _wait_for_done_lines(p, err, 2)
    p.send_signal(signal.SIGINT)
    assert p.wait(30) == 130
    err.seek(0)
    text = err.read()
    assert "Traceback" not in text and "interrupted: run the same command again to continue" in text, text
    before, counts, statuses = _finished(tmp_path / "s.sqlite")
    assert set(statuses.values()) == {"stopped"}
    assert 2 <= len(before) < 2 * TRIALS
    _rerun_and_check(tmp_path, before, counts)
