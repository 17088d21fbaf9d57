"""CS-alignment and S-alignment (thesis §1.2.3, §1.4.2): pure geometry with known answers."""

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.methods.closure_signature.alignment import cs_alignment, rotation, s_alignment
from softlab_plugins.methods.closure_signature.model import line_angle


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def test_cs_alignment_puts_v_cs_on_v_nn_and_o_h_on_o_nn():
    v_cs = unit([0.9164, -0.0592, -0.3958])  # RBO heavy wrap of the thesis, as a test direction
    o_h = np.array([0.10, 0.005, -0.03])
    v_nn, o_nn = unit([0.3, 1.0, 0.0]), np.array([0.5, 0.2, 0.05])
    al = cs_alignment(v_cs, o_h, v_nn, o_nn)
    assert np.allclose(al.T[:3, :3] @ o_h + al.T[:3, 3], o_nn)
    assert line_angle(al.R @ v_cs, v_nn) < 1e-9
    assert np.isclose(np.degrees(al.alpha), np.degrees(np.arcsin(v_cs[2])))
    assert np.isclose(np.linalg.det(al.R), 1.0) and abs(al.axis[2]) < 1e-12
    assert abs(al.theta) <= np.pi / 2 + 1e-12  # the smaller of θ and θ + π


def test_theta_or_theta_plus_pi_whichever_is_smaller():
    """v_CS has no sign: a CS pointing opposite to v_nn needs no half turn."""
    al = cs_alignment([-1, 0, 0], np.zeros(3), [1, 0, 0], np.zeros(3))
    assert np.isclose(al.theta, 0.0) and not al.flipped
    al = cs_alignment([1, 0, 0], np.zeros(3), [np.cos(2.5), np.sin(2.5), 0], np.zeros(3))
    assert np.isclose(al.theta, 2.5 - np.pi) and al.flipped


def test_alpha_is_given_up_when_no_rotation_with_it_is_feasible():
    """§1.4.2: when both rotations are not feasible, keep θ and give up α."""
    v_cs = unit([0.8, 0.2, -0.5])
    v_nn = unit([0.0, 1.0, 0.0])
    no_tilt = lambda T: abs(T[2, 2] - 1.0) < 1e-9  # e.g. the arm cannot tilt the hand
    al = cs_alignment(v_cs, np.zeros(3), v_nn, np.ones(3), feasible=no_tilt)
    assert al.alpha_dropped and al.alpha == 0.0
    proj = (al.R @ v_cs)[:2]
    assert line_angle(np.append(proj, 0), v_nn) < 1e-9
    with pytest.raises(SoftlabError, match="no feasible"):
        cs_alignment(v_cs, np.zeros(3), v_nn, np.ones(3), feasible=lambda T: False)


def test_frame_of_the_feasibility_order_prefers_theta_pi_before_dropping_alpha():
    v_cs = unit([1.0, 0.0, -0.4])
    seen = []
    def refuse_first(T):
        seen.append(T.copy())
        return len(seen) > 1
    al = cs_alignment(v_cs, np.zeros(3), [1, 0, 0], np.zeros(3), feasible=refuse_first)
    assert not al.alpha_dropped and al.flipped


def test_vertical_cs_is_tilted_onto_the_grasp_line():
    al = cs_alignment([0, 0, 1], np.zeros(3), [0, 1, 0], np.zeros(3))
    assert line_angle(al.R @ np.array([0, 0, 1.0]), [0, 1, 0]) < 1e-9


@pytest.mark.parametrize("eps", [3e-9, 1e-8, 1e-5])  # below 1e-9 the CS counts as vertical
def test_alpha_is_accurate_for_a_nearly_vertical_cs(eps):
    """v_CS tilted ε from the vertical, built exactly: α = π/2 − ε to rounding of π/2, and the
    tilted CS lies in the table plane. asin(v_z) reads π/2 below ε ≈ 1.5e-8 and leaves the CS
    ε out of the plane."""
    v_cs = np.array([np.sin(eps), 0.0, np.cos(eps)])
    al = cs_alignment(v_cs, np.zeros(3), [0, 1, 0], np.zeros(3))
    assert np.pi / 2 - al.alpha == pytest.approx(eps, rel=1e-5, abs=0)
    assert abs((al.R @ v_cs)[2]) < 1e-3 * eps
    assert line_angle(al.R @ v_cs, [0, 1, 0]) < 1e-9


def test_s_alignment_rotates_the_middle_finger_parallel_to_the_grasp():
    x_hand = unit([np.cos(0.3), np.sin(0.3), -0.2])
    al = s_alignment(x_hand, np.array([0.1, 0, 0]), [0, 1, 0], np.array([0.4, 0.4, 0]))
    assert abs(al.alpha) == 0 and np.allclose(al.R[2], [0, 0, 1])
    h = (al.R @ x_hand)[:2]
    assert abs(h[0]) < 1e-9
    assert np.allclose(al.T[:3, :3] @ [0.1, 0, 0] + al.T[:3, 3], [0.4, 0.4, 0])


def test_rotation_is_rodrigues():
    assert np.allclose(rotation([0, 0, 1], np.pi / 2) @ [1, 0, 0], [0, 1, 0])
