"""The mag_gripper_table world's contacts: the FSR's small active area and the pinch's friction limit.

- The FSR is a 3 mm-radius touch pad at the magnet's face (facts: "FSR radius ~3 mm"): a probe pressed
  on the face 6 mm off its centre is felt by nothing, one pressed on the pad reads the normal force.
- The pinch holds what the jaws close on up to 2 μ F_grip and slips above it: the 25 g box of §3.3.5 is
  lifted when the limit is three times its weight and stays on the table when it is a third of it.
"""

import mujoco
import numpy as np
import pytest

from softlab_plugins.grippers.mag_gripper.sim import SimMagGripper
from softlab_plugins.methods.mag_gripper_grasp.objects import OBJECTS
from softlab_plugins.methods.mag_gripper_grasp.world import (FACE_HALF, FSR_HALF, FSR_RADIUS, TIP_FRICTION,
                                                              MagGripperTableWorld, WorldOptions)

PROBE_R, PROBE_M, PUSH = 0.0015, 0.01, 0.3  # m, kg, N (a heavy probe: it must not pass through the 0.4 mm pad in a step)


def _probe_world(x: float):
    """The world with a free 1.5 mm ball ``x`` m off the face's axis, just under the face."""
    w = MagGripperTableWorld(WorldOptions(object="box"))
    face = w.face_center()
    z = face[2] - 2 * FSR_HALF - PROBE_R - 0.00005
    probe = (f'<body name="probe" pos="{x} 0 {z}"><freejoint/>'
             f'<geom name="probe" type="sphere" size="{PROBE_R}" mass="{PROBE_M}" contype="4" conaffinity="8"/></body>')
    w._build(w.o, extra_bodies=probe)
    return w, mujoco.mj_name2id(w.model, mujoco.mjtObj.mjOBJ_BODY, "probe")


def _press(w, probe):
    """Push the probe up against the face with PUSH newtons for 0.4 s; the FSR and the probe's contact force."""
    for _ in range(200):
        w.data.xfrc_applied[probe, :3] = (0.0, 0.0, PUSH)
        w.step(0.002)
    m, d, out, normal = w.model, w.data, np.zeros(6), 0.0
    pgeom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "probe")
    for k in range(d.ncon):
        if pgeom in (d.contact[k].geom1, d.contact[k].geom2):
            mujoco.mj_contactForce(m, d, k, out)
            normal += out[0]
    return float(d.sensordata[w._fsr]), normal


def test_a_press_on_the_fsr_reads_its_normal_force():
    w, probe = _probe_world(0.001)
    fsr, normal = _press(w, probe)
    expected = PUSH - PROBE_M * 9.81
    assert normal == pytest.approx(expected, rel=0.05)  # the probe rests against the face
    assert fsr == pytest.approx(normal, rel=0.02)


def test_a_press_beside_the_fsr_reads_nothing():
    x = FSR_RADIUS + 0.003  # on the face (radius 10 mm), outside the FSR's 3 mm
    w, probe = _probe_world(x)
    fsr, normal = _press(w, probe)
    assert normal == pytest.approx(PUSH - PROBE_M * 9.81, rel=0.05)  # pressed on the face just as hard
    assert fsr == 0.0
    assert w.data.xpos[probe][2] > w.face_center()[2] - PROBE_R - 0.0003  # against the face, not the pad


def _grasp_and_lift(grip_force_n: float):
    """Close the jaws on the box (magnet off, descend to the FSR's contact), then lift the mount 6 cm."""
    w = MagGripperTableWorld(WorldOptions(object="box", grip_force_n=grip_force_n))
    g = SimMagGripper()
    w.attach(g)
    g.pre_grasp(0, magnet=False)
    w.data.mocap_pos[0][2] = 0.30
    for _ in range(200):
        w.step(0.01)
    top = w.plate_position()[2] + w.plate_half
    w.data.mocap_pos[0][2] += (top + 0.01) - w.face_center()[2]
    for _ in range(300):
        w.sim.command_twist([0, 0, -0.01 if g.state() == "PRE" else 0.0, 0, 0, 0])
        w.step(0.01)
        if g.state() == "GRASP" and g.opening() < 0.002:
            break
    assert g.state() == "GRASP" and (w.pinched or w.slipped)
    z0 = w.plate_position()[2]
    for _ in range(150):
        w.sim.command_twist([0, 0, 0.04, 0, 0, 0])
        w.step(0.01)
    return w, w.plate_position()[2] - z0


def test_the_pinch_holds_below_its_friction_limit():
    weight = OBJECTS["box"].mass * 9.81
    w, rise = _grasp_and_lift(3 * weight / (2 * TIP_FRICTION))  # 2 μ F_grip = 3 x the weight
    assert w.pinched and not w.slipped  # held (it may have slid down the box's sides on the table first)
    assert rise > 0.04  # lifted with the mount (6 cm)


def test_the_pinch_slips_above_its_friction_limit():
    weight = OBJECTS["box"].mass * 9.81
    w, rise = _grasp_and_lift(weight / 3 / (2 * TIP_FRICTION))  # 2 μ F_grip = a third of the weight
    assert w.slipped and not w.pinched and w.slips >= 1
    assert rise < 0.01  # it slipped out of the jaws: back on the table
