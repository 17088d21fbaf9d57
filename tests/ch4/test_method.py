"""The cooperative_transport method on the simulated rig (FakeTrialContext), its faults, metrics and tables."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from softlab.api import ParticipantState, TrialSpec
from softlab.errors import DeviceFault
from softlab.testing import FakeTrialContext
from softlab_plugins.arms.velocity_arm import VelocityArm
from softlab_plugins.methods.cooperative_grasp.devices import sim_devices
from softlab_plugins.methods.cooperative_grasp.method import CooperativeTransport
from softlab_plugins.methods.cooperative_grasp.metrics import transport_metrics
from softlab_plugins.methods.cooperative_grasp.tables import (
    characterization_table,
    pick_and_place_tables,
    sparc_ratios,
)
from softlab_plugins.methods.cooperative_grasp.world import CooperativeTransportWorld, WorldOptions

SHORT = {"short": {"displacement": [0.12, 0.0, 0.0]}, "lift": {"displacement": [0.0, 0.1, 0.0]}}


def make(controller="ep", task="short", ft_options=None, arm=None, **method_opts):
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    method = CooperativeTransport(CooperativeTransport.Options(tasks=SHORT, task=task, controller={},
                                                               **method_opts))
    devices = sim_devices(world, ft_options)
    if arm:
        devices["arm"] = arm(world)
    trial = TrialSpec(index=0, phase="test", participant="P01", levels={"controller": controller}, codes={}, seed=5)
    part = ParticipantState(id="P01", kind="virtual", seed=5, model={"skill": "skilled"})
    ctx = FakeTrialContext(trial=trial, devices=devices, world=world, participant=part)
    world.reset(trial, part)  # as the engine does before each trial
    return method, ctx, world


def test_a_short_transport_is_placed_and_measured():
    method, ctx, world = make("ep")
    res = method.run_trial(ctx)
    assert res.success is True and res.outcome == "placed"
    assert ctx.states == ["approach", "contact", "transport", "place"]
    m = res.metrics
    assert m["diff_x"] == pytest.approx(0.12, abs=0.02)  # the plate followed the box 12 cm
    assert m["diff_y"] < 0.02 and m["diff_z"] < 0.02
    assert m["placement_error"] < 0.02
    assert 2.0 < m["completion_time"] < 30.0
    assert m["faults"] == 0.0
    for k in ("mean_force", "mean_torque", "mean_speed", "mean_angular_speed", "sparc_x", "detach_y_deg"):
        assert math.isfinite(m[k]), k
    assert m["sparc_x"] < 0  # SPARC is negative
    # decimated streams were recorded for the store, at 100 Hz
    t = np.concatenate([np.asarray(tt) for tt, _ in ctx.recorded["plate"]])
    assert np.median(np.diff(t)) == pytest.approx(0.01, rel=1e-6)
    assert set(ctx.recorded) == {"wrench", "twist", "plate", "status", "box"}


def test_sp_and_ep_run_the_same_operator():
    """The world's operator parameters are the same for an SP and an EP trial of the same participant."""
    _, ctx_sp, w_sp = make("sp")
    m_sp = CooperativeTransport(CooperativeTransport.Options(tasks=SHORT, task="short"))
    m_sp.run_trial(ctx_sp)
    _, ctx_ep, w_ep = make("ep")
    m_ep = CooperativeTransport(CooperativeTransport.Options(tasks=SHORT, task="short"))
    m_ep.run_trial(ctx_ep)
    assert w_sp.params == w_ep.params


