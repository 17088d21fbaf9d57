"""The planner on the tabletop world's own ray-cast depth camera (noise on): for boxes, the lying chips
can and the small vial at seeded random poses, the grasp's centre lies over the object, inside its
footprint, and its actual width is the object's extent across the grasp axis within 2 pixels."""

import numpy as np
import pytest

from softlab_plugins.grasp_planning.planner import plan

pytest.importorskip("mujoco")

from softlab_plugins.worlds.tabletop.objects import OBJECTS, quat_to_mat  # noqa: E402
from softlab_plugins.worlds.tabletop.scene import TabletopSim  # noqa: E402
from softlab_plugins.worlds.tabletop.world import TabletopOptions  # noqa: E402


@pytest.fixture(scope="module")
def sim():
    return TabletopSim(TabletopOptions(hand="rbo_hand2"))


@pytest.mark.parametrize("name, seed", [("cuboid_box", 1), ("sugar_box", 2), ("chips_can", 3), ("small_vial", 4)])
def test_a_grasp_on_the_world_object(sim, name, seed):
    rng = np.random.default_rng(seed)
    sim.reset(name, rng)
    cam = sim.depth_camera
    res = plan(cam.capture(), cam.intrinsics, cam.camera_pose, width=0.134, rng=rng)
    g = res.grasp
    assert g is not None, res.reason
    pos, quat = sim.object_pose()
    R = quat_to_mat(quat)
    half = np.asarray(OBJECTS[name].extent) / 2
    px = (cam.camera_pose[2, 3] - 2 * half[2]) / cam.intrinsics.fx  # a pixel on the object's top (m)
    # the object's frame: its axes are the extent's (resting pose); the grasp centre inside the footprint
    local = R.T @ (g.center - pos)
    assert np.all(np.abs(local[:2]) <= half[:2] + px), (local, half)
    assert 0.0 < g.center[2] < 2 * half[2]
    # the width across the grasp: the footprint's chord along the axis between two parallel sides (a box's
    # sides, the lying can's silhouette)
    a = np.abs(R.T @ g.axis)
    across = 2 * min(half[0] / max(a[0], 1e-9), half[1] / max(a[1], 1e-9))
    assert abs(g.width - across) < 2 * px + 0.002, (g.width, across)  # + the 1 mm depth noise's blur
