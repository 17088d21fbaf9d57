"""Velocity ellipsoids (Eqs. 5.4, 5.5), their writing-plane sections and projections."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from softlab.errors import SoftlabError
from softlab_plugins.hands.human_hand import manipulability as m
from softlab_plugins.hands.human_hand import posture


def _random_A(seed=0):
    J = np.random.default_rng(seed).normal(size=(3, 5))
    return J, J @ J.T


def test_ellipsoid_semi_axes_are_singular_values():
    """Semi-axes = √eig(J Jᵀ) = singular values of J (the thesis's "eigenvalues" are their squares)."""
    J, A = _random_A()
    semi, V = m.ellipsoid(A)
    np.testing.assert_allclose(semi, np.linalg.svd(J, compute_uv=False))
    np.testing.assert_allclose(V.T @ V, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(A @ V, V * semi**2, atol=1e-12)


def test_freefinger_golden_semi_axes():
    """FreeFinger at q = [0.1, 0.5, 0.5, 0.5]: semi-axes = [88.1892, 49.7407, 13.9388] mm/s per rad/s (facts)."""
    rep = m.analyze("freefinger", q=[0.1, 0.5, 0.5, 0.5])
    np.testing.assert_allclose(np.array(rep["ellipsoid"]["semi_axes"]) * 1e3, [88.1892, 49.7407, 13.9388], atol=5e-4)


def test_section_rays_lie_on_the_ellipsoid():
    """Every point of the section ellipse satisfies vᵀA⁻¹v = 1 (it is the intersection)."""
    _, A = _random_A(1)
    P, _ = posture.writing_plane(0.3)
    e = m.ellipse(m.plane_section(A, P))
    t = np.linspace(0, 2 * np.pi, 50)
    u = e["directions"] @ np.stack([e["semi_axes"][0] * np.cos(t), e["semi_axes"][1] * np.sin(t)])
    v = P @ u
    np.testing.assert_allclose(np.einsum("in,ij,jn->n", v, np.linalg.inv(A), v), 1.0, atol=1e-10)


def test_projection_support_function_equals_joint_space_maximum():
    """The projection's support in direction e is max over |q̇| = 1 of eᵀPᵀJq̇ = |JᵀPe| (independent of A)."""
    J, A = _random_A(2)
    P, _ = posture.writing_plane(-0.4)
    e = m.ellipse(m.plane_projection(A, P))
    a, b = e["semi_axes"]
    D = e["directions"]
    for ang in np.linspace(0, np.pi, 7):
        d = np.array([np.cos(ang), np.sin(ang)])
        local = D.T @ d
        support = np.hypot(a * local[0], b * local[1])
        assert support == pytest.approx(np.linalg.norm(J.T @ P @ d), rel=1e-12)


def test_section_inside_projection_and_closed_form_matches_eigh():
    _, A = _random_A(3)
    P, _ = posture.writing_plane(0.0)
    S, Pr = m.plane_section(A, P), m.plane_projection(A, P)
    for M in (S, Pr):
        e = m.ellipse(M)
        np.testing.assert_allclose(e["semi_axes"] ** 2, np.linalg.eigvalsh(M)[::-1], rtol=1e-12)
    for ang in np.linspace(0, np.pi, 9):
        d = np.array([np.cos(ang), np.sin(ang)])
        assert m.ray_length(S, d) <= m.ray_length(Pr, d) * (1 + 1e-12)


def test_writing_plane_ellipse_contract():
    """The function the virtual writer uses: semi-axes descending, orthonormal directions, area = π a b."""
    for p in m.POSTURES:
        e = m.writing_plane_ellipse(p)
        assert set(e) == {"semi_axes", "directions", "area"}
        a, b = e["semi_axes"]
        assert a >= b > 0
        D = np.array(e["directions"])
        np.testing.assert_allclose(D @ D.T, np.eye(2), atol=1e-12)
        assert e["area"] == pytest.approx(np.pi * a * b)
    with pytest.raises(SoftlabError):
        m.writing_plane_ellipse("pen")
    with pytest.raises(SoftlabError):
        m.writing_plane_ellipse("fingerpen", kind="shadow")


def test_thesis_reading_of_fig_5_3c_with_the_section():
    """§5.3.3: on the writing plane FingerPen is faster longitudinally, FreeFinger transversally.

    Not a tuned number: a qualitative check of the section under softlab's
    assumed plane (parallel to the palm) and postures (docs/ch5_hand_model.md).
    """
    fp = m.analyze("fingerpen")["section"]
    ff = m.analyze("freefinger")["section"]
    assert fp["ray_longitudinal"] > fp["ray_transverse"]
    assert ff["ray_transverse"] > ff["ray_longitudinal"]


def test_rigid_model_is_flat_and_reported_degenerate():
    """Rigid contacts with a non-rotating object (3×12 G): the index DP may not rotate, so tip motion is planar."""
    rep = m.analyze("fingerpen", model="rigid")
    semi = rep["ellipsoid"]["semi_axes"]
    assert semi[2] < 1e-6 * semi[0]
    assert rep["section"] is None


def test_unknown_posture_and_model():
    with pytest.raises(SoftlabError, match="unknown posture"):
        m.analyze("fingerpn")
    with pytest.raises(SoftlabError, match="unknown FingerPen model"):
        m.analyze("fingerpen", model="soft")


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-6, 1.0), st.floats(1e-6, 1.0), st.floats(-np.pi, np.pi))
def test_closed_form_ellipse_recovers_axes_and_angle(a, b, theta):
    """Build M = R diag(a², b²) Rᵀ and read back the semi-axes and the major axis (up to sign)."""
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    M = R @ np.diag([a * a, b * b]) @ R.T
    e = m.ellipse(M)
    assert e["semi_axes"][0] == pytest.approx(max(a, b), rel=1e-6, abs=1e-12)
    assert e["semi_axes"][1] == pytest.approx(min(a, b), rel=1e-5, abs=1e-9)
    if abs(a - b) > 1e-3 * max(a, b):
        major = R[:, 0] if a > b else R[:, 1]
        assert abs(major @ e["directions"][:, 0]) == pytest.approx(1.0, abs=1e-6)