def test_stale_ft_data_gives_a_zero_twist_and_marks_the_trial():
    """The F/T freezes at 1 s: after the controller's stale_cycles the same cycle commands zero; the trial is marked."""
    commanded = []

    def arm(world):
        inner = VelocityArm.build(VelocityArm.Options(), "sim", world, "arm")

        class A:
            def command_twist(self, tw):
                commanded.append(np.asarray(tw, float).copy())
                inner.command_twist(tw)

            def pose(self):
                return inner.pose()

            def safe_state(self):
                inner.safe_state()

            def close(self):
                pass

        return A()

    method, ctx, world = make("ep", ft_options={"stall_at_s": 1.0}, arm=arm)
    res = method.run_trial(ctx)
    assert res.success is False and res.outcome == "fault: stale"
    assert res.metrics["faults"] == 1.0
    assert res.metrics["fault_latency_cycles"] <= 1.0
    ev = [e for e in ctx.events if e["kind"] == "fault"]
    assert len(ev) == 1 and ev[0]["data"]["fault_kind"] == "stale"
    stale_cycles = method.options.controller.stale_cycles
    # the freeze starts at tick 1000; the fault is seen stale_cycles later, and that tick commands zero
    assert ev[0]["data"]["cycle"] == pytest.approx(1000 + stale_cycles, abs=1)
    assert np.all(commanded[-1] == 0.0)
    assert any(np.any(c != 0.0) for c in commanded[:-2])


def test_a_limit_hit_on_the_arm_is_a_fault_with_zero_twist():
    """A core limit guard raising DeviceFault(kind='limit') on a command: zero twist next, trial marked."""
    sent = []

    def arm(world):
        inner = VelocityArm.build(VelocityArm.Options(), "sim", world, "arm")

        class Limited:
            def command_twist(self, tw):
                tw = np.asarray(tw, float)
                if np.linalg.norm(tw[:3]) > 0.004 and world.t > 0.5:
                    raise DeviceFault("linear velocity beyond 0.004 m/s", device="arm", kind="limit")
                sent.append(tw.copy())
                inner.command_twist(tw)

            def pose(self):
                return inner.pose()

            def safe_state(self):
                inner.safe_state()

            def close(self):
                pass

        return Limited()

    method, ctx, world = make("sp", arm=arm)
    res = method.run_trial(ctx)
    assert res.outcome == "fault: limit" and res.success is False
    assert np.all(sent[-1] == 0.0)
    assert res.metrics["fault_latency_cycles"] == 0.0


def test_unknown_controller_level_is_refused():
    """A configuration error (validate_protocol refuses the level first), not a device fault."""
    from softlab.errors import SoftlabError

    method, ctx, world = make("pd")
    with pytest.raises(SoftlabError, match="sp or ep"):
        method.run_trial(ctx)


def test_unknown_task_is_refused_by_the_options():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="not among tasks"):
        CooperativeTransport.Options(tasks=SHORT, task="nowhere")


def test_metrics_on_synthetic_streams():
    """diff/std/speed from a known plate motion: x = 0.5 t over 0..1 s at 100 Hz; |v| = 0.5 m/s."""
    t = np.arange(0, 1.0001, 0.01)
    plate = {"t": t, "x": 0.5 * t, "y": np.zeros_like(t), "z": 0.01 * np.sin(2 * np.pi * t),
             "rx": np.zeros_like(t), "ry": np.zeros_like(t), "rz": 0.2 * t}
    status = {"t": t, "moving": np.ones_like(t)}
    m = transport_metrics({"plate": plate, "status": status})
    assert m["diff_x"] == pytest.approx(0.5)
    assert m["std_x"] == pytest.approx(np.std(0.5 * t))
    assert m["diff_z"] == pytest.approx(0.0, abs=1e-12)
    assert m["mean_angular_speed"] == pytest.approx(0.2)
    assert m["mean_speed"] == pytest.approx(np.mean(np.hypot(0.5, np.diff(plate["z"]) / 0.01)))
    assert m["completion_time"] == pytest.approx(1.0)


def _trials(rows):
    df = pd.DataFrame(rows)
    df["final"] = True
    df["status"] = "done"
    return df


