"""softlab.hardware.faults on its own: what each injected fault does to a device, and what it leaves alone.

Chapter-agnostic: small fake devices, a virtual clock. The ch. 4 tests run the same faults through the
engine (tests/ch4/test_fault_injection*.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from softlab.api import Tick
from softlab.errors import DeviceFault
from softlab.hardware import interfaces
from softlab.hardware.clock import VirtualClock
from softlab.hardware.faults import fault_device
from softlab.hardware.limits import guard_device
from softlab.hardware.loops import run_sim_loop
from softlab.protocol.schema import InjectedFault, Limits


class Sensor:
    """A force/torque sensor whose reading follows the clock, with a declared extra command."""

    COMMANDS = {"send": None}

    def __init__(self, clock):
        self.clock = clock
        self.reads = 0
        self.safe = 0
        self.sent = []

    def read(self):
        self.reads += 1
        t = self.clock.now()
        return np.array([t, 0.0, 0.0, 0.0, 0.0, 0.0]), t

    def tare(self):
        pass

    def send(self, cmd):
        self.sent.append(cmd)

    def safe_state(self):
        self.safe += 1

    def close(self):
        pass


def faulty(*faults, clock=None):
    clock = clock or VirtualClock(dt=1e-3)
    dev = Sensor(clock)
    proxy = fault_device(dev, "ft", [InjectedFault(**f) for f in faults], clock)
    proxy._injector.begin_trial(0, 1, 0)
    return proxy, dev, clock


def test_the_wrapper_is_the_same_device_to_the_guard():
    """Protocols match, declared commands stay declared (refused after the latch), data attributes read through."""
    proxy, dev, clock = faulty({"kind": "freeze"})
    assert isinstance(proxy, interfaces.ForceTorqueSensor)
    guarded = guard_device(proxy, "ft", Limits(), clock)
    guarded.send(2)
    assert dev.sent == [2] and proxy.reads == 0
    guarded._guard.latch()
    from softlab.api import EmergencyStop

    with pytest.raises(EmergencyStop):
        guarded.send(0)


def test_freeze_returns_the_first_frozen_reading_as_a_copy_until_for_s_ends():
    proxy, dev, clock = faulty({"kind": "freeze", "at_s": 0.01, "for_s": 0.02})
    clock.sleep(0.012)
    w1, t1 = proxy.read()
    w1[0] = 99.0  # the caller's copy
    clock.sleep(0.005)
    w2, t2 = proxy.read()
    assert t2 == t1 and w2[0] == pytest.approx(t1)
    clock.sleep(0.02)  # past the end of the freeze
    w3, t3 = proxy.read()
    assert t3 > t1 and w3[0] == pytest.approx(t3)


def test_latency_and_jitter_spend_virtual_time_and_never_the_wall_clock():
    proxy, dev, clock = faulty({"kind": "latency", "delay_s": 0.004, "jitter_s": 0.002})
    t0 = clock.now()
    proxy.read()
    spent = clock.now() - t0
    assert 0.004 - 1e-9 <= spent <= 0.006 + 1e-9
    proxy, dev, clock = faulty({"kind": "jitter", "jitter_s": 0.003})
    spent = []
    for _ in range(20):
        t0 = clock.now()
        proxy.read()
        spent.append(clock.now() - t0)
    assert max(spent) <= 0.003 + 1e-9 and len(set(np.round(spent, 9))) > 1


def test_raise_at_a_call_and_arbitrary_exceptions_and_safe_state_is_never_faulted():
    proxy, dev, clock = faulty({"kind": "raise", "at_call": 3, "methods": ["read"]})
    proxy.read()
    proxy.read()
    with pytest.raises(DeviceFault) as err:
        proxy.read()
    assert err.value.kind == "injected" and err.value.device == "ft"
    assert dev.reads == 2  # the faulted call never reached the device
    proxy.safe_state()
    assert dev.safe == 1
    proxy, dev, clock = faulty({"kind": "raise", "error": "OSError", "message": "cable"})
    with pytest.raises(OSError, match="cable"):
        proxy.tare()
    proxy.safe_state()
    assert dev.safe == 1 and proxy._injector.safe_states == [clock.now()]


def test_trials_selects_and_between_trials_nothing_is_armed():
    clock = VirtualClock(dt=1e-3)
    dev = Sensor(clock)
    proxy = fault_device(dev, "ft", [InjectedFault(kind="raise", trials=[1])], clock)
    proxy.read()  # not armed before any trial
    proxy._injector.begin_trial(0, 5)
    proxy.read()
    proxy._injector.begin_trial(1, 6)
    with pytest.raises(DeviceFault):
        proxy.read()
    proxy._injector.end_trial()
    proxy.read()
    assert [r["trial"] for r in proxy._injector.injected] == [1]


def test_noise_burst_adds_seeded_noise_to_the_value_not_the_stamp():
    proxy, dev, clock = faulty({"kind": "noise_burst", "amplitude": 0.5})
    w, t = proxy.read()
    assert t == clock.now() and np.any(w != 0)
    proxy2, _, _ = faulty({"kind": "noise_burst", "amplitude": 0.5})
    np.testing.assert_array_equal(proxy2.read()[0], w)  # same trial seed: same noise


def test_the_sim_loop_counts_virtual_overruns_and_its_watchdog_goes_safe():
    """A step that waits on the virtual clock longer than a period misses its deadline; miss_limit in a row
    is DeviceFault(watchdog) after safe_state (the simulated loop knew no deadlines before)."""
    clock = VirtualClock(dt=1e-3)
    safe = []
    seen = []

    def step(tick: Tick):
        seen.append(tick.t)
        if tick.index >= 10:
            clock.sleep(0.0015)  # 1.5 periods
        return True

    with pytest.raises(DeviceFault) as err:
        run_sim_loop(step, 1000.0, clock, max_ticks=100, safe_state=lambda: safe.append(clock.now()), miss_limit=3)
    assert err.value.kind == "watchdog" and len(safe) == 1 and len(seen) == 13
    # a step that waits less than a period keeps the tick grid: each tick starts a period after the last
    clock = VirtualClock(dt=1e-3)
    ticks = []

    def short(tick: Tick):
        ticks.append(tick.t)
        clock.sleep(0.0004)

    stats = run_sim_loop(short, 1000.0, clock, max_ticks=5)
    assert stats.missed_deadlines == 0
    np.testing.assert_allclose(np.diff(ticks), 1e-3, rtol=1e-9)
