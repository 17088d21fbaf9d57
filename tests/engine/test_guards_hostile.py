"""The limit guards against hostile and unlucky input: NaN readings and commands, shapes, undeclared methods.

Each case here got past the guards once: a NaN pose skipped the workspace
check, a NaN force passed ``max_force``, a NaN current reached the coil when
no limit was set, a method not named ``set_*``/``command_*``/``move*`` still
worked after the emergency stop, and a 2x3 array was flattened into a twist.
"""

import math

import numpy as np
import pytest

import fakes_engine
from softlab.api import EmergencyStop
from softlab.errors import DeviceFault, PluginError
from softlab.hardware.clock import VirtualClock
from softlab.hardware.limits import guard_device
from softlab.protocol.schema import Limits
from softlab.store.read import read_store

NAN, INF = math.nan, math.inf


class Arm:
    """An arm with a coil, a valve, a hand input and two extra methods: one declared, one not."""

    COMMANDS = {"jog": None, "set_gap": "nonnegative"}
    QUERIES = ("temperature",)

    def __init__(self):
        self.sent = []
        self.position = np.zeros(3)
        self.safe = 0

    def command_twist(self, twist):
        self.sent.append(("twist", np.array(twist, dtype=float)))

    def pose(self):
        T = np.eye(4)
        T[:3, 3] = self.position
        return T

    def set_current(self, i):
        self.sent.append(("current", i))

    def set_pressure(self, p):
        self.sent.append(("pressure", p))

    def set_closure(self, c):
        self.sent.append(("closure", c))

    def closure(self):
        return self.closure_reading

    closure_reading = 0.5

    def jog(self, dx):
        self.sent.append(("jog", dx))

    def set_gap(self, g):
        self.sent.append(("gap", g))

    def temperature(self):
        return 31.0

    def tare(self):
        self.sent.append(("tare",))

    def spin(self, w):  # undeclared: the guard must refuse it
        self.sent.append(("spin", w))

    def _raw_write(self, b):
        self.sent.append(("raw", b))

    def safe_state(self):
        self.safe += 1

    def close(self):
        pass


class FT:
    def __init__(self, wrench, stamp=0.0):
        self.wrench, self.stamp = wrench, stamp

    def read(self):
        return np.asarray(self.wrench, dtype=float), self.stamp

    def tare(self):
        pass

    def safe_state(self):
        pass

    def close(self):
        pass


def test_a_nan_pose_is_a_fault_not_a_skipped_workspace_check():
    arm = Arm()
    g = guard_device(arm, "arm", Limits(workspace_min=[-1, -1, -1], workspace_max=[1, 1, 1]), VirtualClock())
    arm.position = np.array([NAN, 0.0, 0.0])
    with pytest.raises(DeviceFault) as exc:
        g.command_twist([1, 0, 0, 0, 0, 0])
    assert exc.value.kind == "reading" and exc.value.device == "arm"
    assert arm.sent == []


@pytest.mark.parametrize("limits", [Limits(), Limits(max_force=50.0), Limits(max_torque=5.0)])
@pytest.mark.parametrize("wrench", [[NAN, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, INF], [0, 0, -INF, 0, 0, 0]])
def test_a_non_finite_force_torque_reading_is_a_fault_with_or_without_a_limit(limits, wrench):
    g = guard_device(FT(wrench), "ft", limits, VirtualClock())
    with pytest.raises(DeviceFault) as exc:
        g.read()
    assert exc.value.kind == "reading"


def test_a_non_finite_timestamp_is_a_fault():
    with pytest.raises(DeviceFault):
        guard_device(FT([0] * 6, stamp=NAN), "ft", Limits(), VirtualClock()).read()


def test_a_finite_reading_passes_unchanged():
    w, t = guard_device(FT([1, 2, 3, 0.1, 0.2, 0.3], 4.0), "ft", Limits(), VirtualClock()).read()
    assert w.tolist() == [1, 2, 3, 0.1, 0.2, 0.3] and t == 4.0


@pytest.mark.parametrize("method", ["set_current", "set_pressure"])
@pytest.mark.parametrize("value", [NAN, INF, [1.0, NAN], np.array([0.0, -INF])])
def test_a_non_finite_current_or_pressure_never_reaches_the_device_even_without_a_limit(method, value):
    arm = Arm()
    g = guard_device(arm, "coil", Limits(), VirtualClock())
    with pytest.raises(DeviceFault):
        getattr(g, method)(value)
    assert arm.sent == []


@pytest.mark.parametrize("shape", [(2, 3), (6, 1), (1, 6), (3, 2)])
def test_a_twist_of_the_wrong_shape_is_refused_not_flattened(shape):
    arm = Arm()
    g = guard_device(arm, "arm", Limits(max_linear_velocity=1.0), VirtualClock())
    with pytest.raises(ValueError, match="shape"):
        g.command_twist(np.zeros(shape))
    with pytest.raises(ValueError):
        g.command_twist(np.zeros(shape).tolist())
    assert arm.sent == []


