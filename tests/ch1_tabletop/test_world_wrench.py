"""The tabletop's wrist F/T (the sum of mj_contactForce over the hand's contacts, wrist frame).

Checked against physics it does not compute: an object of mass m held still on the palm gives m·g; the
open hand pressing a box onto the table gives an upward force equal to the box's extra table reaction
(Newton's third law through other contacts) and to MuJoCo's own force/torque sensor at the wrist once
the hand's weight is tared. The simulated Net F/T reads it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from softlab_plugins.worlds.tabletop.objects import OBJECTS, axis_angle_quat, quat_to_mat
from softlab_plugins.worlds.tabletop.scene import TabletopSim
from softlab_plugins.worlds.tabletop.world import TabletopOptions, TabletopWorld

G = 9.81


def glide(sim, a, b, q, speed):
    """Move the wrist target from a to b at ``speed`` (m/s), as an arm does (2 ms steps)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(1, int(np.linalg.norm(b - a) / speed / 0.002))
    for k in range(1, n + 1):
        sim.set_wrist_target(a + (b - a) * k / n, q)
        sim.step(0.002)


def mean_over(sim, seconds, fn):
    out = []
    for _ in range(int(round(seconds / 0.001))):
        sim.step(0.001)
        out.append(fn())
    return np.mean(out, axis=0)


def table_reaction(sim) -> float:
    """Normal force (N) of the table on the object, summed over their contacts."""
    import mujoco

    m, d = sim.model, sim.data
    f6, total = np.zeros(6), 0.0
    for i in range(d.ncon):
        c = d.contact[i]
        if sim._table in (c.geom1, c.geom2) and 4 in (sim.kind[c.geom1], sim.kind[c.geom2]):
            mujoco.mj_contactForce(m, d, i, f6)
            total += f6[0]
    return total


def palm_face(sim) -> tuple[np.ndarray, float]:
    """(x, y, z) of the palm geom's centre and the height of the hand's highest point, with the palm turned up
    (the RBO Hand 2's thumb mount stands out of its palm)."""
    import mujoco

    from softlab_plugins.worlds.tabletop.scene import _support

    m, d = sim.model, sim.data
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "hand/palm")
    up = np.array([0.0, 0.0, 1.0])
    top = max(_support(m.geom_type[h], m.geom_size[h], d.geom_xmat[h].reshape(3, 3), d.geom_xpos[h], up)
              for h in np.flatnonzero((sim.kind >= 1) & (sim.kind <= 2)))
    return d.geom_xpos[g].copy(), top


def test_no_contact_reads_zero():
    sim = TabletopSim(TabletopOptions(settle_s=0.0))
    sim.reset("small_cube", np.random.default_rng(0))
    sim.step(0.1)
    assert not sim.contacts()["hand_object"] and not sim.contacts()["hand_table"]
    np.testing.assert_array_equal(sim.wrist_wrench(), np.zeros(6))


@pytest.mark.parametrize("obj", ["pudding_box", "lego_duplo"])
def test_an_object_held_still_on_the_palm_weighs_m_g(obj):
    """The SoftHand turned palm up with a box resting on it (the RBO Hand 2's upturned palm, with its thumb
    mount standing out, is no platform: a box slides off it)."""
    sim = TabletopSim(TabletopOptions(object=obj, settle_s=0.0))
    sim.reset(obj, np.random.default_rng(1))
    palm_up = np.array([0.0, 1.0, 0.0, 0.0])  # 180° about x: the back of the hand down
    sim.teleport_wrist([0.0, -0.2, 0.3], palm_up)
    sim.step(0.3)
    centre, top = palm_face(sim)
    half = OBJECTS[obj].extent[2] / 2
    sim.set_object_pose([centre[0], centre[1], top + half + 0.001], [1.0, 0.0, 0.0, 0.0])
    sim.step(1.0)
    assert sim.contacts()["hand_object"] and not sim.contacts()["object_table"]
    assert np.linalg.norm(sim.data.qvel[sim._obj_v:sim._obj_v + 3]) < 1e-3  # at rest
    W = mean_over(sim, 0.2, sim.wrist_wrench)
    F_world = quat_to_mat(sim.wrist_pose()[1]) @ W[:3]
    m = OBJECTS[obj].mass
    np.testing.assert_allclose(F_world, [0.0, 0.0, -m * G], atol=0.01 * m * G)
    # the torque about the wrist origin is the weight's moment at the object's centre
    r = sim.object_pose()[0] - sim.wrist_pose()[0]
    T_world = quat_to_mat(sim.wrist_pose()[1]) @ W[3:]
    np.testing.assert_allclose(T_world, np.cross(r, [0.0, 0.0, -m * G]), atol=0.02 * m * G * np.linalg.norm(r))


