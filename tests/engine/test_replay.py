"""Stop and resume replays exactly: the final trials of a stopped-and-resumed run equal an uninterrupted run's.

Every way a run can be stopped cleanly is covered: the API's stop request
(mid-trial, between trials, during a retry), Ctrl-C (SIGINT) and SIGTERM to a
``softlab run`` subprocess. ``==`` on the floats is right here: the resumed
trials replay the same computation from the same state, so any difference
(once the 12th digit of durations, from a clock restarted at the cut-off
attempt's end instead of its start) is a bug. Each stop also records what
stopped the run, shown by ``softlab show`` and the run's last line.
"""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import fakes_engine
from softlab.store.read import read_store

from engine_helpers import Box

TESTS = Path(__file__).resolve().parents[1]
# 333 Hz and 37 ticks: time stamps that are not round in binary, so a shifted clock shows in the durations
OPTS = "{checkpoints: 3, ticks: 37, rate_hz: 333}"


def _final(store, run_id):
    """The final attempts as comparable tuples (attempt numbers aside: a rerun's is one more) and their samples."""
    with read_store(store) as r:
        rows = [x for x in r.trial_rows(run_id) if x["final"]]
        pose = r.stream(run_id, "pose")
    table = [(x["index"], x["status"], x["success"], x["outcome"], x["retry"], x["metrics"], x["t_start"],
              x["t_stop"]) for x in rows]
    samples = {x["index"]: pose[(pose["index"] == x["index"]) & (pose["attempt"] == x["attempt"])]
               .drop(columns=["attempt"]).reset_index(drop=True) for x in rows}
    return table, samples


def _assert_replayed(reference, resumed):
    (ref_table, ref_samples), (table, samples) = reference, resumed
    assert table == ref_table
    assert ref_samples.keys() == samples.keys()
    for i in ref_samples:
        assert ref_samples[i].equals(samples[i]), f"trial {i}: samples differ"


def _reference(pm, path, tmp_path):
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    h = start_run(load_protocol(path, pm=pm), store=tmp_path / "ref.sqlite", pm=pm)
    assert h.wait(60) == "done"
    return _final(tmp_path / "ref.sqlite", h.run_id)


def _stop_and_resume(pm, path, store, *, stop_in_trial=None, stop_after_trial=None, retry=None, reason=None):
    """Start a run, stop it through the API (in a trial, after one, or in a retry's attempt), resume it."""
    from softlab.engine.runner import resume_run, start_run
    from softlab.protocol.loader import load_protocol

    box = Box()
    fired = threading.Event()

    def hook(ctx, i):
        if ctx.trial.index == stop_in_trial and i == 1 and (retry is None or ctx.attempt == retry) \
                and not fired.is_set():
            fired.set()
            box["h"].stop(reason) if reason else box["h"].stop()

    def after(d):
        if d["type"] == "trial-stop" and d["index"] == stop_after_trial and d["final"] and not fired.is_set():
            fired.set()
            box["h"].stop()

    fakes_engine.FakeMethod.on_checkpoint = hook if stop_in_trial is not None else None
    h = start_run(load_protocol(path, pm=pm), store=store, pm=pm, observers=[after])
    box["h"] = h
    assert h.wait(60) == "stopped" and fired.is_set()
    fakes_engine.FakeMethod.on_checkpoint = None
    h2 = resume_run(h.run_id, store=store, pm=pm)
    assert h2.wait(60) == "done"
    return h.run_id


@pytest.mark.parametrize("where", [{"stop_in_trial": 5}, {"stop_after_trial": 4}, {"stop_in_trial": 0}],
                         ids=["mid-trial", "between-trials", "first-trial"])
def test_api_stop_and_resume_equals_an_uninterrupted_run(pm, write_protocol, tmp_path, where):
    path = write_protocol(method_options=OPTS, reps=3)
    reference = _reference(pm, path, tmp_path)
    store = tmp_path / "s.sqlite"
    run_id = _stop_and_resume(pm, path, store, **where)
    with read_store(store) as r:
        cut = [x for x in r.trial_rows(run_id) if not x["final"]]
    assert len(cut) == (0 if "stop_after_trial" in where else 1)
    _assert_replayed(reference, _final(store, run_id))


def test_a_stop_during_a_retry_resumes_with_the_same_retry(pm, write_protocol, tmp_path):
    path = write_protocol(method_options="{checkpoints: 3, ticks: 37, rate_hz: 333, fail_trials: [3], "
                                         "fail_times: 1, fail_at_tick: 20}", reps=3)
    reference = _reference(pm, path, tmp_path)
    store = tmp_path / "s.sqlite"
    run_id = _stop_and_resume(pm, path, store, stop_in_trial=3, retry=1)
    with read_store(store) as r:
        attempts = [(x["attempt"], x["retry"], x["status"]) for x in r.trial_rows(run_id) if x["index"] == 3]
    assert attempts == [(0, 0, "failed"), (1, 1, "cutoff"), (2, 1, "done")]
    _assert_replayed(reference, _final(store, run_id))


