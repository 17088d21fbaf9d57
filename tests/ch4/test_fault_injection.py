"""Injected faults on the ch. 4 rig in simulation, through the engine and the store.

Each fault is declared in the protocol (``faults.inject``) or the rig
(``devices.ROLE.faults``); each test checks the four promises of
docs/safety.md: the rig is in its safe state within one control cycle of the
fault being detectable, the trial is marked (status failed, the fault's kind
in its outcome or events), the run follows its fault policy, and every sample
recorded before the fault is in the store. Virtual time: nothing here waits
on the wall clock.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from softlab.engine.runner import run_protocol
from softlab.errors import ProtocolError, RunFailed
from softlab.hardware.faults import FaultInjector
from softlab.protocol.loader import check_text
from softlab.protocol.schema import InjectedFault
from softlab.store.read import read_store

RATE = 1000.0
DECIM = 10  # rate / record_rate


def protocol(tmp_path, inject: str = "", policy: str = "skip", retries: int = 0, trials: int = 2,
             rig_faults: str = "", safety: str = "", seed: int = 3):
    text = f"""
format: 1
name: ch4_faults
rig:
  name: faulty
  devices:
    arm: {{plugin: velocity_arm}}
    ft:
      plugin: ati_netft
      options: {{sim: {{noise_force: 0.0, noise_torque: 0.0}}}}
{textwrap.indent(rig_faults, '      ')}
world: {{plugin: cooperative_transport_world}}
method:
  plugin: cooperative_transport
  options:
    rate_hz: {RATE:g}
    record_rate_hz: {RATE / DECIM:g}
    timeout_s: 0.6
    tasks: {{short: {{displacement: [0.12, 0.0, 0.0]}}}}
    task: short
participants: {{kind: virtual, count: 1, model: {{skill: skilled}}}}
phases:
  - name: test
    repetitions: {trials}
faults:
  policy: {policy}
  retries: {retries}
{textwrap.indent(inject, '  ')}
{safety}
seed: {seed}
"""
    p = tmp_path / "p.yaml"
    p.write_text(text)
    return p


def run(path, store):
    try:
        return run_protocol(path, store=store)
    except RunFailed:  # an aborted run is what some policies ask for: the store is what is checked
        return read_store(store).runs()[0]["id"]


def fault_events(store, run_id):
    ev = read_store(store).events(run_id)
    return [e for e in ev if e["kind"] == "fault"], [e for e in ev if e["kind"] == "fault-injected"]


def rows_through(cycle: int) -> int:
    """Rows recorded up to a fault in ``cycle``: every DECIM-th cycle before it, and the fault's own."""
    return len(range(0, cycle, DECIM)) + 1


def stored_rows(store, run_id, index, stream="status"):
    df = read_store(store).stream(run_id, stream, index=index)
    return len(df)


def test_a_frozen_ft_reading_is_caught_by_the_stale_check_and_the_zero_twist_comes_in_that_cycle(tmp_path):
    """freeze at 0.2 s into trial 0: the reading and its timestamp stop; stale_cycles later the same cycle
    commands zero, the trial fails with 'fault: stale', trial 1 (not selected) runs normally (policy skip)."""
    p = protocol(tmp_path, inject="inject: {ft: [{kind: freeze, at_s: 0.2, trials: [0]}]}")
    store = tmp_path / "s.sqlite"
    run_id = run(p, store)
    trials = read_store(store).trial_rows(run_id)
    assert [(t["index"], t["status"]) for t in trials] == [(0, "failed"), (1, "done")]
    t0 = trials[0]
    assert t0["outcome"] == "fault: stale" and not t0["success"]
    assert t0["metrics"]["fault_latency_cycles"] == 0.0
    faults, injected = fault_events(store, run_id)
    assert [e["index"] for e in injected] == [0] and injected[0]["data"]["fault_kind"] == "freeze"
    (ev,) = [e for e in faults if e["index"] == 0]
    assert ev["data"]["fault_kind"] == "stale" and ev["data"]["zero_twist_cycle"] == ev["data"]["cycle"]
    # detectable once the timestamp has not advanced for stale_cycles (20) cycles after the freeze at 0.2 s
    freeze_cycle = round((injected[0]["t"] - t0["t_start"]) * RATE)
    assert freeze_cycle == 200
    assert ev["data"]["cycle"] == freeze_cycle + 20
    # every sample up to and including the fault cycle is stored: one row every DECIM cycles, plus the fault's
    assert stored_rows(store, run_id, 0) == rows_through(ev["data"]["cycle"])
    last = read_store(store).stream(run_id, "twist", index=0).iloc[-1]
    assert (last[["vx", "vy", "vz", "wx", "wy", "wz"]] == 0).all()