def test_freefinger_major_axis_cannot_be_transverse_within_the_abduction_range():
    """Derived (docs, "Ellipsoid axes and Figs. 5.3a/b"): the abduction axis is the palm normal and the
    three flexion axes are normal to the finger's plane, so J Jᵀ splits into the finger-plane block and
    the axis normal to that plane, whose semi-axis is ρ, the tip's distance from the abduction axis.
    The plane block's largest semi-axis is at least the MCP-flexion column's length ≥ ρ, so the major
    axis lies in the finger plane: its transverse (hand x) component is at most |sin(abduction)|."""
    from softlab_plugins.hands.human_hand import kinematics

    rng = np.random.default_rng(53)
    lim = kinematics.JOINT_LIMITS["index"]
    for _ in range(200):
        q = rng.uniform(lim[:, 0], lim[:, 1])
        rep = m.analyze("freefinger", q=q)
        semi = np.array(rep["ellipsoid"]["semi_axes"])
        major = np.array(rep["ellipsoid"]["directions"][0])
        normal = np.array([np.cos(q[0]), np.sin(q[0]), 0.0])  # hand x turned by the abduction about z
        mcp = kinematics.finger_frames("index", q)[1, :3, 3]
        tip = kinematics.fingertip("index", q)
        rho = np.linalg.norm((tip - mcp)[:2])
        J = posture.freefinger_jacobian(q)
        assert np.linalg.norm(normal @ J) == pytest.approx(rho, rel=1e-9)  # only abduction moves the tip along it
        assert abs(major @ normal) < 1e-6  # the major axis lies in the finger plane
        assert abs(major[0]) <= abs(np.sin(q[0])) + 1e-9
        assert semi[0] >= rho * (1 - 1e-9)