def test_pressing_the_open_hand_on_a_box_reads_the_push_upwards():
    """Palm down on the pudding box, lowered 0.5 then 1 mm more: the F/T's upward force is what the box passes
    on to the table beyond its weight, and what MuJoCo's force sensor at the wrist reads after the tare."""
    sim = TabletopSim(TabletopOptions(object="pudding_box", settle_s=0.0))
    sim.reset("pudding_box", np.random.default_rng(2))
    box = OBJECTS["pudding_box"]
    sim.set_object_pose([0.05, 0.0, box.extent[2] / 2], axis_angle_quat([0, 0, 1], math.pi / 2))  # 89 mm along x
    level = np.array([1.0, 0.0, 0.0, 0.0])
    sim.teleport_wrist([0.0, 0.0, 0.3], level)
    sim.step(0.3)
    tare = mean_over(sim, 0.2, sim.ft_sensor)  # the hand's weight (and the sensor's frame)
    gap = sim.hand_lowest_point("palm") - box.extent[2]
    z = 0.3 - gap + 0.002  # 2 mm above the box
    glide(sim, [0.0, 0.0, 0.3], [0.0, 0.0, z], level, 0.1)
    pushes = []
    for extra in (0.0025, 0.001):  # 0.5 mm into the box, then 1 mm more
        glide(sim, [0.0, 0.0, z], [0.0, 0.0, z - extra], level, 0.01)
        z -= extra
        sim.step(0.5)
        c = sim.contacts()
        assert c["palm_object"] and not c["wrist_object"] and not c["wrist_table"]
        R = quat_to_mat(sim.wrist_pose()[1])
        both = mean_over(sim, 0.2, lambda: np.append(sim.wrist_wrench(), table_reaction(sim)))
        W, push = both[:6], both[6] - box.mass * G
        F = R @ W[:3]
        assert F[2] > 1.0  # upwards, newtons
        assert F[2] == pytest.approx(push, rel=0.02)
        assert np.hypot(F[0], F[1]) < sim.o.hand_object_friction * F[2]  # inside the friction cone
        S = mean_over(sim, 0.2, sim.ft_sensor) - tare  # parent on hand: minus the contacts' load
        np.testing.assert_allclose(-S[:3], W[:3], atol=0.02 * F[2])
        np.testing.assert_allclose(-S[3:], W[3:], atol=0.02 * F[2] * 0.1)
        pushes.append(F[2])
    assert pushes[1] > pushes[0]  # further down, harder


def test_the_simulated_net_ft_reads_the_wrist_wrench():
    from softlab_plugins.sensors.netft import NetFT

    world = TabletopWorld(TabletopOptions(object="pudding_box", settle_s=0.0))
    ft = NetFT.build({"sim": {"noise_force": 0.0, "noise_torque": 0.0}}, "sim", world, "ft")
    world.reset(None)
    ft.tare()  # no contact: the bias only
    sim = world.sim
    sim.teleport_wrist([0.0, -0.2, 0.3], [0.0, 1.0, 0.0, 0.0])
    sim.step(0.3)
    centre, top = palm_face(sim)
    sim.set_object_pose([centre[0], centre[1], top + OBJECTS["pudding_box"].extent[2] / 2 + 0.001], [1, 0, 0, 0])
    sim.step(1.0)
    w, t = ft.read()
    np.testing.assert_allclose(w, sim.wrist_wrench(), atol=1e-9)
    assert t == pytest.approx(sim.time)
    assert abs(w[2]) == pytest.approx(OBJECTS["pudding_box"].mass * G, rel=0.05)


