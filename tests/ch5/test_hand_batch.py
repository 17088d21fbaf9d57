"""Batched FingerPen manipulability: fast numpy, generic numpy and pytorch-kinematics agree with single postures."""

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.hands.human_hand import batch, manipulability, posture


@pytest.fixture(scope="module")
def sample():
    return batch.sample_postures(64, posture.COMFORT_Q, joint_sd=0.1, scale_sd=0.1, seed=1, per_finger=True)


def test_fast_equals_generic(sample):
    q, s = sample
    a = batch.fingerpen_batch(q, s, tilt=0.2, ellipsoid=True)
    b = batch.fingerpen_batch(q, s, tilt=0.2, method="generic", ellipsoid=True)
    for key in a:
        np.testing.assert_allclose(a[key], b[key], atol=1e-12, err_msg=key)


def test_batch_element_equals_single_analysis(sample):
    q, _ = sample
    res = batch.fingerpen_batch(q, 1.0)
    for i in (0, 17, 63):
        rep = manipulability.analyze("fingerpen", q=q[i])
        np.testing.assert_allclose(res["section_semi_axes"][i], rep["section"]["semi_axes"], rtol=1e-10)
        np.testing.assert_allclose(res["projection_area"][i], rep["projection"]["area"], rtol=1e-10)


def test_torch_path_agrees(sample):
    pytest.importorskip("pytorch_kinematics")
    q, s = sample
    a = batch.fingerpen_batch(q, s)
    t = batch.fingerpen_batch_torch(q, s)
    np.testing.assert_allclose(t["Jeq"], a["Jeq"], atol=1e-9)
    np.testing.assert_allclose(t["section_semi_axes"], a["section_semi_axes"], rtol=1e-6)


def test_freefinger_batch_golden():
    """Batched FreeFinger ellipsoid through J_i: the facts' golden index configuration, σ in mm/rad."""
    q = np.tile([0.1, 0.5, 0.5, 0.5], (3, 1))
    res = batch.freefinger_batch(q)
    sv = np.linalg.svd(res["Ji"] * 1e3, compute_uv=False)
    np.testing.assert_allclose(sv, np.tile([88.1892, 49.7407, 13.9388], (3, 1)), atol=5e-4)


def test_sampling_is_seeded_and_checked():
    a = batch.sample_postures(5, np.zeros(12), seed=3)
    b = batch.sample_postures(5, np.zeros(12), seed=3)
    np.testing.assert_array_equal(a[0], b[0])
    with pytest.raises(SoftlabError):
        batch.sample_postures(0, np.zeros(12))
    with pytest.raises(SoftlabError):
        batch.fingerpen_batch(np.zeros((2, 12)), method="gpu")


def test_chunked_fast_path_equals_one_block(sample, monkeypatch):
    """Chunks are put back in order. Not bit for bit: BLAS may round a block of 10 matrices differently
    from one of 64 (kernels chosen by size and memory alignment); a misplaced chunk is off by O(1)."""
    q, s = sample
    whole = batch.fingerpen_batch(q, s)
    monkeypatch.setattr(batch, "CHUNK", 10)
    parts = batch.fingerpen_batch(q, s)
    for key in whole:
        scale = np.abs(whole[key]).max()
        np.testing.assert_allclose(parts[key], whole[key], rtol=1e-10, atol=1e-12 * scale, err_msg=key)


def test_torch_point_jacobians_every_finger():
    """pytorch-kinematics Jacobians through the plugin's batch API equal the numpy geometric Jacobians."""
    pytest.importorskip("pytorch_kinematics")
    from softlab_plugins.hands.human_hand import kinematics

    q = np.random.default_rng(9).uniform(-0.5, 1.4, (8, 4))
    for finger in kinematics.FINGERS:
        Jt = batch.point_jacobians_torch(finger, q, 0.75).numpy()
        frames = kinematics.finger_frames(finger, q)
        Jn = kinematics.point_jacobian(frames, kinematics.link_point(frames, 4, 0.75), 4)
        np.testing.assert_allclose(Jt, Jn, atol=1e-8)
    golden = batch.point_jacobians_torch("index", [0.1, 0.5, 0.5, 0.5]).numpy()[0, :3] * 1e3
    np.testing.assert_allclose(np.linalg.svd(golden, compute_uv=False), [88.1892, 49.7407, 13.9388], atol=5e-4)
