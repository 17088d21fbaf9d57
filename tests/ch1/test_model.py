"""Closure Signature model (thesis §1.1, Eqs. 1.1–1.3): motions with known answers."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from softlab.errors import SoftlabError
from softlab_plugins.methods.closure_signature.model import (
    canonical_sign, closure_signature, cs_evolution, fit_affine, fit_affine_eq13, line_angle, transform_frame,
)


def motion(r_in, A, b, n_frames=20):
    """Linear interpolation of an affine motion from r_in to A r_in + b."""
    r_fin = r_in @ A.T + b
    s = np.linspace(0, 1, n_frames)[:, None, None]
    return (1 - s) * r_in[None] + s * r_fin[None]


def spd(eigs, rot):
    Q = Rotation.from_rotvec(rot).as_matrix()
    return Q @ np.diag(eigs) @ Q.T


def test_affine_motion_gives_back_its_U():
    """Known answer: A = R U with chosen R and U; the CS is U's eigenvector of the smallest eigenvalue."""
    rng = np.random.default_rng(700)
    r_in = rng.normal(scale=0.05, size=(7, 3))
    U = spd([0.4, 0.9, 1.1], [0.3, -0.2, 0.5])
    R = Rotation.from_rotvec([0.1, 0.4, -0.3]).as_matrix()
    cs = closure_signature(motion(r_in, R @ U, np.array([0.01, -0.02, 0.03])))
    assert np.allclose(cs.U, U, atol=1e-10)
    assert np.allclose(cs.R, R, atol=1e-10)
    assert np.allclose(cs.eigenvalues, [0.4, 0.9, 1.1])
    w, V = np.linalg.eigh(U)
    assert line_angle(cs.v_cs, V[:, 0]) < 1e-8
    assert cs.residual_rms < 1e-9 and not cs.planar  # m: an exact motion, data at 5 cm scale


def test_rigid_motion_gives_identity():
    rng = np.random.default_rng(701)
    r_in = rng.normal(scale=0.05, size=(5, 3))
    R = Rotation.from_rotvec([0.5, -0.1, 0.2]).as_matrix()
    cs = closure_signature(motion(r_in, R, np.array([0.1, 0.0, -0.05])))
    assert np.allclose(cs.U, np.eye(3), atol=1e-10)
    assert np.allclose(cs.eigenvalues, 1.0)


def test_eq13_reference_agrees_with_fast_fit_on_noisy_points():
    """Eq. 1.3 with the pseudo-inverse of M (the thesis's formulation) equals the P X = F solve."""
    rng = np.random.default_rng(702)
    r_in = rng.normal(size=(9, 3))
    r_fin = r_in @ rng.normal(size=(3, 3)).T + rng.normal(size=(9, 3)) * 0.1
    assert np.allclose(fit_affine(r_in, r_fin), fit_affine_eq13(r_in, r_fin), atol=1e-10)


def test_order_of_points_does_not_matter():
    rng = np.random.default_rng(703)
    traj = rng.normal(scale=0.05, size=(30, 6, 3)).cumsum(axis=0)
    a = closure_signature(traj)
    perm = rng.permutation(6)
    b = closure_signature(traj[:, perm])
    assert np.allclose(a.v_cs, b.v_cs) and np.allclose(a.o_h, b.o_h) and np.allclose(a.eigenvalues, b.eigenvalues)


def test_rigid_change_of_frame_rotates_the_cs():
    rng = np.random.default_rng(704)
    traj = rng.normal(scale=0.05, size=(30, 6, 3)).cumsum(axis=0)
    Q = Rotation.from_rotvec([0.7, 0.2, -1.1]).as_matrix()
    c = np.array([0.3, -0.1, 0.2])
    a = closure_signature(traj)
    b = closure_signature(traj @ Q.T + c)
    H = np.eye(4); H[:3, :3] = Q; H[:3, 3] = c
    v, o = transform_frame(a, H)
    assert line_angle(b.v_cs, v) < 1e-8
    assert np.allclose(b.o_h, o)
    assert np.allclose(a.eigenvalues, b.eigenvalues)
    assert np.isclose(a.residual_rms, b.residual_rms)