@pytest.mark.parametrize("mu", [0.25, 0.5])
def test_fingers_sliding_on_the_table_feel_the_finger_table_friction(mu):
    """Fingertips pressed on the table and dragged sideways (the lateral pinch's slide, §1.3.4.1): the F/T's
    tangential over normal force is the option's friction coefficient (the table's contact priority)."""
    sim = TabletopSim(TabletopOptions(hand="rbo_hand2", finger_table_friction=mu, settle_s=0.0))
    sim.reset("small_cube", np.random.default_rng(6))
    sim.set_object_pose([0.4, 0.3, 0.0126], [1.0, 0.0, 0.0, 0.0])  # out of the way
    q = axis_angle_quat([0.0, 1.0, 0.0], math.radians(60))  # fingers pointing down at the table
    sim.teleport_wrist([0.0, 0.0, 0.3], q)
    sim.step(0.3)
    z = 0.3 - sim.hand_lowest_point("fingers") + 0.002
    glide(sim, [0.0, 0.0, 0.3], [0.0, 0.0, z], q, 0.1)
    glide(sim, [0.0, 0.0, z], [0.0, 0.0, z - 0.006], q, 0.01)  # 4 mm into the table: the fingers bend
    z -= 0.006
    sim.step(0.3)
    acc = []
    for k in range(500):  # 3 cm sideways at 3 cm/s
        sim.set_wrist_target([0.0, 0.03 * k / 500, z], q)
        sim.step(0.002)
        if k > 200:
            acc.append(sim.wrist_wrench())
    c = sim.contacts()
    assert c["fingers_table"] and not c["palm_table"] and not c["wrist_table"]
    F = quat_to_mat(sim.wrist_pose()[1]) @ np.mean(acc, axis=0)[:3]
    assert F[2] > 0.05
    assert np.hypot(F[0], F[1]) / F[2] == pytest.approx(mu, rel=0.03)
    assert F[1] < 0  # the table holds the fingers back against the motion (+y)


def test_the_vectorised_wrench_equals_mj_contact_force_contact_by_contact():
    """wrist_wrench gathers efc_force for all contacts at once: the same as mj_contactForce one by one."""
    import mujoco

    sim = TabletopSim(TabletopOptions(object="pudding_box", settle_s=0.0))
    sim.reset("pudding_box", np.random.default_rng(3))
    sim.set_object_pose([0.05, 0.0, 0.0175], axis_angle_quat([0, 0, 1], math.pi / 2))
    level = np.array([1.0, 0.0, 0.0, 0.0])
    sim.teleport_wrist([0.0, 0.0, 0.1], level)
    z = 0.035 - sim.hand_lowest_point("palm") + 0.1
    glide(sim, [0.0, 0.0, 0.1], [0.0, 0.0, z - 0.0005], level, 0.02)
    sim.set_closure(1.0)
    m, d = sim.model, sim.data
    for _ in range(5):
        sim.step(0.1)
        F, T, f6 = np.zeros(3), np.zeros(3), np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            on1, on2 = sim._on_hand[c.geom1], sim._on_hand[c.geom2]
            if on1 == on2 or c.efc_address < 0:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            fr = c.frame.reshape(3, 3)
            f, t = fr.T @ f6[:3], fr.T @ f6[3:]
            if on1:
                f, t = -f, -t
            F += f
            T += np.cross(c.pos - d.xpos[sim._wrist], f) + t
        R = d.xmat[sim._wrist].reshape(3, 3)
        assert np.linalg.norm(F) > 1.0
        np.testing.assert_allclose(sim.wrist_wrench(), np.concatenate([R.T @ F, R.T @ T]), rtol=1e-9, atol=1e-9)
