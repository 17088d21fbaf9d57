"""Grasp matrix, contact models and the FingerPen equivalent Jacobian (thesis §5.2.1, Eq. 5.1).

Conventions (SynGrasp's, as in the published contact-model formulas):

- contact force vector λ̃ = [f_1 … f_nc, m_1 … m_nc] (all forces, then all
  moments), object wrench w = G̃ λ̃ with
  G̃ = [[I … I, 0 … 0], [S(c_1 − o) … S(c_nc − o), I … I]]  (6 × 6nc),
  S(r) the skew matrix with S(r) f = r × f;
- contact velocity vector ċ = [v_1 … v_nc, ω_1 … ω_nc] = J̃ q̇ (6nc × n);
- a contact model is a selection matrix H of the rows it transmits: hard
  finger (HF) the 3 force rows, soft finger (SF) the force rows plus the
  moment about the contact normal, complete constraint (CC) all 6;
- G = (H G̃ᵀ)ᵀ = G̃ Hᵀ and J = H J̃.

Kinematic duality: Gᵀ maps the object twist [v_o; ω_o] to the contact
velocities, v_i = v_o + ω_o × (c_i − o) (since S(r)ᵀ = −S(r)).

Everything broadcasts over leading batch dimensions.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from softlab.errors import SoftlabError

CONTACT_MODELS = ("hf", "sf", "cc")


def skew(r) -> np.ndarray:
    """S(r), (..., 3, 3), with S(r) @ f = r × f."""
    r = np.asarray(r, dtype=float)
    S = np.zeros(r.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -r[..., 2], r[..., 1]
    S[..., 1, 0], S[..., 1, 2] = r[..., 2], -r[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -r[..., 1], r[..., 0]
    return S


def grasp_matrix_full(contacts, origin) -> np.ndarray:
    """G̃ (..., 6, 6nc) for contact points (..., nc, 3) and object reference point (..., 3)."""
    c = np.asarray(contacts, dtype=float)
    o = np.asarray(origin, dtype=float)
    nc = c.shape[-2]
    batch = np.broadcast_shapes(c.shape[:-2], o.shape[:-1])
    G = np.zeros(batch + (6, 6 * nc))
    S = skew(c - o[..., None, :])
    eye = np.eye(3)
    for i in range(nc):
        G[..., :3, 3 * i : 3 * i + 3] = eye
        G[..., 3:, 3 * i : 3 * i + 3] = S[..., i, :, :]
        G[..., 3:, 3 * nc + 3 * i : 3 * nc + 3 * i + 3] = eye
    return G


def selection_matrix(models: Sequence[str], normals=None) -> np.ndarray:
    """H (m, 6nc) for one contact model per contact ('hf', 'sf', 'cc').

    A soft finger keeps the moment about its contact normal, so 'sf' needs
    ``normals`` (nc, 3) (unit vectors in the same frame as the contacts).
    """
    nc = len(models)
    rows: list[np.ndarray] = []
    force_rows: list[np.ndarray] = []
    moment_rows: list[np.ndarray] = []
    for i, model in enumerate(models):
        m = str(model).lower()
        if m not in CONTACT_MODELS:
            raise SoftlabError(f"unknown contact model '{model}'", hint=f"use one of {', '.join(CONTACT_MODELS)}")
        for k in range(3):
            row = np.zeros(6 * nc)
            row[3 * i + k] = 1.0
            force_rows.append(row)
        if m == "sf":
            if normals is None:
                raise SoftlabError("a soft-finger contact needs its contact normal")
            n = np.asarray(normals, dtype=float)[i]
            norm = np.linalg.norm(n)
            if not norm > 0:
                raise SoftlabError(f"contact {i}: the contact normal must not be zero")
            row = np.zeros(6 * nc)
            row[3 * nc + 3 * i : 3 * nc + 3 * i + 3] = n / norm
            moment_rows.append(row)
        elif m == "cc":
            for k in range(3):
                row = np.zeros(6 * nc)
                row[3 * nc + 3 * i + k] = 1.0
                moment_rows.append(row)
    rows = force_rows + moment_rows
    return np.array(rows)


def grasp_matrix(contacts, origin, models: Sequence[str], normals=None) -> np.ndarray:
    """G = (H G̃ᵀ)ᵀ (..., 6, m)."""
    H = selection_matrix(models, normals)
    return grasp_matrix_full(contacts, origin) @ H.T


def hand_jacobian_full(point_jacobians: Sequence[np.ndarray], joint_slices: Sequence[slice], n_joints: int) -> np.ndarray:
    """J̃ (..., 6nc, n) from each contact's point Jacobian (..., 6, k_i) [v; ω] and the joints it uses."""
    nc = len(point_jacobians)
    batch = np.broadcast_shapes(*(Ji.shape[:-2] for Ji in point_jacobians))
    J = np.zeros(batch + (6 * nc, n_joints))
    for i, (Ji, sl) in enumerate(zip(point_jacobians, joint_slices)):
        J[..., 3 * i : 3 * i + 3, sl] = Ji[..., :3, :]
        J[..., 3 * nc + 3 * i : 3 * nc + 3 * i + 3, sl] = Ji[..., 3:, :]
    return J


