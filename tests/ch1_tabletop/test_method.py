"""The tabletop_grasp method's stages and labels on a scripted scene (no MuJoCo): each failure mode of §1.4.1.

The scene is a few lines of kinematics: a wrist that moves at the commanded
speed, a box on the table pressing back on the hand (2 kN/m) once the hand's
underside reaches its top, and a hand that, closed near the box, carries it.
Each test scripts one way the grasp ends and checks the label the method's
judge gives it; planner and aligner are scripted too (the real ones are
tested in test_method_sim.py and the planner's own tests).
"""

from __future__ import annotations

import numpy as np
import pytest

from softlab.api import TrialResult
from softlab_plugins.grasp_planning.camera import Grasp2D, Intrinsics, PlannedGrasp
from softlab_plugins.methods.tabletop_grasp.judge import Evidence, Tolerances, judge
from softlab_plugins.methods.tabletop_grasp.method import GraspOptions, _Trial, library_closure, simulated_closure

# the wrist stays level (identity rotation): the closure's centre and the open hand's lowest point, wrist frame
O_H = np.asarray(library_closure("pisa_iit_softhand", "heavy_wrap", "right").o_h)
UNDER = float(np.min(simulated_closure("pisa_iit_softhand", "heavy_wrap", "right").trajectories[0][:, 2]))

K = 2000.0  # N/m, the box's stiffness against the hand


class Scene:
    """Wrist, hand and one box (half sizes ``half``, resting on the table at ``obj``)."""

    def __init__(self, *, obj=(0.5, 0.0), half=(0.04, 0.03, 0.04), mass=0.2, grip=True, slips_at=None,
                 falls_off=False, pushes=0.0):
        self.t = 0.0
        self.wrist = np.array([0.3, 0.0, 0.5])
        self.target = self.wrist.copy()
        self.speed = 0.1
        self.closure = 0.0
        self.obj = np.array([obj[0], obj[1], half[2]])
        self.half = np.asarray(half)
        self.mass = mass
        self.grip, self.slips_at, self.falls_off, self.pushes = grip, slips_at, falls_off, pushes
        self.held_offset = None
        self.on_table = True
        self.object_name = "cuboid_box"

    # physics
    def step(self, dt):
        self.t += dt
        d = self.target - self.wrist
        n = np.linalg.norm(d)
        if n > 0:
            self.wrist = self.wrist + d * min(1.0, self.speed * dt / n)
        if self.held_offset is not None:
            self.obj = self.wrist + self.held_offset
            if self.slips_at is not None and self.obj[2] - self.half[2] > self.slips_at:
                self.held_offset, self.grip = None, False  # too heavy: it slides out, for good
                self.obj = self.obj.copy()
        elif self.obj[2] > self.half[2]:
            self.obj[2] = max(self.half[2], self.obj[2] - 9.81 * dt * 0.5)  # falls back
        if self.press() > 0 and self.pushes:
            self.obj[0] += self.pushes * dt
        if self.press() > 0 and self.falls_off:
            self.on_table = False
            self.obj[2] = -0.5
        if self.closure > 0.7 and self.grip and self.held_offset is None and self.near() and self.obj[2] < 0.2:
            self.held_offset = self.obj - self.wrist

    def palm(self):
        return self.wrist + O_H

    def near(self):
        return np.hypot(*(self.palm()[:2] - self.obj[:2])) < 0.03 and \
            self.wrist[2] + UNDER - (self.obj[2] + self.half[2]) < 0.02

    def press(self):
        top = self.obj[2] + self.half[2]
        under = self.wrist[2] + UNDER
        inside = np.all(np.abs(self.palm()[:2] - self.obj[:2]) < self.half[:2])
        return K * max(0.0, top - under) if inside and self.held_offset is None else 0.0

    # the judge's queries
    def object_pose(self):
        return self.obj.copy(), np.array([1.0, 0, 0, 0])

    def object_height_above_table(self):
        return float(self.obj[2] - self.half[2])

    def object_in_hand_pose(self):
        return self.obj - self.wrist, np.array([1.0, 0, 0, 0])

    def contacts(self):
        return {"object_table": self.object_height_above_table() < 1e-4, "wrist_object": False,
                "object_on_table_surface": self.on_table, "fingers_object": self.held_offset is not None}


