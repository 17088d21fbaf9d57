"""Arm kinematics (softlab_plugins.arms.chain): the data files, FK numpy vs pytorch-kinematics, the iiwa's DH, IK.

Tolerances, with their reasons: numpy and pytorch-kinematics agree to 1e-6 m
(pytorch-kinematics builds its chain in float32 before the move to float64,
so the body offsets carry float32 rounding, ~1e-7 m over the arm); the DH
cross-check is exact arithmetic on the same rotations (1e-9 m); IK converges
to 1e-5 m / 1e-4 rad by its own criterion (checked at 2e-5 m / 2e-4 rad).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from softlab.errors import DeviceFault, SoftlabError
from softlab_plugins.arms.chain import (
    ARMS, Chain, base_transform, load_spec, mat_to_quat, parse_spec, quat_to_mat, rotvec, transform, urdf_path,
    urdf_text,
)

ARM_NAMES = sorted(ARMS)


def random_q(chain: Chain, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(chain.lower, chain.upper, (n, chain.n))


@pytest.mark.parametrize("arm", ARM_NAMES)
def test_committed_urdf_is_generated_from_the_data_file(arm):
    assert urdf_path(arm).read_text(encoding="utf-8") == urdf_text(load_spec(arm))


def test_data_files_hold_the_published_numbers():
    iiwa, sawyer = load_spec("lbr_iiwa14"), load_spec("sawyer")
    assert len(iiwa.joints) == len(sawyer.joints) == 7
    np.testing.assert_allclose(iiwa.upper, [2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944, 3.05433])
    np.testing.assert_allclose(sawyer.lower[1], -3.8095)
    np.testing.assert_allclose(sawyer.upper[1], 2.2736)
    np.testing.assert_allclose(sawyer.home, [0, -1.18, 0, 2.18, 0, 0.57, 3.3161])
    assert "mujoco_menagerie" in iiwa.source and "mujoco_menagerie" in sawyer.source


@pytest.mark.parametrize("arm", ARM_NAMES)
def test_numpy_fk_matches_pytorch_kinematics_on_random_configurations(arm):
    chain = Chain(load_spec(arm), base_transform([-0.6, 0.1, 0.02], 0.7), transform([0, 0, 0.05], [0.9, 0.1, 0, 0.4]))
    q = random_q(chain, 1000, seed=12)
    batch = chain.fk_batch(q)
    single = np.array([chain.fk(x) for x in q])
    assert np.abs(batch[:, :3, 3] - single[:, :3, 3]).max() < 1e-6
    assert np.abs(batch[:, :3, :3] - single[:, :3, :3]).max() < 1e-6


def dh_fk(q, d, alpha):
    """Standard DH (a = 0): T_i = Rz(θ_i) Tz(d_i) Rx(α_i)."""
    T = np.eye(4)
    for th, di, al in zip(q, d, alpha):
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        T = T @ np.array([[ct, -st * ca, st * sa, 0], [st, ct * ca, -ct * sa, 0], [0, sa, ca, di], [0, 0, 0, 1]])
    return T


def test_iiwa_matches_its_equivalent_dh():
    chain = Chain(load_spec("lbr_iiwa14"))
    d = [0.36, 0, 0.42, 0, 0.40, 0, 0.126]
    alpha = [-math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, math.pi / 2, 0]
    for q in random_q(chain, 200, seed=3):
        T, D = chain.fk(q), dh_fk(q, d, alpha)
        assert np.abs(T[:3, 3] - D[:3, 3]).max() < 1e-9  # same flange point ...
        assert np.abs(T[:3, :3] - D[:3, :3]).max() < 1e-9  # ... and the flange frame is DH frame 7


@pytest.mark.parametrize("arm", ARM_NAMES)
def test_jacobian_matches_central_differences_and_pytorch_kinematics(arm):
    import torch

    from softlab_plugins.arms.chain import _torch_chain

    chain = Chain(load_spec(arm))
    eps = 1e-6
    for q in random_q(chain, 20, seed=5):
        J, _ = chain.jacobian(q)
        num = np.empty_like(J)
        for i in range(chain.n):
            dq = np.zeros(chain.n)
            dq[i] = eps
            Tp, Tm = chain.fk(q + dq), chain.fk(q - dq)
            num[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
            num[3:, i] = rotvec(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * eps)
        assert np.abs(J - num).max() < 1e-6  # central differences: error ~eps² plus rounding/eps ~1e-10
        Jt = _torch_chain(urdf_text(chain.spec), chain.spec.flange_link).jacobian(torch.as_tensor(q[None])).numpy()[0]
        assert np.abs(J - Jt).max() < 1e-6  # float32-built offsets, as in the FK check


def test_quaternion_round_trip():
    rng = np.random.default_rng(9)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        back = mat_to_quat(quat_to_mat(q))
        assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-12


@pytest.mark.parametrize("arm", ARM_NAMES)
def test_ik_recovers_poses_of_random_configurations(arm):
    chain = Chain(load_spec(arm), base_transform([-0.6, 0, 0], 0.0))
    solved = 0
    for q in random_q(chain, 60, seed=21):
        T = chain.fk(q)
        sol, why = chain.ik(T)
        if sol is None:
            assert "found no joint configuration" in why
            continue
        solved += 1
        assert chain.within_limits(sol)
        e = Chain.error(chain.fk(sol), T)
        assert np.linalg.norm(e[:3]) < 2e-5 and np.linalg.norm(e[3:]) < 2e-4
    assert solved >= 50  # a local solver with 10 starts: the odd configuration near a limit may be missed


def test_unreachable_poses_give_reasons_and_nan_is_refused():
    chain = Chain(load_spec("sawyer"), base_transform([-0.6, 0, 0], 0.0))
    down = [0, 0, 1, 0]
    assert chain.reachable([0.0, 0.0, 0.3], down) is None
    assert "found no joint configuration" in chain.reachable([0.45, 0.0, 0.0], down)  # inside the bound, too far down
    assert "beyond the arm" in chain.reachable([1.5, 0.0, 0.3], down)
    assert "5 m" in chain.reachable([9.0, 0.0, 0.3], down)
    with pytest.raises(DeviceFault, match="not finite"):
        chain.reachable([float("nan"), 0, 0.3], down)
    with pytest.raises(DeviceFault, match="unit quaternion"):
        chain.reachable([0, 0, 0.3], [0, 0, 0, 0])
    with pytest.raises(DeviceFault, match="3 numbers"):
        chain.reachable([0, 0], down)


@pytest.mark.parametrize("old, new, message, key", [
    ("home: [0, 0.785398, 0, -1.5708, 0, 0, 0]", "home: [0, 0.785398, 0, -1.5708, 0, 0, 9]", "inside the joint limits", "home"),
    ("lower: -2.0944, upper: 2.0944}", "lower: .nan, upper: 2.0944}", "finite", "joints[1].lower"),
    ("axis: [0, 0, 1], lower: -2.96706", "axis: [0, 1, 0], lower: -2.96706", "local z", "joints[0].axis"),
    ("quat: [0, 0, 1, 1]", "quat: [0, 0, 0, 0]", "must not be zero", "joints[1].quat"),
    ("pos: [0, 0, 0.1575]", "pos: [0, 0.1575]", "3 numbers", "joints[0].pos"),
    ("format: 1", "format: 2", "format: 1", "format"),
])
def test_a_bad_data_file_is_one_error_with_file_line_and_key(old, new, message, key):
    from softlab_plugins.arms.chain import DATA_DIR

    text = (DATA_DIR / "lbr_iiwa14.yaml").read_text(encoding="utf-8")
    assert old in text
    with pytest.raises(SoftlabError) as exc:
        parse_spec(text.replace(old, new, 1), "devices/arms/lbr_iiwa14.yaml")
    msg = str(exc.value)
    assert message in msg and f"({key})" in msg
    assert exc.value.where.file == "devices/arms/lbr_iiwa14.yaml" and exc.value.where.line is not None


def test_unknown_arm_is_a_clear_error():
    with pytest.raises(SoftlabError, match="no arm data for 'sawyr'"):
        load_spec("sawyr")


@pytest.mark.parametrize("arm", ARM_NAMES)
def test_the_reach_bound_holds_for_every_configuration_and_answers_far_poses_at_once(arm):
    chain = Chain(load_spec(arm), base_transform([-0.6, 0.2, 0.1], 1.0), transform([0.0, 0.05, 0.1]))
    from softlab_plugins.arms.chain import MAX_REACH_M

    shoulder = (chain.base @ chain.spec.joints[0].offset)[:3, 3]
    P = chain.fk_batch(random_q(chain, 2000, seed=4))[:, :3, 3]
    assert np.linalg.norm(P - shoulder, axis=1).max() <= chain.reach
    assert chain.reach < MAX_REACH_M
    far = shoulder + [chain.reach + 0.01, 0.0, 0.0]
    assert "beyond the arm's" in chain.reachable(far, [1, 0, 0, 0])