def test_characterization_table_diff_and_maxstd_as_defined():
    """diff = mean over trials of |final - initial|; maxstd = the largest per-trial std; '-' on the main axis."""
    rows = []
    for k, (dy, sy) in enumerate([(0.01, 0.002), (0.03, 0.004), (0.02, 0.001)]):
        rows.append({"index": k, "participant": "P01", "phase": "c", "level.task": "x", "level.controller": "sp",
                     "m.completion_time": 10 + k, "m.diff_x": 0.5, "m.diff_y": dy, "m.diff_z": 0.0,
                     "m.std_x": 0.15, "m.std_y": sy, "m.std_z": 0.0})
    out = characterization_table(_trials(rows))
    assert len(out) == 1
    r = out[0]
    assert r["diff"] == pytest.approx([0.5, 0.02, 0.0])
    assert r["maxstd"][0] is None and r["maxstd"][1] == pytest.approx(0.004)
    assert r["t"]["mean"] == pytest.approx(11.0) and r["t"]["std"] == pytest.approx(1.0)


def test_pick_and_place_comparisons():
    """Paired counts and differences of §4.4.2.1 on a constructed run of 4 participants."""
    rows = []
    i = 0
    # P1, P3 start with EP; EP is faster by 5 s for all but P4
    for p, first, gain in (("P1", "ep", 5.0), ("P2", "sp", 5.0), ("P3", "ep", 5.0), ("P4", "sp", -2.0)):
        order = [first, "sp" if first == "ep" else "ep"] * 2 + [first, "sp" if first == "ep" else "ep"]
        for j, c in enumerate(order):
            phase = "training" if j < 4 else "test"
            t = 40.0 - j - (gain if c == "ep" else 0.0)
            rows.append({"index": i, "participant": p, "phase": phase, "level.controller": c,
                         "m.completion_time": t, "m.sparc_x": -2.0 if c == "ep" else -4.0})
            i += 1
    out = pick_and_place_tables(_trials(rows))
    c = out["comparisons"]
    assert c["first_two_trials"]["faster_with_ep"] == 3
    assert c["test_phase"]["faster_with_ep"] == 3
    assert c["began_with_ep"]["participants"] == 2
    # began with EP: trial 1 (EP) = 40 - 0 - 5 = 35, trial 2 (SP) = 39: SP - EP = 4
    assert c["began_with_ep"]["mean_sp_minus_ep_s"] == pytest.approx(4.0)
    assert set(out["table_4_2"]) <= {"P1", "P2", "P3", "P4"} and len(out["table_4_2"]) == 3
    assert out["sparc"]["all"]["x"]["ep_over_sp"] == pytest.approx(0.5)
    assert out["sparc"]["all"]["x"]["smoother"] == "ep"


def test_sparc_ratio_reading():
    """SPARC < 0, closer to zero is smoother: EP -1.8 vs SP -1.5 gives EP/SP = 1.2 > 1, i.e. SP smoother."""
    df = pd.DataFrame({"c": ["sp", "ep"], "m.sparc_x": [-1.5, -1.8]})
    r = sparc_ratios(df, "c")["x"]
    assert r["ep_over_sp"] == pytest.approx(1.2)
    assert r["smoother"] == "sp"


def test_a_trial_does_not_depend_on_the_trials_before_it():
    """Resume: trial B run after trial A on the same rig equals trial B run alone (same seed, same history)."""
    def rig():
        world = CooperativeTransportWorld(WorldOptions(), seed=0)
        return world, sim_devices(world)

    def run(trial, devices, world):
        world.reset(trial, part)  # as the engine does before each trial
        return method.run_trial(FakeTrialContext(trial=trial, devices=devices, world=world, participant=part))

    part = ParticipantState(id="P01", kind="virtual", seed=5, model={"skill": "skilled"})
    a = TrialSpec(index=0, phase="test", participant="P01", levels={"controller": "sp"}, codes={}, seed=11)
    b = TrialSpec(index=1, phase="test", participant="P01", levels={"controller": "ep"}, codes={}, seed=12)
    method = CooperativeTransport(CooperativeTransport.Options(tasks=SHORT, task="short"))
    world, devices = rig()
    run(a, devices, world)
    after_a = run(b, devices, world)
    world2, devices2 = rig()
    alone = run(b, devices2, world2)
    assert after_a.metrics == alone.metrics
