"""Kinematics of the paradigmatic hand: golden values of the published SynGrasp table, numpy vs pytorch-kinematics."""

from pathlib import Path

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.hands.human_hand import kinematics as k

ROOT = Path(__file__).resolve().parents[2]


def test_fingertips_at_zero_match_published_table():
    """Fingertips at q = 0 (facts: SynGrasp SGparadigmatic): thumb (-37,95,0) … little (24,135,0) mm."""
    expected = {
        "thumb": (-37, 95, 0),
        "index": (-24, 155, 0),
        "middle": (-8, 165, 0),
        "ring": (8, 155, 0),
        "little": (24, 135, 0),
    }
    for finger, xyz in expected.items():
        np.testing.assert_allclose(k.fingertip(finger, np.zeros(4)) * 1e3, xyz, atol=1e-9)


def test_index_tip_jacobian_singular_values_golden():
    """Index tip Jacobian at q = [0.1, 0.5, 0.5, 0.5]: σ = [88.1892, 49.7407, 13.9388] mm/rad (facts)."""
    J = k.tip_jacobian("index", [0.1, 0.5, 0.5, 0.5]) * 1e3
    np.testing.assert_allclose(np.linalg.svd(J, compute_uv=False), [88.1892, 49.7407, 13.9388], atol=5e-4)


@pytest.mark.parametrize("finger", k.FINGERS)
def test_jacobian_matches_finite_differences(finger):
    """The geometric Jacobian equals central differences of the forward kinematics (independent check)."""
    rng = np.random.default_rng(3)
    q = rng.uniform(-0.5, 1.2, 4)
    J = k.tip_jacobian(finger, q)
    h = 1e-6
    fd = np.stack([(k.fingertip(finger, q + h * e) - k.fingertip(finger, q - h * e)) / (2 * h) for e in np.eye(4)], -1)
    np.testing.assert_allclose(J, fd, atol=1e-8)


def test_batched_numpy_equals_single_and_lean_fk():
    rng = np.random.default_rng(4)
    q = rng.uniform(-1, 1.5, (7, 4))
    s = rng.uniform(0.8, 1.2, 7)
    for finger in k.FINGERS:
        frames = k.finger_frames(finger, q, s)
        for i in range(7):
            np.testing.assert_allclose(frames[i], k.finger_frames(finger, q[i], s[i]), atol=1e-15)
        o, z = k.finger_origins_axes(finger, q, s)
        np.testing.assert_allclose(o, frames[..., :3, 3], atol=1e-15)
        np.testing.assert_allclose(z, frames[..., :3, 2], atol=1e-15)


def test_scale_scales_positions_about_the_hand_origin():
    q = np.array([0.2, 0.4, 0.6, 0.3])
    np.testing.assert_allclose(k.fingertip("middle", q, 1.3), 1.3 * k.fingertip("middle", q), atol=1e-15)


def test_urdf_file_is_the_generated_one():
    text = (ROOT / "devices" / "hands" / "human_hand.urdf").read_text(encoding="utf-8")
    assert text == k.urdf_text()
    assert text.count('type="revolute"') == 20


def test_pytorch_kinematics_agrees_with_numpy():
    """FK and contact-point Jacobians from pytorch-kinematics on the URDF equal the numpy DH code."""
    torch = pytest.importorskip("torch")
    pk = pytest.importorskip("pytorch_kinematics")
    chain = pk.build_chain_from_urdf((ROOT / "devices" / "hands" / "human_hand.urdf").read_text())
    rng = np.random.default_rng(5)
    q = rng.uniform(-0.8, 1.5, (16, 4))
    for finger in k.FINGERS:
        tip = pk.SerialChain(chain, f"{finger}_tip", "palm").to(dtype=torch.float64)
        T = tip.forward_kinematics(torch.tensor(q)).get_matrix().numpy()
        np.testing.assert_allclose(T, k.finger_frames(finger, q)[:, 4], atol=1e-7)
        l4 = pk.SerialChain(chain, f"{finger}_l4", "palm").to(dtype=torch.float64)
        a4 = k.DH[finger][3, 1]
        loc = torch.tensor([[0.3 * a4, 0.0, 0.0]], dtype=torch.float64).expand(16, 3)
        Jt = l4.jacobian(torch.tensor(q), locations=loc).numpy()
        frames = k.finger_frames(finger, q)
        Jn = k.point_jacobian(frames, k.link_point(frames, 4, 0.3), 4)
        np.testing.assert_allclose(Jt, Jn, atol=1e-8)


def test_bad_inputs_are_softlab_errors():
    with pytest.raises(SoftlabError, match="unknown finger"):
        k.fingertip("indx", np.zeros(4))
    with pytest.raises(SoftlabError, match="4 joint angles"):
        k.fingertip("index", np.zeros(3))
    with pytest.raises(SoftlabError, match="20 joint angles"):
        k.hand_fingertips(np.zeros(12))
