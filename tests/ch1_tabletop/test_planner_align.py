"""From a planned grasp to a wrist pose (§1.2): closure selection, CS-alignment and S-alignment on cases
whose answer is known, and once through a simulated hand's own closures."""

import math

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.grasp_planning.align import hand_closures, quat_wxyz, wrist_pose_for
from softlab_plugins.grasp_planning.camera import Grasp2D, PlannedGrasp
from softlab_plugins.methods.closure_signature.library import Closure


def _quat_matrix(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _grasp(angle_deg, centre=(0.1, -0.05, 0.03), width=0.06):
    a = math.radians(angle_deg)
    axis = np.array([math.cos(a), math.sin(a), 0.0])
    return PlannedGrasp(Grasp2D(80, 60, 0.0, 0.57, 0.12, 1.0), np.array(centre), axis, np.array([0, 0, -1.0]),
                        width, 1.0, 10, {})


def _closure(name, v_cs, o_h, aperture, kind="power"):
    v = np.asarray(v_cs, float) / np.linalg.norm(v_cs)
    return Closure("test_hand", name, kind, v, np.asarray(o_h, float), aperture, 0.03)


def _parallel(a, b):
    return abs(abs(float(np.dot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b))) - 1.0) < 1e-9


def test_a_horizontal_cs_needs_no_alpha_and_lands_on_the_grasp():
    c = _closure("wrap", [0.6, 0.8, 0.0], [0.09, 0.0, -0.03], 0.15)
    g = _grasp(30.0)
    pos, quat, info = wrist_pose_for(g, "test_hand", None, c, "cs", library=[(c, 0.08)])
    assert abs(info["alignment"]["alpha_deg"]) < 1e-9
    R = _quat_matrix(quat)
    assert np.allclose(R[:, 2], [0, 0, 1], atol=1e-9)  # no tilt: still palm down
    assert _parallel(R @ c.v_cs, g.axis)
    assert np.allclose(R @ c.o_h + pos, g.center, atol=1e-12)  # o_h on o_NN


def test_a_tilted_cs_is_brought_into_the_table_plane():
    tilt = math.radians(25.0)
    c = _closure("wrap", [math.cos(tilt), 0.0, math.sin(tilt)], [0.1, 0.01, -0.04], 0.15)
    g = _grasp(-70.0)
    pos, quat, info = wrist_pose_for(g, "test_hand", None, c, "cs", library=[(c, 0.08)])
    assert info["alignment"]["alpha_deg"] == pytest.approx(25.0, abs=1e-9)
    R = _quat_matrix(quat)
    v = R @ c.v_cs
    assert abs(v[2]) < 1e-9 and _parallel(v, g.axis)
    assert np.allclose(R @ c.o_h + pos, g.center, atol=1e-12)


def test_s_alignment_puts_the_middle_finger_along_the_grasp_axis():
    c = _closure("wrap", [0.6, 0.8, 0.0], [0.09, 0.0, -0.03], 0.15)
    g = _grasp(120.0)
    pos, quat, info = wrist_pose_for(g, "test_hand", None, c, "s", library=[(c, 0.08)])
    R = _quat_matrix(quat)
    assert _parallel(R[:, 0], g.axis) and np.allclose(R[:, 2], [0, 0, 1], atol=1e-9)
    assert np.allclose(R @ c.o_h + pos, g.center, atol=1e-12)
    assert info["alignment"]["method"] == "s"


@pytest.mark.parametrize("width, expected", [(0.05, "pinch"), (0.10, "wrap"), (0.30, "wrap")])
def test_the_closure_is_chosen_by_the_actual_width(width, expected):
    lib = [(_closure("pinch", [1, 0, 0], [0.08, 0, -0.02], 0.06, "pinch"), 0.05),
           (_closure("wrap", [0, 1, 0], [0.09, 0, -0.03], 0.15), 0.08)]
    _, _, info = wrist_pose_for(_grasp(0.0, width=width), "test_hand", None, None, "cs", library=lib)
    assert info["closure"] == expected
    assert bool(info["warnings"]) == (width > 0.15)


def test_quaternions_are_w_first_and_unit():
    q = quat_wxyz(np.diag([1.0, -1.0, -1.0]))  # half a turn about x
    assert np.allclose(q, [0, 1, 0, 0])
    assert np.allclose(quat_wxyz(np.eye(3)), [1, 0, 0, 0])


def test_bad_alignment_or_closure_is_refused():
    c = _closure("wrap", [1, 0, 0], [0.09, 0, -0.03], 0.15)
    with pytest.raises(SoftlabError, match="alignment"):
        wrist_pose_for(_grasp(0.0), "test_hand", None, c, "sideways", library=[(c, 0.08)])
    with pytest.raises(SoftlabError, match="no closure 'wrapp'"):
        wrist_pose_for(_grasp(0.0), "test_hand", None, "wrapp", "cs", library=[(c, 0.08)])


def test_a_simulated_hand_aligned_over_a_grasp():
    """The RBO Hand 2's own closures (simulated free-space closures, as `softlab cs select`): the CS ends
    in the table plane along the grasp axis, its o_h on the grasp centre."""
    g = _grasp(40.0, width=0.07)
    pos, quat, info = wrist_pose_for(g, "rbo_hand2", None, None, "cs")
    R = _quat_matrix(quat)
    v = np.asarray(info["v_cs_world"])
    assert abs(v[2]) < 1e-9 and _parallel(v, g.axis)
    assert np.allclose(info["o_h_world"], g.center, atol=1e-12)
    assert info["epsilon"] > 0.01 and info["aperture"] >= 0.07
    c = next(c for c, _ in hand_closures("rbo_hand2") if c.name == info["closure"])
    assert np.allclose(R @ c.v_cs, v, atol=1e-9) and np.allclose(R @ c.o_h + pos, g.center, atol=1e-9)