def test_an_arm_that_raises_mid_trial_ends_it_safe_with_its_samples_and_the_abort_policy_ends_the_run(tmp_path):
    """A RuntimeError (not a DeviceFault) from command_twist at its 252nd call: the engine puts the rig in
    its safe state, marks the trial, aborts the run (policy abort), and the 25 rows recorded before are kept
    (they were still in the method's buffer: lost before the fix)."""
    p = protocol(tmp_path, rig_faults="", inject=(
        "inject: {arm: [{kind: raise, error: RuntimeError, message: servo driver crashed, at_call: 252, "
        "methods: [command_twist]}]}"), policy="abort")
    store = tmp_path / "s.sqlite"
    run_id = run(p, store)
    s = read_store(store)
    assert s.run(run_id)["status"] == "aborted"
    trials = s.trial_rows(run_id)
    assert [(t["index"], t["status"]) for t in trials] == [(0, "failed")]  # trial 1 never ran
    assert "RuntimeError" in trials[0]["outcome"]
    faults, injected = fault_events(store, run_id)
    assert injected[0]["data"] == {"device": "arm", "fault_kind": "raise", "fault": 0, "call": 252}
    assert faults[0]["data"]["error"] == "RuntimeError" and faults[0]["data"]["policy"] == "abort"
    # call 1 is the zero twist before the loop; call 252 is in cycle 250: cycles 0..249 recorded every 10th
    assert stored_rows(s and store, run_id, 0) == 25


def test_latency_on_the_ft_overruns_every_cycle_and_the_sim_watchdog_stops_the_arm(tmp_path):
    """2 ms added to every F/T read at 1 kHz (virtual time): each cycle misses its deadline; after the
    engine's miss_limit (5) in a row the watchdog puts the rig in its safe state (undetected before: the
    simulated loop knew no deadlines)."""
    p = protocol(tmp_path, rig_faults="faults: [{kind: latency, delay_s: 0.002, at_s: 0.1, trials: [0]}]",
                 policy="retry", retries=1)
    store = tmp_path / "s.sqlite"
    run_id = run(p, store)
    s = read_store(store)
    trials = s.trial_rows(run_id)
    # retry: trial 0 faults twice (the fault is declared for trial 0, every attempt), then trial 1 is clean
    assert [(t["index"], t["status"], t["final"]) for t in trials] == [
        (0, "failed", False), (0, "failed", True), (1, "done", True)]
    faults, injected = fault_events(store, run_id)
    assert [e["data"]["fault_kind"] for e in faults] == ["watchdog", "watchdog"]
    assert trials[0]["outcome"] == "fault: watchdog (DeviceFault)"  # the kind, not only the type
    assert [e["attempt"] for e in injected] == [0, 1]
    # the watchdog trips at the fifth overrun cycle: 100 clean cycles, then 5 of 3 ms (2 ms + the tick)
    for e, t in zip(injected, trials):
        assert e["t"] - t["t_start"] == pytest.approx(0.1, abs=1.5e-3)
    assert stored_rows(store, run_id, 0) == 2 * 11  # per attempt cycles 0, 10, ..., 100: kept for both


def test_a_noise_burst_on_the_ft_reading_is_caught_by_the_force_limit(tmp_path):
    """Noise of 1 kN rms from 0.15 s: the guard above the injector sees it, max_force (60 N) faults."""
    p = protocol(tmp_path, inject="inject: {ft: [{kind: noise_burst, amplitude: 1000.0, at_s: 0.15, for_s: 0.05}]}",
                 safety="safety: {max_force: 60}", trials=1)
    store = tmp_path / "s.sqlite"
    run_id = run(p, store)
    (t0,) = read_store(store).trial_rows(run_id)
    assert t0["status"] == "failed" and t0["outcome"] == "fault: limit"
    faults, injected = fault_events(store, run_id)
    assert injected[0]["data"]["fault_kind"] == "noise_burst"
    assert faults[0]["data"]["cycle"] == faults[0]["data"]["zero_twist_cycle"]
    assert faults[0]["data"]["cycle"] >= 150
    assert (read_store(store).events(run_id, kind="limit")[0]["data"]["limit"]) == "max_force"


def test_injected_faults_are_drawn_from_the_trial_seed_and_replay(tmp_path):
    """p = 0.5 over 6 trials: the same seed hits the same trials (a resumed run replays them), another seed
    may not; the noise of a burst is the same for the same trial."""
    f = [InjectedFault(kind="noise_burst", amplitude=1.0, p=0.5)]

    class Dev:
        def read(self):
            return np.zeros(6), 0.0

        def safe_state(self):
            pass

    def draws(seed):
        inj = FaultInjector(Dev(), "ft", f, None)
        out = []
        for i in range(6):
            inj.begin_trial(i, seed + i, 0)
            out.append(np.round(inj.call("read", Dev().read, (), {})[0], 12).tolist())
        return out

    a, b = draws(11), draws(11)
    assert a == b
    hit = [any(v != 0 for v in row) for row in a]
    assert 0 < sum(hit) < 6  # some hit, some not, at p = 0.5 with these seeds
    assert draws(12) != a