class Arm:
    def __init__(self, scene, reach=1.0):
        self.s, self.reach = scene, reach

    def reachable(self, pos, quat):
        return None if np.linalg.norm(pos) < self.reach else f"{np.linalg.norm(pos):.2f} m from the base"

    def move_to(self, pos, quat, *, speed=None):
        why = self.reachable(pos, quat)
        if why is None:
            self.s.target, self.s.speed = np.asarray(pos, float), speed or 0.1
        return why

    def moving(self):
        return bool(np.linalg.norm(self.s.target - self.s.wrist) > 1e-6)

    def stop(self):
        self.s.target = self.s.wrist.copy()

    def pose(self):
        return self.s.wrist.copy(), np.array([1.0, 0, 0, 0])


class Hand:
    def __init__(self, scene, stuck_at=None):
        self.s, self.stuck_at = scene, stuck_at

    def set_closure(self, u):
        self.s.closure = float(u) if self.stuck_at is None else min(float(u), self.stuck_at)

    def closure(self):
        return self.s.closure


class FT:
    def __init__(self, scene):
        self.s = scene

    def read(self):
        return np.array([0.0, 0.0, self.s.press(), 0, 0, 0]), self.s.t

    def tare(self):
        pass


class Camera:
    intrinsics = Intrinsics.from_fov(32, 24, 45.0)
    camera_pose = np.eye(4)

    def __init__(self, empty=False):
        self.empty = empty

    def capture(self):
        d = np.zeros((24, 32), np.float32)
        if not self.empty:
            d[8:16, 10:20] = 0.6
        return d


class Clock:
    def __init__(self, scene):
        self.s = scene

    def now(self):
        return self.s.t


class Ctx:
    def __init__(self, scene, devices, world=None):
        self.s = scene
        self.devices = devices
        self.world = world
        self.clock = Clock(scene)
        self.rng = np.random.default_rng(5)
        self.streams, self.events, self.asked = {}, [], []

    def record(self, stream, samples, t=None):
        self.streams[stream] = (samples, t)

    def control_loop(self, step, rate_hz, duration=None, max_ticks=None, on_fault=None):
        from softlab.api import LoopStats, Tick

        for i in range(max_ticks):
            if step(Tick(i, self.s.t, 1 / rate_hz)) is False:
                break
            self.s.step(1 / rate_hz)
        return LoopStats(ticks=i + 1)

    def state(self, name):
        pass

    def event(self, kind, message="", **data):
        self.events.append((kind, message))

    def ask(self, prompt, choices=None, default=None):
        self.asked.append(prompt)
        return default

    def checkpoint(self):
        pass


class World:
    def __init__(self, scene):
        self.sim = scene


def scripted_planner(depth, K, pose, *, width, rng, config=None, quality=None):
    """A grasp at the box's centre across its short side, or None on an image with no return."""
    if not np.any(depth > 0):
        return None
    g = Grasp2D(15.0, 12.0, 0.0, 0.6, width, 0.9)
    return PlannedGrasp(g, np.array([0.5, 0.0, 0.08]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, -1.0]),
                        0.06, 0.9, 250, {})


def run(scene, *, hand=None, arm=None, camera=None, world=True, planner=scripted_planner, **opts):
    o = GraspOptions(hand="pisa_iit_softhand", side="right", object="cuboid_box", approach_height_m=0.2,
                     descend_speed=0.1, move_speed=0.5, lift_s=2.0, lift_speed=0.05, close_s=0.5, ramp_s=0.2,
                     rate_hz=50, **opts)
    devices = {"hand": hand or Hand(scene), "arm": arm or Arm(scene), "camera": camera or Camera(), "wrist_ft": FT(scene)}
    ctx = Ctx(scene, devices, World(scene) if world else None)

    def aligner(planned, hand, side, closure, alignment="cs"):
        # the wrist straight above the centre, o_h (in the wrist frame) put on the grasp centre
        return np.asarray(planned.center) - O_H, np.array([1.0, 0, 0, 0]), {"scripted": True}

    result = _Trial(ctx, o, planner=planner, aligner=aligner).run()
    assert isinstance(result, TrialResult)
    return result, ctx


