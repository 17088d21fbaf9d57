"""The sim backends of the sawyer and lbr_iiwa arms, stepped by a world, writing the world's wrist target."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softlab.errors import DeviceFault, SoftlabError
from softlab_plugins.arms.lbr_iiwa import LbrIiwa
from softlab_plugins.arms.sawyer import Sawyer

from .fakes import FakeSim, FakeWorld

DOWN = np.array([0.0, 0.0, 1.0, 0.0])  # wrist z pointing down (180° about y)
PLUGINS = [Sawyer, LbrIiwa]


def build(plugin, parked=None, **options):
    world = FakeWorld(FakeSim(parked))
    arm = plugin.build(plugin.options_from(options), "sim", world, "arm")
    return world, arm


@pytest.mark.parametrize("plugin", PLUGINS)
def test_a_move_is_straight_follows_the_limits_and_ends_at_the_goal(plugin):
    parked = (np.array([0.0, 0.0, 0.35]), DOWN)
    world, arm = build(plugin, parked, max_speed=0.2)
    assert world.devices == [arm]
    world.run(0.01)
    np.testing.assert_allclose(arm.pose()[0], parked[0], atol=1e-12)  # took up the parked wrist, no jump
    goal = np.array([0.08, -0.05, 0.2])
    assert arm.move_to(goal, DOWN) is None
    assert arm.moving()
    start = len(world.sim.targets)
    world.run(3.0)
    assert not arm.moving()
    path = np.array([p for p, _ in world.sim.targets[start:]])
    np.testing.assert_allclose(path[-1], goal, atol=1e-9)
    d = (goal - parked[0]) / np.linalg.norm(goal - parked[0])
    off_line = (path - parked[0]) - np.outer((path - parked[0]) @ d, d)
    assert np.abs(off_line).max() < 1e-9
    speed = np.linalg.norm(np.diff(path, axis=0), axis=1) / 0.002
    assert speed.max() <= 0.2 * 1.001
    q = arm.joints()
    p, quat = arm.chain.pose(q)
    np.testing.assert_allclose(p, goal, atol=2e-5)


@pytest.mark.parametrize("plugin", PLUGINS)
def test_orientation_slerps_on_the_same_time_law(plugin):
    world, arm = build(plugin, (np.array([0.0, 0.0, 0.3]), DOWN))
    world.run(0.01)
    from softlab_plugins.arms.chain import mat_to_quat, quat_to_mat

    Rz = np.array([[math.cos(0.6), -math.sin(0.6), 0], [math.sin(0.6), math.cos(0.6), 0], [0, 0, 1]])
    goal_q = mat_to_quat(quat_to_mat(DOWN) @ Rz)  # 0.6 rad about the wrist's own z
    goal_p = np.array([0.1, 0.0, 0.3])
    assert arm.move_to(goal_p, goal_q) is None
    start = len(world.sim.targets)
    world.run(3.0)
    from softlab_plugins.arms.cartesian import quat_angle

    seen = world.sim.targets[start:]
    progress_p = [np.linalg.norm(p - [0.0, 0.0, 0.3]) / 0.1 for p, _ in seen]
    progress_q = [quat_angle(DOWN, q) / 0.6 for _, q in seen]
    assert np.abs(np.array(progress_p) - np.array(progress_q)).max() < 1e-6
    assert quat_angle(seen[-1][1], goal_q) < 1e-9


@pytest.mark.parametrize("plugin", PLUGINS)
def test_stop_halts_on_the_path_and_holds(plugin):
    world, arm = build(plugin, (np.array([0.0, 0.0, 0.35]), DOWN), max_speed=0.03)
    world.run(0.01)
    assert arm.move_to([0.0, 0.0, 0.1], DOWN) is None
    world.run(1.0)
    arm.stop()
    world.run(0.5)
    assert not arm.moving()
    held = arm.pose()[0]
    assert 0.1 < held[2] < 0.35 - 0.02
    world.run(0.5)
    np.testing.assert_allclose(world.sim.targets[-1][0], held, atol=1e-12)
    np.testing.assert_allclose(held[:2], 0.0, atol=1e-9)


@pytest.mark.parametrize("plugin", PLUGINS)
def test_unreachable_goals_are_reasons_and_the_arm_stays(plugin):
    world, arm = build(plugin, (np.array([0.0, 0.0, 0.35]), DOWN))
    world.run(0.01)
    before = arm.pose()[0]
    why = arm.move_to([2.5, 0.0, 0.3], DOWN)
    assert isinstance(why, str) and why.startswith("unreachable")
    assert arm.reachable([2.5, 0.0, 0.3], DOWN) is not None
    assert arm.reachable([0.05, 0.0, 0.3], DOWN) is None
    world.run(0.1)
    assert not arm.moving()
    np.testing.assert_allclose(arm.pose()[0], before)


@pytest.mark.parametrize("start, goal", [
    ((-0.6, -0.4, 0.3), (-0.6, 0.4, 0.3)),  # over the base's own column: out of reach half-way
    ((-0.5, -0.4, 0.1), (-0.5, 0.4, 0.1)),  # close past the base: the arm would have to change its branch
])
def test_a_path_the_arm_cannot_follow_is_refused_though_both_ends_are_reachable(start, goal):
    world, arm = build(Sawyer, (np.array(start), DOWN), base_pos=(-0.6, 0.0, 0.0))
    world.run(0.01)
    np.testing.assert_allclose(arm.pose()[0], start)
    assert arm.reachable(goal, DOWN) is None
    why = arm.move_to(goal, DOWN)
    assert why is not None and why.startswith("unreachable") and "straight" in why
    assert not arm.moving()


@pytest.mark.parametrize("plugin", PLUGINS)
def test_nan_and_malformed_commands_are_refused(plugin):
    world, arm = build(plugin, (np.array([0.0, 0.0, 0.35]), DOWN))
    with pytest.raises(DeviceFault, match="not finite"):
        arm.move_to([0.0, float("nan"), 0.2], DOWN)
    with pytest.raises(DeviceFault, match="not finite"):
        arm.move_to([0.0, 0.0, 0.2], [float("inf"), 0, 0, 0])
    with pytest.raises(DeviceFault, match="speed"):
        arm.move_to([0.0, 0.0, 0.2], DOWN, speed=float("nan"))
    with pytest.raises(DeviceFault, match="speed"):
        arm.move_to([0.0, 0.0, 0.2], DOWN, speed=-0.1)
    assert not arm.moving()


@pytest.mark.parametrize("bad", [
    {"base_pos": [float("nan"), 0, 0]}, {"base_yaw": float("inf")}, {"max_speed": 0}, {"max_speed": float("nan")},
    {"wrist_quat": [0, 0, 0, 0]}, {"home": [0, 0, 0, 0, 0, 0, 9]}, {"bogus": 1},
])
def test_options_are_bounded_and_finite(bad):
    from pydantic import ValidationError

    with pytest.raises((ValidationError, SoftlabError)):
        build(Sawyer, **bad)


@pytest.mark.parametrize("home", [[0, 2.5, 0, 0, 0, 0, 0], [0, 0, 0]])
def test_home_outside_the_limits_is_refused_with_the_options(home):
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="inside the limits"):
        LbrIiwa.options_from({"home": home})
    world, arm = build(LbrIiwa, home=[0, 0.5, 0, -1.0, 0, 0.3, 0])
    np.testing.assert_allclose(arm.chain.home, [0, 0.5, 0, -1.0, 0, 0.3, 0])


def test_a_world_without_a_wrist_is_a_clear_error():
    class NoWrist:
        sim = object()

    with pytest.raises(SoftlabError, match="set_wrist_target"):
        Sawyer.build(Sawyer.options_from({}), "sim", NoWrist(), "arm")
    with pytest.raises(SoftlabError, match="simulated world"):
        Sawyer.build(Sawyer.options_from({}), "sim", None, "arm")


def test_the_guard_passes_the_arm_interface_and_checks_numbers():
    from softlab.hardware.limits import guard_device

    world, arm = build(Sawyer, (np.array([0.0, 0.0, 0.35]), DOWN))
    world.run(0.01)
    g = guard_device(arm, "arm", None, clock=None)
    assert g.reachable([0.0, 0.0, 0.3], DOWN) is None
    assert g.move_to([0.0, 0.0, 0.3], DOWN, speed=0.03) is None
    assert g.moving()
    g.stop()
    assert len(g.joints()) == 7
    with pytest.raises(DeviceFault):
        g.move_to([0.0, float("nan"), 0.3], DOWN)


def test_a_move_before_the_first_step_starts_from_the_worlds_wrist():
    parked = (np.array([0.05, 0.1, 0.35]), DOWN)
    world, arm = build(Sawyer, parked)
    np.testing.assert_allclose(arm.pose()[0], parked[0])
    assert arm.move_to([0.05, 0.1, 0.3], DOWN) is None
    world.step(0.002)
    assert np.linalg.norm(world.sim.targets[0][0] - parked[0]) < 1e-3  # one step along the path, not a jump
