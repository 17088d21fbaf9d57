"""Rotation vectors of rotation matrices (the plate orientation and the box's angle to target, ch. 4)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from softlab_plugins.methods.cooperative_grasp.rotations import rotation_angle, rotvec, rotvec9


def exact_rotation(axis, theta):
    """Rodrigues with 1 − cos θ as 2 sin²(θ/2): correctly rounded entries also for a tiny θ."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(theta) * K + 2 * math.sin(theta / 2) ** 2 * (K @ K)


@pytest.mark.parametrize("theta", [1e-12, 1e-8, 1e-4, 1.0, 2.0, math.pi - 1e-4, math.pi - 1e-7, math.pi])
@pytest.mark.parametrize("axis", [[0, 0, 1], [1, 0, 0], [0.3, -0.5, 0.8]])
def test_rotvec_is_accurate_at_every_angle(theta, axis):
    """Near π the acos-of-trace formula with axis (R − Rᵀ)/(2 sin θ) loses the axis; at π it gives 0."""
    R = exact_rotation(axis, theta)
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    r = rotvec(R)
    assert rotation_angle(R) == pytest.approx(theta, rel=1e-6, abs=0)
    if theta < math.pi:
        assert np.allclose(r, theta * k, rtol=1e-6, atol=1e-9 * theta)
    else:  # a half turn about k is one about −k
        assert min(np.linalg.norm(r - theta * k), np.linalg.norm(r + theta * k)) < 1e-9


def test_rotvec_of_the_identity_is_zero():
    assert rotvec9(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0) == (0.0, 0.0, 0.0)


def test_rotvec_agrees_with_scipy_on_random_rotations():
    rng = np.random.default_rng(4)
    for R in Rotation.random(200, random_state=rng).as_matrix():
        np.testing.assert_allclose(rotvec(R), Rotation.from_matrix(R).as_rotvec(), atol=1e-10)
        assert np.linalg.norm(rotvec(R)) <= math.pi + 1e-12
