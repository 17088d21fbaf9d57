"""Control loops: simulated (virtual time, world stepped per tick) and real-time (timing thread, watchdog).

No timed assertions: the real-time tests assert counts and behaviour (a step
that overruns its period every cycle trips the watchdog; a hanging step is
caught by the waiting thread; a device fault goes to the safe state).
"""

import threading
import time

import pytest

from softlab.api import TrialAborted
from softlab.errors import DeviceFault
from softlab.hardware.clock import VirtualClock, WallClock
from softlab.hardware.loops import RealtimeLoop, run_sim_loop


def test_sim_loop_steps_the_world_once_per_tick_for_exact_durations():
    steps = []
    clock = VirtualClock(step=steps.append)
    ticks = []
    stats = run_sim_loop(lambda tk: ticks.append(tk), 1000.0, clock, duration=1.0)
    assert stats.ticks == 1000 and stats.stopped_by == "duration"
    assert len(steps) == 1000 and all(dt == pytest.approx(1e-3) for dt in steps)
    assert clock.now() == pytest.approx(1.0)
    assert [t.index for t in ticks[:3]] == [0, 1, 2] and ticks[1].t == pytest.approx(1e-3)


def test_sim_loop_ends_when_step_returns_false_or_max_ticks():
    clock = VirtualClock()
    s = run_sim_loop(lambda tk: tk.index < 9, 100.0, clock)
    assert (s.ticks, s.stopped_by) == (10, "step")
    s = run_sim_loop(lambda tk: True, 100.0, clock, max_ticks=7)
    assert (s.ticks, s.stopped_by) == (7, "max_ticks")


def test_sim_loop_fault_goes_safe_then_raises_or_calls_on_fault():
    safe = []

    def step(tk):
        if tk.index == 3:
            raise DeviceFault("stale", device="ft")

    with pytest.raises(DeviceFault):
        run_sim_loop(step, 100.0, VirtualClock(), max_ticks=10, safe_state=lambda: safe.append(1))
    assert safe == [1]
    got = []
    s = run_sim_loop(step, 100.0, VirtualClock(), max_ticks=10, safe_state=lambda: safe.append(1),
                     on_fault=got.append)
    assert s.stopped_by == "fault" and s.ticks == 3 and len(got) == 1


def test_sim_loop_honours_checkpoint():
    def cp():
        raise TrialAborted("x")

    with pytest.raises(TrialAborted):
        run_sim_loop(lambda tk: True, 100.0, VirtualClock(), max_ticks=5, checkpoint=cp)


def test_realtime_loop_runs_the_ticks_and_measures_lateness():
    safe = []
    loop = RealtimeLoop(WallClock(), safe_state=lambda: safe.append(1), miss_limit=1000)
    stats = loop.run(lambda tk: True, 200.0, max_ticks=20)
    assert stats.ticks == 20 and stats.stopped_by == "max_ticks"
    assert stats.lateness_p50 >= 0 and stats.max_lateness >= stats.lateness_p99 >= stats.lateness_p50
    assert safe == []


def test_watchdog_trips_on_consecutive_misses_and_goes_safe():
    safe = []
    loop = RealtimeLoop(WallClock(), safe_state=lambda: safe.append(1), miss_limit=3)

    def slow(tk):  # every cycle takes 1.5 periods (50 Hz: 20 ms)
        time.sleep(0.03)

    with pytest.raises(DeviceFault) as e:
        loop.run(slow, 50.0, max_ticks=50)
    assert e.value.kind == "watchdog"
    assert safe  # safe state before the fault reached the caller
    got = []
    stats = RealtimeLoop(WallClock(), safe_state=lambda: safe.append(1), miss_limit=3).run(
        slow, 50.0, max_ticks=50, on_fault=got.append)
    assert stats.watchdog_tripped and stats.stopped_by == "watchdog"
    # three misses in a row trip it (a load spike may let the waiting thread trip it a cycle earlier)
    assert 1 <= stats.ticks <= 3 and stats.missed_deadlines == stats.ticks and len(got) == 1


def test_watchdog_catches_a_step_that_hangs():
    safe = []
    release = threading.Event()

    def hang(tk):
        if tk.index == 2:
            release.wait(5)

    loop = RealtimeLoop(WallClock(), safe_state=lambda: (safe.append(1), release.set()), miss_limit=3)
    with pytest.raises(DeviceFault) as e:
        loop.run(hang, 100.0, max_ticks=100)
    assert e.value.kind == "watchdog" and safe


def test_realtime_device_fault_goes_safe():
    safe = []

    def step(tk):
        if tk.index == 4:
            raise DeviceFault("connection lost", device="arm")

    with pytest.raises(DeviceFault) as e:
        RealtimeLoop(WallClock(), safe_state=lambda: safe.append(1), miss_limit=1000).run(step, 200.0, max_ticks=50)
    assert e.value.device == "arm" and safe == [1]


def test_realtime_loop_stops_on_abort():
    flag = {"stop": None}
    n = []

    def step(tk):
        n.append(tk.index)
        if tk.index == 3:
            flag["stop"] = TrialAborted("operator")

    with pytest.raises(TrialAborted):
        RealtimeLoop(WallClock(), should_stop=lambda: flag["stop"], miss_limit=1000).run(step, 200.0, max_ticks=100)
    assert n == [0, 1, 2, 3]


def test_real_backend_engine_run_uses_the_wall_clock_loop(pm, write_protocol, tmp_path):
    """The same fake protocol on --backend real: a timing-thread loop, its statistics as an event."""
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol
    from softlab.store.read import read_store

    loaded = load_protocol(write_protocol(method_options="{ticks: 3, rate_hz: 20}", participants=1, reps=1),
                           pm=pm, backend="real")
    h = start_run(loaded, store=tmp_path / "s.sqlite", pm=pm)
    assert h.wait(30) == "done"
    assert h.clock.virtual is False and h.world is None
    loops = read_store(tmp_path / "s.sqlite").events(h.run_id, kind="loop")
    assert len(loops) == 2 and all(e["data"]["ticks"] == 3 for e in loops)


def test_watchdog_in_a_real_run_is_a_fault_with_the_loop_recorded(pm, write_protocol, tmp_path):
    """A step slower than its period on the wall clock: the watchdog trips after 5 misses, the rig goes
    safe, the trial fails under the fault policy, and the loop's timing is recorded."""
    import fakes_engine
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol
    from softlab.store.read import read_store

    loaded = load_protocol(write_protocol(method_options="{ticks: 40, rate_hz: 50, step_sleep_s: 0.03}",
                                          participants=1, reps=1, policy="skip"), pm=pm, backend="real")
    h = start_run(loaded, store=tmp_path / "s.sqlite", pm=pm)
    assert h.wait(60) == "done"
    with read_store(tmp_path / "s.sqlite") as r:
        rows = r.trial_rows(h.run_id)
        faults = r.events(h.run_id, kind="fault")
        loops = r.events(h.run_id, kind="loop")
    assert [x["status"] for x in rows] == ["failed", "failed"]
    assert {f["data"]["fault_kind"] for f in faults} == {"watchdog"}
    assert all(e["data"]["stopped_by"] == "watchdog" and e["data"]["missed"] >= 1 for e in loops)
    assert len(loops) == 2 and fakes_engine.FakeArm.instances[-1].safe_calls >= 4
