"""The FingerPen search's batched finite-difference Jacobian: scipy's steps, one kinematics call per Jacobian."""

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.hands.human_hand import kinematics, posture


@pytest.mark.parametrize("scale, tilt", [(1.0, 0.0), (0.8, 0.3)])
def test_batched_jacobian_finds_the_posture_scipy_finds(scale, tilt):
    a = posture.solve_fingerpen(scale, tilt, starts=2, jac="2-point")
    b = posture.solve_fingerpen(scale, tilt, starts=2, jac="batched")
    np.testing.assert_allclose(b.q, a.q, atol=1e-9)
    assert b.cost == pytest.approx(a.cost, rel=1e-9)
    assert b.success == a.success


def test_forward_difference_matches_scipy_approx_derivative_inside_and_at_bounds():
    from scipy.optimize._numdiff import approx_derivative

    lo = np.concatenate([kinematics.JOINT_LIMITS[f][:, 0] for f in posture.FP_FINGERS])
    hi = np.concatenate([kinematics.JOINT_LIMITS[f][:, 1] for f in posture.FP_FINGERS])
    _, n = posture.writing_plane(0.0)

    def fun(q):
        contact, below, _ = posture._pinch_residuals(q, 1.0, n)
        return np.concatenate([contact, below], axis=-1) * 1e3

    jac = posture._forward_difference(fun, lo, hi)
    rng = np.random.default_rng(5)
    x = np.clip(posture.COMFORT_Q + rng.normal(0.0, 0.3, 12), lo, hi)
    x[3] = hi[3]  # a joint at its upper limit: the step must turn back into the bounds
    ref = approx_derivative(fun, x, method="2-point", bounds=(lo, hi))
    np.testing.assert_allclose(jac(x), ref, rtol=1e-6, atol=1e-6)


def test_batched_search_calls_the_kinematics_far_fewer_times(monkeypatch):
    calls = {"n": 0}
    real = kinematics.finger_frames

    def counting(*a, **k):
        calls["n"] += 1
        return real(*a, **k)

    monkeypatch.setattr(kinematics, "finger_frames", counting)
    posture.solve_fingerpen(starts=1, jac="2-point")
    slow, calls["n"] = calls["n"], 0
    posture.solve_fingerpen(starts=1, jac="batched")
    assert calls["n"] * 4 < slow


def test_unknown_jacobian_is_an_error():
    with pytest.raises(SoftlabError, match="jac"):
        posture.solve_fingerpen(jac="3-point")
