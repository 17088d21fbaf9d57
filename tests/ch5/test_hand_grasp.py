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
