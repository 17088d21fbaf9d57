"""Grasp matrix and contact models (facts: G̃, H, G = (H G̃ᵀ)ᵀ, J = H J̃) and the FingerPen J_eq (Eq. 5.1)."""

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.hands.human_hand import grasp, kinematics, posture


def test_grasp_matrix_maps_contact_forces_to_the_object_wrench():
    """G̃ λ̃ = [Σ f_i; Σ (c_i − o) × f_i + m_i] (rigid-body statics, independent of the matrix layout)."""
    rng = np.random.default_rng(0)
    c, o = rng.normal(size=(3, 3)), rng.normal(size=3)
    f, m = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    w = grasp.grasp_matrix_full(c, o) @ np.concatenate([f.ravel(), m.ravel()])
    np.testing.assert_allclose(w[:3], f.sum(0))
    np.testing.assert_allclose(w[3:], np.cross(c - o, f).sum(0) + m.sum(0))


def test_grasp_matrix_transpose_gives_contact_velocities():
    """G̃ᵀ [v; ω] = [v + ω × (c_i − o) …; ω …] (kinematic duality)."""
    rng = np.random.default_rng(1)
    c, o = rng.normal(size=(2, 3)), rng.normal(size=3)
    v, w = rng.normal(size=3), rng.normal(size=3)
    cv = grasp.grasp_matrix_full(c, o).T @ np.concatenate([v, w])
    np.testing.assert_allclose(cv[:6].reshape(2, 3), v + np.cross(w, c - o))
    np.testing.assert_allclose(cv[6:].reshape(2, 3), [w, w])


