"""The sim arms in the ch. 1 tabletop world: attached, stepped, the world's wrist follows their moves."""

from __future__ import annotations

import numpy as np
import pytest

from softlab_plugins.arms.lbr_iiwa import LbrIiwa
from softlab_plugins.arms.sawyer import Sawyer

pytest.importorskip("mujoco")


@pytest.mark.parametrize("plugin", [Sawyer, LbrIiwa])
def test_the_tabletop_wrist_follows_the_arm_from_its_parked_pose(plugin):
    from softlab_plugins.worlds.tabletop.world import TabletopWorld

    world = TabletopWorld(TabletopWorld.Options(object="cuboid_box"), seed=3)
    arm = plugin.build(plugin.options_from({}), "sim", world, "arm")
    world.reset()
    parked, q_park = world.sim.wrist_pose()
    world.step(0.002)
    np.testing.assert_allclose(arm.pose()[0], parked, atol=1e-9)  # took up the parked wrist: no jump
    np.testing.assert_allclose(world.sim.wrist_target()[0], parked, atol=1e-9)
    goal = parked + np.array([0.0, -0.1, -0.05])
    assert arm.move_to(goal, q_park, speed=0.2) is None
    for _ in range(1000):
        world.step(0.002)
        if not arm.moving():
            break
    assert not arm.moving()
    np.testing.assert_allclose(world.sim.wrist_target()[0], goal, atol=1e-9)
    assert np.linalg.norm(world.sim.wrist_pose()[0] - goal) < 0.01  # the welded wrist, a step behind
    assert arm.move_to([3.0, 0.0, 0.3], q_park).startswith("unreachable")