def test_only_initial_and_final_frames_enter_the_fit_but_all_enter_o_h():
    """Eq. 1.1 maps r_in to r_fin; o_h is the mean of all samples (§1.1 Definition)."""
    rng = np.random.default_rng(705)
    r_in = rng.normal(scale=0.05, size=(5, 3))
    traj = motion(r_in, spd([0.5, 1, 1], [0, 0, 0]), np.zeros(3), 11)
    wiggled = traj.copy()
    wiggled[3:8] += 0.02
    a, b = closure_signature(traj), closure_signature(wiggled)
    assert np.allclose(a.T, b.T)
    assert np.allclose(b.o_h, wiggled.reshape(-1, 3).mean(axis=0))
    assert not np.allclose(a.o_h, b.o_h)


def test_window_selects_a_sub_motion():
    rng = np.random.default_rng(706)
    r_in = rng.normal(scale=0.05, size=(6, 3))
    first = motion(r_in, np.eye(3), np.array([0.1, 0, 0]), 10)  # a pure translation (pre-shape)
    U = spd([0.3, 1, 1], [0.2, 0.1, 0])
    second = motion(first[-1], U, np.zeros(3), 10)
    traj = np.concatenate([first, second[1:]])
    cs = closure_signature(traj, window=(9, len(traj) - 1))
    assert np.allclose(cs.U, U, atol=1e-10)
    assert np.allclose(cs.o_h, traj[9:].reshape(-1, 3).mean(axis=0))


def test_planar_fallback_on_planar_data():
    """Coplanar initial points: rank(M) < 12, so the 6-unknown planar transform is fitted."""
    rng = np.random.default_rng(707)
    p2 = rng.normal(scale=0.05, size=(5, 2))
    A2 = np.array([[0.6, 0.1], [0.1, 0.95]])
    Q = Rotation.from_rotvec([0.3, 0.5, 0.1]).as_matrix()
    def embed(p):
        return np.column_stack([p, np.zeros(len(p))]) @ Q.T
    traj = np.stack([embed(p2 + s * (p2 @ A2.T - p2)) for s in np.linspace(0, 1, 8)])
    cs = closure_signature(traj)
    assert cs.planar and cs.warnings
    w, V = np.linalg.eigh(A2)  # A2 symmetric positive: U = A2
    assert line_angle(cs.v_cs, Q @ np.append(V[:, 0], 0)) < 1e-8
    assert line_angle(cs.plane_normal, Q[:, 2]) < 1e-8
    assert np.isclose(cs.eigenvalues[0], w[0])
    assert cs.residual_rms < 1e-9  # m: an exact motion, data at 5 cm scale


def test_three_points_use_the_planar_fallback_and_two_fail():
    rng = np.random.default_rng(708)
    traj = rng.normal(scale=0.05, size=(10, 3, 3)).cumsum(axis=0)
    assert closure_signature(traj).planar
    with pytest.raises(SoftlabError, match="collinear or fewer than 3"):
        closure_signature(traj[:, :2])
    with pytest.raises(SoftlabError, match="rank"):
        closure_signature(traj, planar=False)


def test_nan_frames_are_an_error_naming_the_point():
    rng = np.random.default_rng(709)
    traj = rng.normal(size=(10, 4, 3))
    traj[4, 2, 1] = np.nan
    with pytest.raises(SoftlabError, match="point tip3"):
        closure_signature(traj, points=["a", "b", "tip3", "d"])
    assert closure_signature(traj, window=(5, 9)).n_frames == 5