def test_a_questionnaire_cut_off_by_a_stop_is_given_on_resume_as_it_would_have_been(pm, write_protocol,
                                                                                     tmp_path):
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    extra = ("questionnaires:\n  - name: effort\n    when: end_of_participant\n    items:\n"
             "      - {id: q1, text: how hard, type: likert, points: 7}\n"
             "      - {id: q2, text: trials so far, type: text}\n")
    path = write_protocol(method_options=OPTS, reps=2, extra=extra)

    def answers(store, run_id):
        with read_store(store) as r:
            return [(e["data"]["key"], e["data"]["answers"], e["t"]) for e in r.events(run_id)
                    if e["kind"] == "questionnaire-answer"]

    ref = start_run(load_protocol(path, pm=pm), store=tmp_path / "ref.sqlite", pm=pm)
    assert ref.wait(60) == "done"
    expected = answers(tmp_path / "ref.sqlite", ref.run_id)
    assert len(expected) == 2
    store = tmp_path / "s.sqlite"
    run_id = _stop_and_resume(pm, path, store, stop_after_trial=3)  # P01's last trial: before their questionnaire
    assert answers(store, run_id) == expected


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
                SOFTLAB_PLUGINS="criteria", SOFTLAB_EXTRA_PLUGINS="fakes_engine")


@pytest.mark.parametrize("sig, reason", [(signal.SIGINT, "stopped by the operator (Ctrl-C)"),
                                         (signal.SIGTERM, "terminated by signal SIGTERM"),
                                         (signal.SIGHUP, "terminated by signal SIGHUP")],
                         ids=["SIGINT", "SIGTERM", "SIGHUP"])