def test_a_fault_for_a_role_the_rig_lacks_or_a_key_of_another_kind_is_a_located_validation_error(tmp_path):
    p = protocol(tmp_path, inject="inject: {hand: [{kind: freeze}]}")
    loaded, problems = check_text(p.read_text(), path=p)
    assert loaded is None
    assert any("faults.inject" in str(x) and "'hand'" in x.message and "arm, ft" in (x.hint or "")
               for x in problems), problems
    p = protocol(tmp_path, inject="inject: {ft: [{kind: freeze, delay_s: 0.1}]}")
    loaded, problems = check_text(p.read_text(), path=p)
    assert loaded is None and any("delay_s does not apply" in x.message and x.where.line for x in problems)
    p = protocol(tmp_path, inject="inject: {ft: [{kind: latency, delay_s: .nan}]}")
    assert check_text(p.read_text(), path=p)[0] is None


def test_a_fault_naming_a_method_the_device_lacks_is_refused_when_the_rig_is_built(tmp_path):
    p = protocol(tmp_path, inject="inject: {ft: [{kind: raise, methods: [reed]}]}")
    with pytest.raises(ProtocolError) as err:
        run_protocol(p, store=tmp_path / "s.sqlite")
    msg = str(err.value)
    assert "faults.inject.ft[0].methods" in msg and "'reed'" in msg and "did you mean 'read'" in msg
    p = protocol(tmp_path, inject="inject: {arm: [{kind: raise, methods: [safe_state]}]}")
    with pytest.raises(ProtocolError, match="never faulted"):
        run_protocol(p, store=tmp_path / "s2.sqlite")


from cli_run import cli


def test_the_cli_reports_a_bad_fault_as_one_located_line_and_exit_2(tmp_path, capsys):
    p = protocol(tmp_path, inject="inject: {ft: [{kind: noise_burst, at_s: 0.1}]}")
    code, out, err = cli(capsys, "validate", p)
    assert code == 2 and "Traceback" not in err + out
    line = [ln for ln in err.splitlines() if "needs amplitude" in ln]
    assert line and "p.yaml:" in line[0] and "faults.inject.ft[0]" in line[0]
    p = protocol(tmp_path, inject="inject: {ft: [{kind: freeze, methods: [tare]}, {kind: raise, methods: [nope]}]}")
    code, out, err = cli(capsys, "run", p, "--store", tmp_path / "s.sqlite")
    assert code == 2 and "Traceback" not in err + out
    assert "faults.inject.ft[1].methods" in err and "'nope' is not a method" in err


def test_a_stopped_and_resumed_run_replays_the_same_injected_faults(tmp_path):
    """p = 0.5 freezes over 6 trials: a run stopped after trial 2 and resumed hits the same trials, at the
    same times, with the same outcomes as an uninterrupted run of the same seed."""
    from softlab.engine.runner import resume_run, start_run
    from softlab.protocol.loader import load_protocol

    p = protocol(tmp_path, inject="inject: {ft: [{kind: freeze, at_s: 0.1, p: 0.5}]}", trials=6, seed=21)

    def summary(store, run_id):
        s = read_store(store)
        final = {t["index"]: t for t in s.trial_rows(run_id) if t["final"]}
        hits = sorted((e["index"], round(e["t"] - final[e["index"]]["t_start"], 9))
                      for e in s.events(run_id, kind="fault-injected") if e["attempt"] == final[e["index"]]["attempt"])
        return hits, [(i, t["status"], t["outcome"]) for i, t in sorted(final.items())]

    ref = start_run(load_protocol(p), store=tmp_path / "ref.sqlite")
    assert ref.wait(60) == "done"
    reference = summary(tmp_path / "ref.sqlite", ref.run_id)
    assert 0 < len(reference[0]) < 6  # some trials hit, some not

    box = {}

    def after(d):
        if d["type"] == "trial-stop" and d["index"] == 2 and d["final"] and "stopped" not in box:
            box["stopped"] = True
            box["h"].stop()

    store = tmp_path / "s.sqlite"
    h = start_run(load_protocol(p), store=store, observers=[after])
    box["h"] = h
    assert h.wait(60) == "stopped"
    h2 = resume_run(h.run_id, store=store)
    assert h2.wait(60) == "done"
    assert summary(store, h.run_id) == reference
