"""The FingerPen posture search (no joint angles in the thesis: contact constraints, limits, comfort)."""

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.hands.human_hand import kinematics, manipulability, posture


@pytest.fixture(scope="module")
def solved():
    return posture.fingerpen_posture()


def test_solved_posture_meets_the_pinch_contacts(solved):
    assert solved.success
    assert solved.contact_error < 0.5e-3
    lo = np.concatenate([kinematics.JOINT_LIMITS[f][:, 0] for f in posture.FP_FINGERS])
    hi = np.concatenate([kinematics.JOINT_LIMITS[f][:, 1] for f in posture.FP_FINGERS])
    assert np.all(solved.q >= lo - 1e-9) and np.all(solved.q <= hi + 1e-9)
    # thumb and middle touch the index DP one skin thickness away, on opposite sides
    frames = posture.fingerpen_frames(solved.q)
    c = posture.fingerpen_contacts(frames)
    mid = kinematics.link_point(frames["index"], 4, posture.OBJECT_CONTACT_FRACTION)
    d_t = np.linalg.norm(c[0] - mid)
    d_m = np.linalg.norm(c[2] - mid)
    r = posture.SKIN_RADIUS
    assert d_t == pytest.approx(r["thumb"] + r["index"], abs=0.5e-3)
    assert d_m == pytest.approx(r["middle"] + r["index"], abs=0.5e-3)
    assert np.dot(c[0] - mid, c[2] - mid) < 0


def test_index_tip_is_the_lowest_point_over_the_plane(solved):
    for f, h in solved.clearance.items():
        assert h >= posture.CLEARANCE - 0.2e-3, f


def test_uniform_hand_scaling_keeps_angles_and_scales_velocities(solved):
    """Scaling every length by s leaves the angles unchanged and multiplies J_eq by s (dimensional analysis)."""
    big = posture.solve_fingerpen(scale=1.25)
    np.testing.assert_allclose(big.q, solved.q, atol=2e-3)
    a = manipulability.analyze("fingerpen", q=solved.q)["ellipsoid"]["semi_axes"]
    b = manipulability.analyze("fingerpen", q=solved.q, scale=1.25)["ellipsoid"]["semi_axes"]
    np.testing.assert_allclose(b, 1.25 * np.array(a), rtol=1e-12)


def test_bad_scale_and_q():
    with pytest.raises(SoftlabError, match="scale"):
        posture.solve_fingerpen(scale=10)
    with pytest.raises(SoftlabError, match="12 joint angles"):
        posture.fingerpen_jacobian(np.zeros(4))