def test_selection_matrix_rows_per_model():
    n = np.array([[0.0, 0.0, 2.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    H = grasp.selection_matrix(["hf", "sf", "cc"], normals=n)
    assert H.shape == (3 + 4 + 6, 18)
    # the soft finger's extra row is its (unit) normal on its moment components
    sf_row = H[9]
    np.testing.assert_allclose(sf_row[9 + 3 : 9 + 6], [1.0, 0.0, 0.0])
    assert np.allclose(H @ H.T, np.eye(13))
    with pytest.raises(SoftlabError, match="contact normal"):
        grasp.selection_matrix(["sf"])
    with pytest.raises(SoftlabError, match="unknown contact model"):
        grasp.selection_matrix(["pf"])


def test_fingerpen_dimensions_and_least_squares_meaning():
    """§5.2.1: G 3×12, J 12×12, J_eq 3×12, and J_eq = pinv(Gᵀ) J (computed independently by SVD)."""
    q = posture.COMFORT_Q
    G, J, tip = posture.fingerpen_matrices(q)
    assert G.shape == (3, 12) and J.shape == (12, 12)
    Jeq = posture.fingerpen_jacobian(q)
    assert Jeq.shape == (3, 12)
    np.testing.assert_allclose(Jeq, np.linalg.pinv(G.T) @ J, atol=1e-12)
    np.testing.assert_allclose(tip, kinematics.fingertip("index", q[4:8]))


def test_translation_only_fingerpen_is_the_mean_of_contact_velocities():
    """With G = [I I I 0] the grasp matrix ignores contact locations: J_eq = (J_t | J_i | J_m)/3 (derived in the docs)."""
    q = posture.COMFORT_Q + 0.1
    frames = posture.fingerpen_frames(q)
    cols = []
    for f in posture.FP_FINGERS:
        p = kinematics.link_point(frames[f], 4, posture.FP_CONTACTS[f][1])
        cols.append(kinematics.point_jacobian(frames[f], p, 4)[:3])
    np.testing.assert_allclose(posture.fingerpen_jacobian(q), np.hstack(cols) / 3, atol=1e-15)


def test_twist_model_differs_from_translation_only():
    q = posture.COMFORT_Q
    a = posture.fingerpen_jacobian(q, object_dofs="translation")
    b = posture.fingerpen_jacobian(q, object_dofs="twist")
    assert b.shape == (3, 12)
    assert np.abs(a - b).max() > 1e-4


def test_rigid_model_of_a_single_complete_constraint_is_the_point_jacobian():
    """One CC contact at the object's reference point: the object moves with the link, so A = J Jᵀ."""
    frames = kinematics.finger_frames("index", [0.1, 0.4, 0.6, 0.3])
    p = kinematics.link_point(frames, 4, 0.5)
    Jp = kinematics.point_jacobian(frames, p, 4)
    G = grasp.grasp_matrix(p[None], p, ["cc"])
    J = grasp.selection_matrix(["cc"]) @ grasp.hand_jacobian_full([Jp], [slice(0, 4)], 4)
    A = grasp.rigid_velocity_matrix(G, J)
    np.testing.assert_allclose(A, Jp[:3] @ Jp[:3].T, atol=1e-12)


def test_translation_only_g_discards_the_complete_constraint_rotation_rows():
    """With G 3×12 the CC's moment columns of G are zero, so an HF index contact gives the same J_eq (docs)."""
    q = posture.COMFORT_Q
    frames = posture.fingerpen_frames(q)
    c = posture.fingerpen_contacts(frames)
    tip = frames["index"][4, :3, 3]
    jacs = [kinematics.point_jacobian(frames[f], c[i], 4) for i, f in enumerate(posture.FP_FINGERS)]
    Jfull = grasp.hand_jacobian_full(jacs, [slice(0, 4), slice(4, 8), slice(8, 12)], 12)
    out = []
    for models in (["hf", "cc", "hf"], ["hf", "hf", "hf"]):
        H = grasp.selection_matrix(models)
        G = (grasp.grasp_matrix_full(c, tip) @ H.T)[:3]
        out.append(grasp.equivalent_jacobian(G, H @ Jfull))
    np.testing.assert_allclose(out[0], out[1], atol=1e-15)
    np.testing.assert_allclose(out[0], posture.fingerpen_jacobian(q), atol=1e-15)


# -- the 'twist' model (full 6×12 G): a characteristic length makes its fit unit-free ------------------


def _random_grasp(rng):
    """A FingerPen-like grasp (HF, CC, HF) with random contacts (m) and hand Jacobian rows [v (m/rad); ω (1)]."""
    models = ["hf", "cc", "hf"]
    c = rng.normal(0.0, 0.02, (3, 3))
    o = rng.normal(0.0, 0.02, 3)
    G = grasp.grasp_matrix(c, o, models)
    J = rng.normal(0.0, 1.0, (12, 12))
    J[:9] *= 0.05  # velocity rows: m/rad, hand-sized levers
    return models, c, o, G, J


def test_twist_fit_is_invariant_to_the_length_unit():
    """Positions and L in mm give exactly 1000× the tip velocities of positions and L in m (up to rounding)."""
    rng = np.random.default_rng(20)
    models, c, o, G, J = _random_grasp(rng)
    L = 0.015
    Jm = grasp.equivalent_jacobian(G, J, grasp.twist_row_weights(models, L))[:3]
    Gmm = grasp.grasp_matrix(1e3 * c, 1e3 * o, models)
    Jmm = J.copy()
    Jmm[:9] *= 1e3
    Jmmeq = grasp.equivalent_jacobian(Gmm, Jmm, grasp.twist_row_weights(models, 1e3 * L))[:3]
    np.testing.assert_allclose(Jmmeq, 1e3 * Jm, rtol=1e-9, atol=1e-9 * np.abs(1e3 * Jm).max())
    # without the weight (every row 1 in its own unit) the two units disagree: what the fix removes
    bare_m = grasp.equivalent_jacobian(G, J)[:3]
    bare_mm = grasp.equivalent_jacobian(Gmm, Jmm)[:3]
    assert np.abs(bare_mm - 1e3 * bare_m).max() > 1e-3 * np.abs(1e3 * bare_m).max()


def test_fingerpen_twist_ellipse_is_invariant_to_the_length_unit():
    """The solved FingerPen with every length ×1000 (the hand in mm) and L ×1000: ellipses ×1000, same angles."""
    q = posture.fingerpen_posture().q
    from softlab_plugins.hands.human_hand import manipulability as m

    for L in (None, 0.005, 0.05):
        a = m.analyze("fingerpen", q=q, scale=1.0, model="twist", char_length=L)
        b = m.analyze("fingerpen", q=q, scale=1e3, model="twist", char_length=None if L is None else 1e3 * L)
        np.testing.assert_allclose(b["ellipsoid"]["semi_axes"], 1e3 * np.array(a["ellipsoid"]["semi_axes"]), rtol=1e-9)
        for kind in ("section", "projection"):
            np.testing.assert_allclose(b[kind]["semi_axes"], 1e3 * np.array(a[kind]["semi_axes"]), rtol=1e-9)
            assert b[kind]["major_angle_deg"] == pytest.approx(a[kind]["major_angle_deg"], abs=1e-6)
    assert posture.characteristic_length(1e3) == pytest.approx(1e3 * posture.characteristic_length(1.0), rel=1e-12)


def test_twist_fit_is_the_weighted_least_squares_fit():
    """J_eq(L) q̇ is the ν minimising ‖diag(1, L)(Gᵀν − J q̇)‖ (computed independently with lstsq)."""
    rng = np.random.default_rng(21)
    models, _, _, G, J = _random_grasp(rng)
    qd = rng.normal(size=12)
    for L in (0.002, 0.015, 0.3):
        w = grasp.twist_row_weights(models, L)
        nu = np.linalg.lstsq(w[:, None] * G.T, w * (J @ qd), rcond=None)[0]
        np.testing.assert_allclose(grasp.equivalent_jacobian(G, J, w) @ qd, nu, rtol=1e-9, atol=1e-12)


def test_twist_fit_tends_to_the_transported_mean_for_large_L():
    """Derived (docs): L → ∞ forces ω = J_ω q̇ (the CC's rotation rows), and then
    v = (1/3) Σ_i (J_i + S(r_i) J_ω) q̇, r_i = c_i − tip: each contact's velocity carried to the tip
    by the phalanx's rotation. The gap closes like (size/L)²."""
    q = posture.fingerpen_posture().q
    G, J, tip = posture.fingerpen_matrices(q, 1.0, "twist")
    c = posture.fingerpen_contacts(posture.fingerpen_frames(q))
    Jw = J[9:12]
    limit = sum(J[3 * i : 3 * i + 3] + grasp.skew(c[i] - tip) @ Jw for i in range(3)) / 3
    gaps = []
    for L in (1.5, 15.0):
        Jeq = posture.fingerpen_jacobian(q, 1.0, "twist", char_length=L)
        gaps.append(np.abs(Jeq - limit).max() / np.abs(limit).max())
    assert gaps[1] < 1e-5
    assert gaps[1] < 0.05 * gaps[0]  # ~100× smaller for 10× L
    # and the thesis's model, whose rotation rows do not involve ν, is the plain mean (no L at all)
    np.testing.assert_allclose(posture.fingerpen_jacobian(q), sum(J[3 * i : 3 * i + 3] for i in range(3)) / 3, atol=1e-15)


def test_twist_fit_diverges_for_small_L_because_the_pinch_contacts_are_collinear():
    """Derived (docs): thumb, CC and middle contacts lie on one line across the index DP (a lateral
    pinch), so their velocities alone do not fix the phalanx's rotation about that line; as L → 0
    nothing else does and the fitted tip speeds grow without bound."""
    q = posture.fingerpen_posture().q
    c = posture.fingerpen_contacts(posture.fingerpen_frames(q))
    u = (c[2] - c[0]) / np.linalg.norm(c[2] - c[0])
    off_line = np.linalg.norm(np.cross(c[1] - c[0], u))
    assert off_line < 0.05 * np.linalg.norm(c[2] - c[0])
    s_default = np.linalg.svd(posture.fingerpen_jacobian(q, 1.0, "twist"), compute_uv=False)[0]
    s_small = np.linalg.svd(posture.fingerpen_jacobian(q, 1.0, "twist", char_length=1e-4), compute_uv=False)[0]
    assert s_small > 10 * s_default


def test_characteristic_length_is_checked():
    q = posture.COMFORT_Q
    for bad in (0.0, -0.01, float("nan"), float("inf")):
        with pytest.raises(SoftlabError, match="characteristic length"):
            posture.fingerpen_jacobian(q, 1.0, "twist", char_length=bad)
    with pytest.raises(SoftlabError, match="twist"):
        posture.fingerpen_jacobian(q, 1.0, "translation", char_length=0.015)