def test_a_signal_stops_a_cli_run_records_why_and_resume_replays_exactly(pm, write_protocol, tmp_path, sig,
                                                                       reason):
    # real time passes inside the control loop, so the signal most often cuts a trial off mid-loop
    path = write_protocol(method_options="{ticks: 37, rate_hz: 333, step_sleep_s: 0.004}", reps=3)
    reference = _reference(pm, path, tmp_path)
    store = tmp_path / "s.sqlite"
    env = _env()
    p = subprocess.Popen([sys.executable, "-m", "softlab", "run", str(path), "--store", str(store), "--headless"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True)
    run_id = p.stdout.readline().strip()
    done = 0
    while done < 3:  # three trials done, then the signal lands in the fourth (or between)
        line = p.stderr.readline()
        assert line, "the run ended before the signal"
        done += "] done" in line
    time.sleep(0.05)  # into the fourth trial's control loop (most often; any moment must replay exactly)
    p.send_signal(sig)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 1, err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"stopped ({reason}): ") and f"softlab resume {run_id} --store {store}" in last, last
    assert "Traceback" not in err
    with read_store(store) as r:
        info = r.run(run_id)
        assert (info["status"], info["reason"]) == ("stopped", reason)
        assert 3 <= sum(x["final"] for x in r.trial_rows(run_id)) < 12
    shown = subprocess.run([sys.executable, "-m", "softlab", "show", run_id, "--store", str(store)], env=env,
                           capture_output=True, text=True, timeout=60)
    assert f"stopped ({reason})" in shown.stdout.splitlines()[0], shown.stdout + shown.stderr
    res = subprocess.run([sys.executable, "-m", "softlab", "resume", run_id, "--store", str(store), "--headless"],
                         env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout == run_id + "\n"
    _assert_replayed(reference, _final(store, run_id))


def test_an_api_stop_records_who_asked(pm, start, tmp_path):
    box = Box()
    fakes_engine.FakeMethod.on_checkpoint = lambda ctx, i: box["h"].stop("stopped by the campaign's time limit")
    h = start(method_options="{checkpoints: 1}")
    box["h"] = h
    assert h.wait(30) == "stopped"
    assert h.reason == "stopped by the campaign's time limit"
    with read_store(tmp_path / "store.sqlite") as r:
        assert r.run(h.run_id)["reason"] == "stopped by the campaign's time limit"
        stops = [e for e in r.events(h.run_id) if e["kind"] == "stop"]
    assert [e["data"]["reason"] for e in stops] == ["stopped by the campaign's time limit"]


def test_a_stop_without_a_reason_is_the_operators_and_the_first_stop_wins(pm, start, tmp_path):
    box = Box()

    def twice(ctx, i):
        box["h"].stop()
        box["h"].stop("terminated by signal SIGTERM")  # a second stop changes nothing

    fakes_engine.FakeMethod.on_checkpoint = twice
    h = start(method_options="{checkpoints: 1}")
    box["h"] = h
    assert h.wait(30) == "stopped"
    with read_store(tmp_path / "store.sqlite") as r:
        assert r.run(h.run_id)["reason"] == "stopped by the operator"


RIG = """\
name: fake-rig
devices:
  arm:
    plugin: fake_arm
    limits: {{max_linear_velocity: {vmax}}}
  ft: {{plugin: fake_ft}}
"""


def _rig_protocol(tmp_path, vmax=0.5):
    """The fake protocol with its rig in a file of its own (the fake protocol's rig is inline)."""
    text = fakes_engine.protocol_text(method_options=OPTS, reps=3)
    inline = "rig:\n  name: fake-rig\n  devices:\n    arm: {plugin: fake_arm}\n    ft: {plugin: fake_ft}\n"
    assert inline in text
    (tmp_path / "fake-rig.yaml").write_text(RIG.format(vmax=vmax))
    path = tmp_path / "rigged.yaml"
    path.write_text(text.replace(inline, "rig: fake-rig.yaml\n"))
    return path


def test_resume_uses_the_rig_recorded_with_the_run_and_warns_when_the_file_changed(pm, tmp_path, capsys):
    from softlab.cli.app import main
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    path = _rig_protocol(tmp_path)
    reference = _reference(pm, path, tmp_path)
    store = tmp_path / "s.sqlite"
    box = Box()
    fired = threading.Event()

    def hook(ctx, i):
        if ctx.trial.index == 5 and i == 1 and not fired.is_set():
            fired.set()
            box["h"].stop()

    fakes_engine.FakeMethod.on_checkpoint = hook
    h = start_run(load_protocol(path, pm=pm), store=store, pm=pm)
    box["h"] = h
    assert h.wait(60) == "stopped"
    fakes_engine.FakeMethod.on_checkpoint = None
    with read_store(store) as r:
        info = r.run(h.run_id)
    assert info["rig_path"] == str((tmp_path / "fake-rig.yaml").resolve())
    assert info["rig_text"] == RIG.format(vmax=0.5)

    # between stop and resume the rig file is edited: a limit the method's 0.05 m/s would now run into
    (tmp_path / "fake-rig.yaml").write_text(RIG.format(vmax=0.01))
    with pytest.raises(SystemExit) as e:
        main(["resume", h.run_id, "--store", str(store), "--headless"])
    err = capsys.readouterr().err
    assert e.value.code == 0, err
    warning = [x for x in err.splitlines() if x.startswith("warning: ")]
    assert len(warning) == 1 and "fake-rig.yaml has changed" in warning[0] and "recorded with the run" in warning[0]
    _assert_replayed(reference, _final(store, h.run_id))
    with read_store(store) as r:
        assert not [e for e in r.events(h.run_id) if e["kind"] == "limit"]
        assert [e["message"] for e in r.events(h.run_id) if e["kind"] == "notice"] == [warning[0][len("warning: "):]]


def test_resume_with_the_files_unchanged_says_nothing(pm, tmp_path, capsys):
    from softlab.cli.app import main

    path = _rig_protocol(tmp_path)
    store = tmp_path / "s.sqlite"
    fakes_engine.FakeMethod.on_checkpoint = None
    with pytest.raises(SystemExit):
        main(["run", str(path), "--store", str(store), "--headless", "--seed", "3"])
    run_id = capsys.readouterr().out.strip()
    with read_store(store) as r:
        assert r.run(run_id)["status"] == "done"
    import sqlite3

    con = sqlite3.connect(store)  # make it look stopped after trial 4: the last trials' rows removed
    con.execute("DELETE FROM trials WHERE run=? AND idx>=4", (run_id,))
    con.execute("UPDATE runs SET status='stopped' WHERE id=?", (run_id,))
    con.commit()
    con.close()
    with pytest.raises(SystemExit) as e:
        main(["resume", run_id, "--store", str(store), "--headless"])
    err = capsys.readouterr().err
    assert e.value.code == 0 and "warning" not in err, err


def test_a_store_of_schema_version_1_is_read_migrated_and_its_runs_resume_from_the_disk_rig(pm, tmp_path,
                                                                                          capsys):
    """Stores written before rigs were recorded: readers take them as they are, a writer adds the columns,
    and resuming one of their runs falls back to the rig file on disk, with a notice."""
    import sqlite3

    from softlab.engine.runner import resume_run, start_run
    from softlab.protocol.loader import load_protocol
    from softlab.store.schema import SCHEMA_VERSION

    path = _rig_protocol(tmp_path)
    store = tmp_path / "old.sqlite"
    box = Box()
    fakes_engine.FakeMethod.on_checkpoint = lambda ctx, i: box["h"].stop() if ctx.trial.index == 2 else None
    h = start_run(load_protocol(path, pm=pm), store=store, pm=pm)
    box["h"] = h
    assert h.wait(60) == "stopped"
    fakes_engine.FakeMethod.on_checkpoint = None
    con = sqlite3.connect(store)  # back to schema version 1: no rig columns
    con.execute("ALTER TABLE runs DROP COLUMN rig_text")
    con.execute("ALTER TABLE runs DROP COLUMN rig_path")
    con.execute("PRAGMA user_version=1")
    con.commit()
    con.close()
    with read_store(store) as r:
        info = r.run(h.run_id)
    assert info["status"] == "stopped" and info["rig_text"] is None
    h2 = resume_run(h.run_id, store=store, pm=pm)
    assert h2.wait(60) == "done"
    assert len(h2.notices) == 1 and "predates recorded rigs" in h2.notices[0]
    con = sqlite3.connect(store)
    assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert {"rig_path", "rig_text"} <= {c[1] for c in con.execute("PRAGMA table_info(runs)")}
    con.close()