def test_after_the_latch_every_command_is_refused_whatever_its_name():
    arm = Arm()
    g = guard_device(arm, "arm", Limits(), VirtualClock())
    g.jog(0.1)
    g.set_closure(0.2)
    g._guard.latch()
    for call in (lambda: g.jog(0.1), lambda: g.set_closure(0.3), lambda: g.set_gap(0.01), lambda: g.tare(),
                 lambda: g.command_twist([0] * 6), lambda: g.set_current(0.0), lambda: g.set_pressure(0.0)):
        with pytest.raises(EmergencyStop):
            call()
    assert arm.sent == [("jog", 0.1), ("closure", 0.2)]
    # queries and the way to the safe state still work
    assert g.temperature() == 31.0 and g.closure() == 0.5
    g.safe_state()
    assert arm.safe == 1


def test_an_undeclared_method_is_refused_latched_or_not():
    arm = Arm()
    g = guard_device(arm, "arm", Limits(), VirtualClock())
    with pytest.raises(DeviceFault, match="COMMANDS") as exc:
        g.spin(3.0)
    assert exc.value.kind == "undeclared"
    assert arm.sent == []


def test_private_methods_and_attribute_writes_do_not_pass_the_guard():
    arm = Arm()
    g = guard_device(arm, "arm", Limits(), VirtualClock())
    with pytest.raises(AttributeError):
        g._raw_write(b"\x00")
    with pytest.raises(AttributeError):
        g.position = np.ones(3)
    assert arm.sent == [] and arm.position.tolist() == [0, 0, 0]
    # plain data still reads through
    assert g.closure_reading == 0.5


def test_a_method_added_after_the_proxy_was_made_is_refused():
    arm = Arm()
    g = guard_device(arm, "arm", Limits(), VirtualClock())
    arm.late = lambda: arm.sent.append("late")
    with pytest.raises(DeviceFault):
        g.late()
    assert arm.sent == []


@pytest.mark.parametrize("value, applied", [(1.5, 1.0), (-0.2, 0.0), (0.4, 0.4)])
def test_a_hand_input_is_kept_in_the_unit_interval(value, applied):
    arm = Arm()
    hits = []
    g = guard_device(arm, "hand", Limits(), VirtualClock(), lambda *a: hits.append(a))
    g.set_closure(value)
    assert arm.sent == [("closure", applied)]
    assert bool(hits) == (value != applied)


def test_a_nonnegative_command_is_clipped_at_zero_and_nan_refused():
    arm = Arm()
    g = guard_device(arm, "gripper", Limits(), VirtualClock())
    g.set_gap(-0.01)
    with pytest.raises(DeviceFault):
        g.set_gap(NAN)
    with pytest.raises(DeviceFault):
        g.jog([0.0, INF])
    assert arm.sent == [("gap", 0.0)]


def test_a_nan_closure_command_or_reading_is_a_fault():
    arm = Arm()
    g = guard_device(arm, "hand", Limits(), VirtualClock())
    with pytest.raises(DeviceFault):
        g.set_closure(NAN)
    arm.closure_reading = NAN
    with pytest.raises(DeviceFault) as exc:
        g.closure()
    assert exc.value.kind == "reading" and arm.sent == []


@pytest.mark.parametrize("decl, match", [({"COMMANDS": {"jog": "velocity"}}, "unknown limit kind"),
                                          ({"COMMANDS": {"jog": None}, "QUERIES": ("jog",)}, "both")])
def test_a_declaration_the_guard_cannot_honour_is_a_plugin_error(decl, match):
    Bad = type("Bad", (Arm,), decl)
    with pytest.raises(PluginError, match=match):
        guard_device(Bad(), "arm", Limits(), VirtualClock())


def test_a_nan_reading_in_a_run_is_a_fault_event_and_the_run_goes_on(start, tmp_path, monkeypatch):
    calls = {"n": 0}
    real_read = fakes_engine.FakeFTDevice.read

    def read(self):
        calls["n"] += 1
        w, t = real_read(self)
        if calls["n"] == 30:  # in the second trial (20 ticks a trial)
            w = w.copy()
            w[2] = NAN
        return w, t

    monkeypatch.setattr(fakes_engine.FakeFTDevice, "read", read)
    h = start(policy="skip")
    assert h.wait(30) == "done"
    with read_store(tmp_path / "store.sqlite") as r:
        faults = r.events(h.run_id, kind="fault")
        rows = r.trial_rows(h.run_id)
    assert len(faults) == 1 and faults[0]["data"]["device"] == "ft"
    assert "non-finite" in faults[0]["message"]
    assert [x["status"] for x in rows if x["final"]].count("failed") == 1
