"""A scripted heavy wrap in the tabletop world: the SoftHand closes on the lying chips can and lifts it 6 s at
3 cm/s (the ch. 1 success criterion, §1.3.2); the can stays where it is in the hand.

MuJoCo's soft friction lets a squeezed object creep under a steady load (a solver artefact: the friction
constraint yields a little every step). With MuJoCo's defaults (``impratio`` 1, no noslip pass) the can
creeps out of the same grasp; the world's defaults (harder friction cones, 3 noslip passes) hold it.
"""

from __future__ import annotations

import numpy as np

from softlab_plugins.worlds.tabletop.objects import OBJECTS, axis_angle_quat
from softlab_plugins.worlds.tabletop.scene import TabletopSim
from softlab_plugins.worlds.tabletop.world import TabletopOptions


def heavy_wrap(**options) -> dict:
    sim = TabletopSim(TabletopOptions(object="chips_can", settle_s=0.2, **options))
    sim.reset("chips_can", np.random.default_rng(0))
    can = OBJECTS["chips_can"]
    sim.set_object_pose([0.0, 0.0, can.extent[2] / 2], axis_angle_quat([0, 0, 1], np.pi / 2))  # axis along y
    sim.step(0.2)
    level = np.array([1.0, 0.0, 0.0, 0.0])  # palm down, fingers along +x, across the can
    p = np.array([-0.06, 0.0, can.extent[2] + 0.06])
    sim.teleport_wrist(p, level)
    sim.step(0.2)
    while np.linalg.norm(sim.wrist_wrench()[:3]) < 1.0 and p[2] > 0.0:  # descend at 2 cm/s until 1 N
        p = p - [0.0, 0.0, 0.00004]
        sim.set_wrist_target(p, level)
        sim.step(0.002)
    touched = sim.contacts()["hand_object"]
    sim.set_closure(1.0)
    sim.step(1.5)
    start = sim.object_in_hand_pose()[0]
    lifted = False
    slip = 0.0
    for k in range(3000):  # 6 s at 3 cm/s, 2 ms steps
        sim.set_wrist_target(p + [0.0, 0.0, 0.03 * 0.002 * (k + 1)], level)
        sim.step(0.002)
        h = sim.object_height_above_table()
        if not lifted and h > 0.01:
            lifted, start = True, sim.object_in_hand_pose()[0]  # the slip counts once it left the table
        if lifted:
            slip = max(slip, float(np.linalg.norm(sim.object_in_hand_pose()[0] - start)))
    return {"touched": touched, "height": sim.object_height_above_table(), "slip": slip, "lifted": lifted}


def test_the_softhand_lifts_the_chips_can_and_holds_it():
    r = heavy_wrap()
    assert r["touched"] and r["lifted"]
    assert r["height"] > 0.15  # 18 cm of lift, minus the fingers' give
    assert r["slip"] < 0.005


def test_with_mujocos_default_friction_solver_the_same_grasp_creeps():
    r = heavy_wrap(impratio=1.0, noslip_iterations=0)
    assert r["touched"]
    assert r["slip"] > 0.02 or r["height"] < 0.05
