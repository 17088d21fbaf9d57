"""The mag_gripper_table world (MuJoCo): the electromagnet's pull, the FSR at the face, the jaws after contact.

Physics assertions with margins far from the numbers: a plate 6 mm below an
unpowered magnet stays put; powered (the U-core law's pull at 6 mm is several
times the plate's weight) it jumps to the face; the touch sensor at the face
feeds the firmware logic, which closes the jaws only once the contact is sensed.
"""

import numpy as np
import pytest

pytest.importorskip("mujoco")

from softlab_plugins.grippers.mag_gripper import linkage as lk  # noqa: E402
from softlab_plugins.grippers.mag_gripper.sim import SimMagGripper  # noqa: E402
from softlab_plugins.methods.mag_gripper_grasp.world import MagGripperTableWorld, WorldOptions  # noqa: E402


def _rig(**options):
    w = MagGripperTableWorld(WorldOptions(**options))
    g = SimMagGripper()
    w.attach(g)
    return w, g


def _open_above(w, g, magnet, gap):
    """Pre-grasp (jaws open, magnet as given) with the face ``gap`` m above the resting plate's top."""
    g.pre_grasp(0, magnet=magnet)
    w.data.mocap_pos[0][2] = 0.30  # far above while the actuator extends
    for _ in range(200):
        w.step(0.01)
    assert g.opening() > 0.12
    top = w.plate_position()[2] + w.plate_half
    w.data.mocap_pos[0][2] += (top + gap) - w.face_center()[2]


@pytest.mark.parametrize("magnet", [False, True])
def test_the_plate_is_attracted_only_with_the_magnet_on(magnet):
    w, g = _rig()
    _open_above(w, g, magnet, 0.006)
    z0, rise = w.plate_position()[2], 0.0
    for _ in range(50):  # the highest it gets (on contact the firmware turns the magnet off: it falls back)
        w.step(0.01)
        rise = max(rise, w.plate_position()[2] - z0, key=abs)
    if magnet:
        assert rise > 0.003, rise  # jumped (most of) the 6 mm to the face
        assert g.events() and g.events()[0][1] == "CONTACT"  # and the FSR felt it
    else:
        assert abs(rise) < 0.0005, rise
        assert g.state() == "PRE" and g.events() == []


def test_the_magnet_out_of_range_does_not_lift_the_plate():
    w, g = _rig()
    _open_above(w, g, True, 0.04)  # 4 cm: the pull is a small fraction of the weight
    z0 = w.plate_position()[2]
    for _ in range(50):
        w.step(0.01)
    assert abs(w.plate_position()[2] - z0) < 0.0005
    assert 0.0 < np.linalg.norm(w.magnet_pull()) < 0.2 * 9.81 * 0.01


def test_fsr_fires_when_the_face_touches_and_only_then_the_jaws_close():
    w, g = _rig()
    _open_above(w, g, False, 0.02)
    openings, contact_face_gap = [], None
    for _ in range(600):
        w.sim.command_twist([0, 0, -0.02, 0, 0, 0])
        w.step(0.005)
        openings.append(g.opening())
        if g.state() != "PRE":
            contact_face_gap = w.face_center()[2] - (w.plate_position()[2] + w.plate_half)
            break
    assert g.state() == "GRASP" and g.events()[0][1] == "CONTACT"
    assert contact_face_gap is not None and abs(contact_face_gap) < 0.002  # touching, not before
    assert min(openings) > 0.12  # open all the way down
    w.sim.command_twist(np.zeros(6))
    for _ in range(200):
        w.step(0.01)
    assert g.opening() < 0.01 and not g.magnet_on  # grasping: jaws closed, magnet off


def test_bad_world_options_are_refused():
    from pydantic import ValidationError

    with pytest.raises(ValidationError):
        WorldOptions(plate_side_mm=float("nan"))
    with pytest.raises(ValidationError):
        WorldOptions(garment="sock")
    assert lk.OPEN_WIDTH == pytest.approx(0.13)