@pytest.mark.parametrize("theta", [1e-12, 1e-9, 3e-8, 1e-6, 1e-3, 0.5])
def test_line_angle_is_accurate_near_zero(theta):
    """Lines a tiny angle apart, built exactly (the rotation by θ of x about z is (cos θ, sin θ, 0)):
    the angle comes back to a relative 1e-9. arccos(|u·v|) reads 0 below about 1.5e-8 rad."""
    u = np.array([1.0, 0.0, 0.0])
    v = np.array([np.cos(theta), np.sin(theta), 0.0])
    for a, b in ((u, v), (v, u), (u, -v), (2.5 * u, 1e-3 * v), (u[[2, 0, 1]], v[[2, 0, 1]])):
        assert line_angle(a, b) == pytest.approx(theta, rel=1e-9, abs=0)


@pytest.mark.parametrize("eps", [1e-12, 1e-6, 0.1])
def test_line_angle_is_accurate_near_a_right_angle_and_has_no_sign(eps):
    """Lines π/2 − ε apart: the angle is π/2 − ε within rounding of π/2 (it never exceeds π/2;
    a line through −v is the same line)."""
    u = np.array([0.0, 1.0, 0.0])
    for v in (np.array([np.cos(eps), np.sin(eps), 0.0]), np.array([-np.cos(eps), -np.sin(eps), 0.0])):
        assert line_angle(u, v) == pytest.approx(np.pi / 2 - eps, abs=4e-16)
    assert line_angle([1.0, 0.0, 0.0], [0.0, 0.0, -3.0]) == pytest.approx(np.pi / 2, abs=4e-16)


def test_line_angle_agrees_with_a_rotation_by_a_known_angle():
    """A general direction rotated by θ about an axis normal to it: the angle is θ (relative)."""
    rng = np.random.default_rng(711)
    for theta in (1e-10, 1e-7, 1e-4, 1.0):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        axis = np.cross(u, rng.normal(size=3))
        v = Rotation.from_rotvec(theta * axis / np.linalg.norm(axis)).apply(u)
        # rounding of the rotated vector is about 1e-16 absolute: 1e-5 relative at θ = 1e-10
        assert line_angle(u, v) == pytest.approx(theta, rel=1e-5, abs=0)


def test_sign_convention_largest_component_positive():
    """facts.md: report v_CS with its largest-magnitude component positive."""
    assert np.allclose(canonical_sign([-0.9, 0.1, 0.3]), [0.9, -0.1, -0.3])
    assert np.allclose(canonical_sign([0.1, -0.2, 0.05]), [-0.1, 0.2, -0.05])


def test_evolution_matches_per_window_fits():
    rng = np.random.default_rng(710)
    traj = rng.normal(scale=0.05, size=(12, 7, 3)).cumsum(axis=0)
    ev = cs_evolution(traj)
    for k in (1, 5, 11):
        cs = closure_signature(traj, window=(0, k))
        assert line_angle(ev["v_cs"][k - 1], cs.v_cs) < 1e-8
        assert np.allclose(ev["eigenvalues"][k - 1], cs.eigenvalues)
        assert np.allclose(ev["o_h"][k - 1], cs.o_h)


from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(rotvec=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
       shift=st.lists(st.floats(-1, 1), min_size=3, max_size=3),
       seed=st.integers(0, 2**16))
def test_property_frame_and_order_invariance(rotvec, shift, seed):
    """For any rigid change of frame and any order of points, v_CS rotates with the frame and
    the eigenvalues do not change (the CS is a property of the motion, §1.1)."""
    rng = np.random.default_rng(seed)
    traj = rng.normal(scale=0.05, size=(6, 5, 3)).cumsum(axis=0)
    Q = Rotation.from_rotvec(rotvec).as_matrix()
    perm = rng.permutation(5)
    a = closure_signature(traj)
    b = closure_signature((traj @ Q.T + shift)[:, perm])
    assert np.allclose(a.eigenvalues, b.eigenvalues, rtol=1e-7, atol=1e-9)
    gap = a.eigenvalues[1] - a.eigenvalues[0]
    if gap > 1e-6:  # the eigenvector is defined only when the smallest eigenvalue is simple
        assert line_angle(b.v_cs, Q @ a.v_cs) < 1e-5 / gap
    assert np.allclose(b.o_h, Q @ a.o_h + shift)
