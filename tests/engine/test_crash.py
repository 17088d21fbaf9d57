"""Crash safety: SIGKILL a running `softlab run` at random moments, resume each time, compare with an
uninterrupted run of the same seed.

The fake method sleeps a few ms of real time per trial so that kills land
mid-trial. Checked: no completed trial is lost (every trial reported done
on stderr before the kill is in the store after it), none is duplicated
(one final attempt per index), every cut-off attempt is kept and marked, and
the final trial table equals the uninterrupted run's.
"""

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import fakes_engine
from softlab.store.read import read_store

TESTS = Path(__file__).resolve().parents[1]
OPTS = "{sleep_s: 0.03, ticks: 10}"
KILLS = 10


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(TESTS), env.get("PYTHONPATH", "")])
    env["SOFTLAB_PLUGINS"] = "criteria"
    env["SOFTLAB_EXTRA_PLUGINS"] = "fakes_engine"
    return env


def _comparable(rows):
    # == on the floats, times included: a resumed run replays the same computation from the same state
    return [(r["index"], r["status"], r["success"], r["outcome"], r["retry"], r["metrics"], r["t_start"],
             r["t_stop"]) for r in rows if r["final"]]


def _done_lines(text: str) -> set[int]:
    out = set()
    for line in text.splitlines():
        if line.startswith("[") and "] done" in line:
            out.add(int(line[1:line.index("/")]) - 1)
    return out


def test_kill9_at_random_moments_then_resume_equals_an_uninterrupted_run(pm, tmp_path):
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    proto = tmp_path / "crash.yaml"
    proto.write_text(fakes_engine.protocol_text(method_options=OPTS, participants=2, reps=8))
    ref = start_run(load_protocol(proto, pm=pm), store=tmp_path / "ref.sqlite", pm=pm)
    assert ref.wait(60) == "done"
    with read_store(tmp_path / "ref.sqlite") as r:
        expected = _comparable(r.trial_rows(ref.run_id))
    assert len(expected) == 32

    store = tmp_path / "crash.sqlite"
    rng = random.Random(20261212)
    env = _env()
    run_id = None
    kills = 0
    finished = False
    for attempt in range(40):
        if run_id is None:
            cmd = [sys.executable, "-m", "softlab", "run", str(proto), "--store", str(store), "--headless"]
        else:
            cmd = [sys.executable, "-m", "softlab", "resume", run_id, "--store", str(store), "--headless"]
        err_path = tmp_path / f"err{attempt}.txt"
        with open(err_path, "w") as err:
            p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, env=env, text=True)
            if run_id is None:
                run_id = p.stdout.readline().strip()
                assert run_id.startswith("fake-run-"), run_id
            if kills < KILLS:
                # wait until the engine is into its trials, then a random moment (most land mid-trial)
                deadline = time.monotonic() + 30
                while "] " not in err_path.read_text() and "resuming" not in err_path.read_text():
                    if p.poll() is not None or time.monotonic() > deadline:
                        break
                    time.sleep(0.005)
                time.sleep(rng.uniform(0.0, 0.12))
                if p.poll() is None:
                    p.send_signal(signal.SIGKILL)
                    kills += 1
            p.wait(60)
        reported = _done_lines(err_path.read_text())
        with read_store(store) as r:
            rows = r.trial_rows(run_id)
            status = r.run(run_id)["status"]
        finals = [x["index"] for x in rows if x["final"]]
        assert len(finals) == len(set(finals)), "a trial was recorded twice"
        assert reported <= set(finals), f"trials reported done were lost: {reported - set(finals)}"
        if p.returncode == 0:
            assert status == "done"
            finished = True
            break
        assert p.returncode == -signal.SIGKILL, err_path.read_text()
    assert finished and kills >= KILLS
    with read_store(store) as r:
        rows = r.trial_rows(run_id)
        pose = r.stream(run_id, "pose")
    assert _comparable(rows) == expected
    cut = [x for x in rows if not x["final"]]
    assert len(cut) >= KILLS // 2, f"only {len(cut)} kills landed mid-trial"
    print(f"{kills} kills, {len(cut)} cut-off attempts")
    assert all(x["status"] == "cutoff" and x["cutoff"] for x in cut)
    # cut-off attempts come before the final attempt of the same trial and keep their own samples
    for x in cut:
        fin = next(y for y in rows if y["index"] == x["index"] and y["final"])
        assert x["attempt"] < fin["attempt"]
    final_attempts = {(x["index"], x["attempt"]) for x in rows if x["final"]}
    counts = pose.groupby(["index", "attempt"]).size()
    assert all(counts[k] == 10 for k in final_attempts)