def equivalent_jacobian(G: np.ndarray, J: np.ndarray, row_weights=None) -> np.ndarray:
    """J_eq = (G Gᵀ)⁻¹ G J (Eq. 5.1): object velocity = (Gᵀ)^# J q̇, the least-squares fit of Gᵀ ν = J q̇.

    ``row_weights`` w (..., m) weights the fit's residual rows: ν minimises
    ‖diag(w) (Gᵀ ν − J q̇)‖, so J_eq = (G W² Gᵀ)⁻¹ G W² J with W = diag(w).
    A fit whose rows mix velocities (m/s) and angular velocities (rad/s)
    needs it (see :func:`twist_row_weights`); without it every row weighs 1
    in whatever length unit the numbers happen to be in.
    """
    if row_weights is not None:
        w2 = np.asarray(row_weights, dtype=float) ** 2
        GW = G * w2[..., None, :]
        return np.linalg.solve(GW @ np.swapaxes(G, -1, -2), GW @ J)
    GGt = G @ np.swapaxes(G, -1, -2)
    return np.linalg.solve(GGt, G @ J)


def twist_row_weights(models: Sequence[str], char_length) -> np.ndarray:
    """Row weights (..., m) for :func:`equivalent_jacobian` with the full 6-row G: 1 on velocity rows, L on rotation rows.

    In the rows of H's layout (all force rows, then the moment rows of SF/CC
    contacts) the force rows' residuals are contact velocities (m/s) and the
    moment rows' residuals angular velocities (rad/s). Multiplying the
    latter by a characteristic length L turns them into velocities too (an
    angular-velocity mismatch ω counts as the speed ω·L it causes at a
    distance L), so the fit, and J_eq, no longer depend on the length unit:
    lengths and L in mm give 1000× the result of lengths and L in m.
    ``char_length`` is a scalar or an array (...) of lengths (same unit as
    the contact positions).
    """
    L = np.asarray(char_length, dtype=float)
    if not np.all(np.isfinite(L)) or np.any(L <= 0):
        raise SoftlabError(f"the characteristic length must be finite and positive, got {char_length}")
    n_force = 3 * len(models)
    n_rows = selection_matrix(models, np.ones((len(models), 3))).shape[0]
    w = np.ones(L.shape + (n_rows,))
    w[..., n_force:] = L[..., None]
    return w


def rigid_velocity_matrix(G: np.ndarray, J: np.ndarray, rows=slice(0, 3), tol: float = 1e-9) -> np.ndarray:
    """Velocity-ellipsoid matrix of the object under the exact contact constraint J q̇ = Gᵀ ν.

    Eq. 5.1 maps *every* q̇ through a least-squares fit, also the q̇ that the
    grasp forbids (contacts separating or sliding). Here only compatible
    pairs (q̇, ν) are kept: with N = [N_q; N_ν] a basis of null([J, −Gᵀ]),
    {ν_rows : |q̇| ≤ 1} is the ellipsoid of matrix N_r (N_qᵀ N_q)⁻¹ N_rᵀ.
    Single configuration only (G (k, m), J (m, n)). Raises when the object
    can move with the joints fixed (an under-constrained grasp).
    """
    from scipy.linalg import null_space

    n = J.shape[-1]
    N = null_space(np.hstack([J, -G.T]), rcond=tol)
    Nq, Nv = N[:n], N[n:][rows]
    gram = Nq.T @ Nq
    if N.shape[1] == 0:
        return np.zeros((Nv.shape[0], Nv.shape[0]))
    if np.linalg.cond(gram) > 1 / tol:
        raise SoftlabError("the grasp is under-constrained: the object moves with the joints fixed")
    return Nv @ np.linalg.solve(gram, Nv.T)
