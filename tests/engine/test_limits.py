"""Limits in the core: no command beyond a limit ever reaches a device (property test), merging, faults."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fakes_engine
from softlab.errors import DeviceFault, ProtocolError
from softlab.hardware.clock import VirtualClock
from softlab.hardware.interfaces import Arm, ForceTorqueSensor
from softlab.hardware.limits import guard_device, merge_limits
from softlab.protocol.schema import Limits
from softlab.store.read import read_store

finite = st.floats(min_value=-50, max_value=50, allow_nan=False)


class RecordingArm:
    def __init__(self):
        self.commands = []
        self.position = np.zeros(3)

    def command_twist(self, twist):
        self.commands.append(np.array(twist, dtype=float))

    def pose(self):
        T = np.eye(4)
        T[:3, 3] = self.position
        return T

    def set_current(self, i):
        self.commands.append(np.atleast_1d(np.asarray(i, dtype=float)))

    def safe_state(self):
        pass

    def close(self):
        pass


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    twists=st.lists(st.tuples(*[finite] * 6), min_size=1, max_size=12),
    positions=st.lists(st.tuples(*[st.floats(-1, 1)] * 3), min_size=12, max_size=12),
    vmax=st.floats(0.01, 2), wmax=st.floats(0.01, 3), amax=st.floats(0.1, 20),
    dt=st.sampled_from([0.0, 1e-3, 0.01, 0.1]),
)
def test_no_command_beyond_a_limit_reaches_the_arm(twists, positions, vmax, wmax, amax, dt):
    """Velocity norms, acceleration (change of the linear part per clock step) and the workspace box."""
    lim = Limits(max_linear_velocity=vmax, max_angular_velocity=wmax, max_linear_acceleration=amax,
                 workspace_min=[-0.5, -0.5, -0.5], workspace_max=[0.5, 0.5, 0.5])
    clock = VirtualClock()
    arm = RecordingArm()
    hits = []
    g = guard_device(arm, "arm", lim, clock, lambda *a: hits.append(a))
    assert isinstance(g, Arm)
    prev = np.zeros(3)
    for tw, pos in zip(twists, positions):
        arm.position = np.array(pos)
        clock.advance(dt)
        g.command_twist(tw)
        sent = arm.commands[-1]
        v, w = sent[:3], sent[3:]
        assert np.linalg.norm(v) <= vmax * (1 + 1e-9)
        assert np.linalg.norm(w) <= wmax * (1 + 1e-9)
        inside = all(-0.5 < x < 0.5 for x in pos)
        if inside:  # at a face the workspace wins: stopping an axis is always allowed
            assert np.linalg.norm(v - prev) <= amax * dt * (1 + 1e-9) + 1e-12
        for i in range(3):  # never further out of the box
            if pos[i] <= -0.5:
                assert v[i] >= 0
            if pos[i] >= 0.5:
                assert v[i] <= 0
        # direction kept where nothing was zeroed
        req = np.asarray(tw[3:])
        if np.linalg.norm(req) > 0 and np.linalg.norm(w) > 0:
            assert np.allclose(w / np.linalg.norm(w), req / np.linalg.norm(req))
        prev = v
    if any(np.linalg.norm(t[:3]) > vmax for t in twists):
        assert hits


@settings(max_examples=50, deadline=None, derandomize=True)
@given(st.lists(finite, min_size=1, max_size=4), st.floats(0.01, 10))
def test_no_current_beyond_the_limit(current, imax):
    arm = RecordingArm()
    g = guard_device(arm, "coil", Limits(max_current=imax), VirtualClock())
    g.set_current(np.array(current))
    assert np.all(np.abs(arm.commands[-1]) <= imax)
    assert np.all(np.sign(arm.commands[-1]) == np.sign(current))


def test_non_finite_commands_are_refused():
    arm = RecordingArm()
    g = guard_device(arm, "arm", Limits(max_linear_velocity=1), VirtualClock())
    with pytest.raises(DeviceFault):
        g.command_twist([math.nan, 0, 0, 0, 0, 0])
    assert arm.commands == []


def test_merge_tighter_wins_and_boxes_intersect():
    a = Limits(max_linear_velocity=0.5, max_force=40, workspace_min=[-1, -1, 0], workspace_max=[1, 1, 1])
    b = Limits(max_linear_velocity=0.2, max_current=2, workspace_min=[-2, 0, -1], workspace_max=[0.5, 2, 0.8])
    m = merge_limits(a, b, None)
    assert (m.max_linear_velocity, m.max_force, m.max_current) == (0.2, 40, 2)
    assert m.workspace_min == [-1, 0, 0] and m.workspace_max == [0.5, 1, 0.8]
    with pytest.raises(ProtocolError):
        merge_limits(a, Limits(workspace_min=[2, 2, 2], workspace_max=[3, 3, 3]))


def test_force_beyond_max_force_is_a_limit_fault():
    class FT:
        def read(self):
            return np.array([30.0, 40.0, 0, 0, 0, 0]), 0.0

        def tare(self):
            pass

        def safe_state(self):
            pass

        def close(self):
            pass

    g = guard_device(FT(), "ft", Limits(max_force=49.0), VirtualClock())
    assert isinstance(g, ForceTorqueSensor)
    with pytest.raises(DeviceFault) as e:
        g.read()
    assert e.value.kind == "limit" and e.value.device == "ft"
    assert g._guard.counts["max_force"] == 1


def test_limit_hits_are_events_and_counted_in_a_run(start, tmp_path):
    # the fake method commands 0.8 m/s; the protocol's safety says 0.5 and the device says 0.3
    h = start(method_options="{speed: 0.8, ticks: 5}")
    assert h.wait(30) == "done"
    arm = fakes_engine.FakeArm.instances[-1]
    assert max(np.linalg.norm(c[:3]) for c in arm.commands) <= 0.5 + 1e-12
    ev = read_store(tmp_path / "store.sqlite").events(h.run_id, kind="limit")
    assert len(ev) == 8 * 5 == h.limit_hits
    assert ev[0]["data"]["limit"] == "max_linear_velocity" and ev[0]["data"]["device"] == "arm"
    assert h.rig.limit_counts == {"arm.max_linear_velocity": 40}


@settings(max_examples=120, deadline=None, derandomize=True)
@given(tw=st.tuples(*[finite] * 6), form=st.sampled_from(["list", "tuple", "f64", "f32", "int"]),
       vmax=st.floats(0.01, 2), wmax=st.floats(0.01, 3))
def test_any_form_of_twist_arrives_as_the_float64_command_numpy_would_give(tw, form, vmax, wmax):
    """The guard checks plain floats; whatever form the twist has, the device gets a float64 array equal to
    the norm clamping done here with numpy on ``np.asarray(twist, float)`` (the reference)."""
    given_tw = {
        "list": list(tw), "tuple": tuple(tw), "f64": np.array(tw), "f32": np.array(tw, np.float32),
        "int": [int(round(x)) for x in tw],
    }[form]  # a 2x3 array is refused, not flattened: test_guards_hostile.py
    ref = np.asarray(given_tw, dtype=float).copy()
    for lo, bound in ((0, vmax), (3, wmax)):
        n = np.linalg.norm(ref[lo:lo + 3])
        if n > bound:
            ref[lo:lo + 3] *= bound / n
    arm = RecordingArm()
    g = guard_device(arm, "arm", Limits(max_linear_velocity=vmax, max_angular_velocity=wmax), VirtualClock())
    g.command_twist(given_tw)
    sent = arm.commands[-1]
    assert sent.dtype == np.float64 and sent.shape == (6,)
    np.testing.assert_allclose(sent, ref, rtol=1e-12, atol=1e-300)


def test_a_twist_of_the_wrong_length_is_refused():
    arm = RecordingArm()
    g = guard_device(arm, "arm", Limits(max_linear_velocity=1), VirtualClock())
    with pytest.raises(ValueError):
        g.command_twist([0.1, 0, 0])
    with pytest.raises(DeviceFault):
        g.command_twist(np.array([0, 0, 0, 0, math.inf, 0]))
    assert arm.commands == []


@settings(max_examples=80, deadline=None, derandomize=True)
@given(w=st.tuples(*[finite] * 6), form=st.sampled_from(["list", "tuple", "f64", "f32"]),
       fmax=st.floats(1, 80), mmax=st.floats(0.1, 80))
def test_a_reading_beyond_max_force_or_torque_never_passes(w, form, fmax, mmax):
    """Whatever form the sensor returns, a force (torque) norm beyond the limit faults; below it the sensor's
    own reading object is returned untouched."""
    reading = {"list": list(w), "tuple": tuple(w), "f64": np.array(w), "f32": np.array(w, np.float32)}[form]

    class FT:
        def read(self):
            return reading, 1.5

        def tare(self):
            pass

        def safe_state(self):
            pass

        def close(self):
            pass

    g = guard_device(FT(), "ft", Limits(max_force=fmax, max_torque=mmax), VirtualClock())
    a = np.asarray(reading, dtype=float)
    beyond = np.linalg.norm(a[:3]) > fmax or np.linalg.norm(a[3:]) > mmax
    if beyond:
        with pytest.raises(DeviceFault):
            g.read()
    else:
        out, stamp = g.read()
        assert out is reading and stamp == 1.5


def test_new_limits_on_a_guard_are_read_again():
    """``guard.limits = ...`` (the guard caches its limits as floats) takes effect on the next command."""
    arm = RecordingArm()
    g = guard_device(arm, "arm", Limits(max_linear_velocity=1.0), VirtualClock())
    g.command_twist([0.8, 0, 0, 0, 0, 0])
    assert arm.commands[-1][0] == pytest.approx(0.8)
    g._guard.limits = Limits(max_linear_velocity=0.5)
    g.command_twist([0.8, 0, 0, 0, 0, 0])
    assert arm.commands[-1][0] == pytest.approx(0.5)