def test_scripted_success_is_held_during_lift():
    result, ctx = run(Scene())
    assert (result.success, result.outcome) == (True, "success"), result.notes
    assert result.metrics["lift_mm"] > 10 and result.metrics["slip_mm"] < 20
    assert result.metrics["trigger_force_n"] > 3.0
    assert ctx.streams["depth"][0]["u15"].shape == (24,)
    assert "object_clearance" in ctx.streams["grasp"][0]


def test_empty_depth_image_is_no_grasp_found():
    result, ctx = run(Scene(), camera=Camera(empty=True))
    assert (result.success, result.outcome) == (False, "no_grasp_found")
    assert result.metrics["planned"] == 0.0 and len(ctx.streams["grasp"][1]) == 1  # one settling cycle, no move


def test_empty_depth_image_through_the_real_planner_is_no_grasp_found():
    result, _ = run(Scene(), camera=Camera(empty=True), planner=None)  # softlab_plugins.grasp_planning's
    assert (result.success, result.outcome) == (False, "no_grasp_found")


def test_object_out_of_reach_is_unreachable_before_any_move():
    scene = Scene()
    result, _ = run(scene, arm=Arm(scene, reach=0.4))
    assert (result.success, result.outcome) == (False, "unreachable")
    assert "out of reach" in result.notes
    assert np.allclose(scene.wrist, [0.3, 0.0, 0.5])  # the arm never moved


def test_hand_that_cannot_close_is_labelled():
    scene = Scene()
    result, _ = run(scene, hand=Hand(scene, stuck_at=0.2))
    assert (result.success, result.outcome) == (False, "hand_cannot_close")
    assert result.metrics["closed_fraction"] == pytest.approx(0.2)


def test_object_knocked_off_the_table_is_labelled():
    result, _ = run(Scene(falls_off=True))
    assert (result.success, result.outcome) == (False, "knocked_off_table")


def test_object_lifted_then_lost_is_too_heavy():
    result, _ = run(Scene(slips_at=0.02))
    assert (result.success, result.outcome) == (False, "too_heavy")


def test_no_grip_and_no_push_is_not_caged():
    result, _ = run(Scene(grip=False))
    assert (result.success, result.outcome) == (False, "not_caged")


def test_real_rig_asks_the_operator_for_the_label():
    scene = Scene()
    result, ctx = run(scene, world=False)
    assert (result.success, result.outcome) == (None, "unjudged")  # headless: the default answer
    assert any("how did it end" in p for p in ctx.asked) and any("Place the cuboid box" in p for p in ctx.asked)


def test_judge_rules_in_order():
    tol = Tolerances()
    assert judge(Evidence(planned=False, unreachable="x"), tol)[1] == "no_grasp_found"
    assert judge(Evidence(final_clearance_m=0.1, slip_m=0.001, object_table_contact_end=False), tol)[:2] == \
        (True, "success")
    # slip at the tolerance is a failure: the rule is strict
    e = Evidence(final_clearance_m=0.1, slip_m=tol.hold_tolerance_m, object_table_contact_end=False, lifted_m=0.1)
    assert judge(e, tol)[1] == "too_heavy"
    assert judge(Evidence(trigger_above_center_m=0.05, pushed_m=0.05), tol)[1] == "stuck_on_higher_part"
    assert judge(Evidence(trigger_above_center_m=0.0, pushed_m=0.05), tol)[1] == "pushed_aside"
    assert judge(Evidence(wrist_collision=True, pushed_m=0.05), tol)[1] == "wrist_collision"


def test_levels_are_checked_against_the_hand():
    with pytest.raises(ValueError, match="no closure 'lateral_pinch'"):
        GraspOptions(hand="pisa_iit_softhand", closure="lateral_pinch")
    with pytest.raises(ValueError, match="unknown object"):
        GraspOptions(object="chips_cann")
    with pytest.raises(ValueError, match="no left model"):
        GraspOptions(hand="rbo_hand2", side="left")
