"""Batched manipulability over distributions of postures (hand sizes, joint noise) for sensitivity studies.

Two interchangeable paths, cross-checked by the tests and timed side by side
by ``benchmarks/bench_ch5_manipulability.py``:

- :func:`fingerpen_batch` — vectorised numpy (``kinematics``/``grasp``
  broadcast over a leading batch axis), the default;
- :func:`fingerpen_batch_torch` — pytorch-kinematics on the URDF, batched
  Jacobians at the contact points.

With the thesis's translation-only G (3×12, rows [I I I 0]) the grasp matrix
does not depend on where the contacts are, so J_eq is the joint-space stack
of the three contact Jacobians divided by 3, and a finger's length scale
(which scales its positions about the hand origin) multiplies its columns.
The numpy path still builds G, H and J̃ in full; the torch path uses that
identity and a test checks the two agree.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from softlab.errors import SoftlabError


def sample_postures(n: int, q_nominal, joint_sd: float = 0.05, scale_sd: float = 0.08, seed: int = 0, per_finger: bool = False):
    """n postures around ``q_nominal`` (12): Gaussian joint noise (rad) and log-normal hand scales.

    Returns (q (n, 12), scale (n,) or (n, 3) when ``per_finger``). The
    scale's log has standard deviation ``scale_sd`` (≈ relative spread of
    adult hand lengths, about 8 %).
    """
    if n < 1:
        raise SoftlabError(f"the batch needs at least one posture, got {n}")
    if joint_sd < 0 or scale_sd < 0:
        raise SoftlabError("standard deviations must not be negative")
    rng = np.random.default_rng(seed)
    q0 = np.asarray(q_nominal, dtype=float)
    q = q0 + rng.normal(0.0, joint_sd, (n, q0.shape[-1]))
    scale = np.exp(rng.normal(0.0, scale_sd, (n, 3) if per_finger else (n,)))
    return q, scale


def _plane_stats(A: np.ndarray, tilt: float) -> dict[str, np.ndarray]:
    from softlab_plugins.hands.human_hand import manipulability as m
    from softlab_plugins.hands.human_hand.posture import writing_plane

    P, _ = writing_plane(tilt)
    sec = m.ellipse(m.plane_section(A, P))
    pro = m.ellipse(m.plane_projection(A, P))
    return {
        "section_semi_axes": sec["semi_axes"],
        "section_angle": sec["angle"],
        "section_area": sec["area"],
        "projection_semi_axes": pro["semi_axes"],
        "projection_angle": pro["angle"],
        "projection_area": pro["area"],
    }


#: postures per chunk of the fast numpy path (measured best on a 2-core machine among 1k–200k)
CHUNK = 4096


def fingerpen_jeq_fast(q, scale=1.0) -> np.ndarray:
    """J_eq (n, 3, 12) of Eq. 5.1 with the lean FK and the translation-only identity (see module docstring)."""
    from softlab_plugins.hands.human_hand import kinematics
    from softlab_plugins.hands.human_hand.posture import FP_CONTACTS, FP_FINGERS, _finger_scale

    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (12,):
        raise SoftlabError(f"FingerPen needs 12 joint angles (thumb, index, middle), got shape {q.shape}")
    batch = q.shape[:-1]
    s = _finger_scale(scale, batch)
    Jeq = np.empty(batch + (3, 12))
    for i, f in enumerate(FP_FINGERS):
        o, z = kinematics.finger_origins_axes(f, q[..., 4 * i : 4 * i + 4], s[..., i])
        c = o[..., 3, :] + FP_CONTACTS[f][1] * (o[..., 4, :] - o[..., 3, :])
        Jeq[..., :, 4 * i : 4 * i + 4] = np.swapaxes(np.cross(z[..., :4, :], c[..., None, :] - o[..., :4, :]), -1, -2)
    return Jeq / 3.0


def fingerpen_batch(q, scale=1.0, tilt: float = 0.0, ellipsoid: bool = False, method: str = "fast") -> dict[str, np.ndarray]:
    """J_eq (Eq. 5.1) and the writing-plane ellipses for a batch of FingerPen postures (numpy).

    ``q`` (n, 12); ``scale`` scalar, (n,) or (n, 3). Returns arrays
    keyed 'Jeq' (n, 3, 12), 'section_*' and 'projection_*' (semi-axes
    (n, 2), major-axis angle (n,), area (n,)) and, with ``ellipsoid``,
    'ellipsoid_semi_axes' (n, 3). ``method`` 'fast' (lean FK, translation
    identity) or 'generic' (full G̃, H, J̃ of ``posture.fingerpen_matrices``).
    """
    q = np.asarray(q, dtype=float)
    if method == "fast" and q.ndim == 2 and q.shape[0] > CHUNK:
        # chunks small enough for the CPU cache: ~3–5× faster than one huge broadcast
        sc = np.asarray(scale, dtype=float)
        parts = [
            fingerpen_batch(q[i : i + CHUNK], sc if sc.ndim == 0 else sc[i : i + CHUNK], tilt, ellipsoid, method)
            for i in range(0, q.shape[0], CHUNK)
        ]
        return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
    if method == "fast":
        Jeq = fingerpen_jeq_fast(q, scale)
    elif method == "generic":
        from softlab_plugins.hands.human_hand.posture import fingerpen_jacobian

        Jeq = fingerpen_jacobian(q, scale)
    else:
        raise SoftlabError(f"unknown batch method '{method}'", hint="use fast or generic")
    A = Jeq @ np.swapaxes(Jeq, -1, -2)
    out = {"Jeq": Jeq, **_plane_stats(A, tilt)}
    if ellipsoid:
        from softlab_plugins.hands.human_hand.manipulability import ellipsoid as ell

        out["ellipsoid_semi_axes"] = ell(A)[0]
    return out


def freefinger_batch(q, scale=1.0, tilt: float = 0.0) -> dict[str, np.ndarray]:
    """J_i (Eq. 5.2) and the writing-plane ellipses for a batch of index configurations (n, 4)."""
    from softlab_plugins.hands.human_hand.posture import freefinger_jacobian

    Ji = freefinger_jacobian(q, scale)
    return {"Ji": Ji, **_plane_stats(Ji @ np.swapaxes(Ji, -1, -2), tilt)}


# -- pytorch-kinematics ------------------------------------------------------------------------------


def urdf_path() -> Path:
    """The hand's URDF in the repository's ``devices/hands`` (falls back to generating it)."""
    return Path(__file__).resolve().parents[3] / "devices" / "hands" / "human_hand.urdf"


@lru_cache(maxsize=2)
def _chains(dtype_name: str = "float64"):
    import torch
    import pytorch_kinematics as pk

    from softlab_plugins.hands.human_hand import kinematics

    path = urdf_path()
    text = path.read_text(encoding="utf-8") if path.exists() else kinematics.urdf_text()
    chain = pk.build_chain_from_urdf(text)  # float32 first: SerialChain of a float64 chain fails
    dtype = getattr(torch, dtype_name)
    return {f: pk.SerialChain(chain, f"{f}_l4", "palm").to(dtype=dtype) for f in kinematics.FINGERS}


def point_jacobians_torch(finger: str, q, fraction: float = 1.0, dtype_name: str = "float64"):
    """Geometric Jacobians (n, 6, 4) [v; ω] of the point at ``fraction`` of a finger's distal phalanx.

    Batched through pytorch-kinematics on the URDF; ``fraction=1`` is the
    fingertip. Returns a torch tensor.
    """
    import torch

    from softlab_plugins.hands.human_hand import kinematics

    kinematics._check_finger(finger)
    chain = _chains(dtype_name)[finger]
    dtype = getattr(torch, dtype_name)
    qt = torch.as_tensor(np.asarray(q, dtype=float), dtype=dtype).reshape(-1, 4)
    a4 = float(kinematics.DH[finger][3, 1])
    loc = torch.tensor([[float(fraction) * a4, 0.0, 0.0]], dtype=dtype)
    return chain.jacobian(qt, locations=loc.expand(qt.shape[0], 3))


def contact_jacobians_torch(q, dtype_name: str = "float64"):
    """Linear Jacobians (n, 3, 4) at the FingerPen contact points, per finger, via pytorch-kinematics."""
    from softlab_plugins.hands.human_hand.posture import FP_CONTACTS, FP_FINGERS

    q = np.asarray(q, dtype=float)
    return {
        f: point_jacobians_torch(f, q[:, 4 * i : 4 * i + 4], FP_CONTACTS[f][1], dtype_name)[:, :3, :]
        for i, f in enumerate(FP_FINGERS)
    }


def fingerpen_batch_torch(q, scale=1.0, tilt: float = 0.0) -> dict[str, np.ndarray]:
    """As :func:`fingerpen_batch`, with the Jacobians from pytorch-kinematics (translation-only G)."""
    import torch

    from softlab_plugins.hands.human_hand.posture import FP_FINGERS, writing_plane

    q = np.asarray(q, dtype=float)
    n = q.shape[0]
    s = np.asarray(scale, dtype=float)
    s = np.broadcast_to(s[..., None] if s.ndim < 2 else s, (n, 3))
    Jc = contact_jacobians_torch(q)
    st = torch.tensor(s, dtype=torch.float64)
    # G = [I I I 0] ⇒ (G Gᵀ)⁻¹ G J = (1/3)[J_t | J_i | J_m] (linear rows at each contact)
    Jeq = torch.cat([Jc[f] * st[:, i, None, None] for i, f in enumerate(FP_FINGERS)], dim=2) / 3.0
    A = Jeq @ Jeq.transpose(1, 2)
    P = torch.as_tensor(writing_plane(tilt)[0], dtype=torch.float64)
    X = torch.linalg.solve(A, P.expand(n, 3, 2))
    Msec = torch.linalg.inv(P.T @ X)
    Mpro = P.T @ A @ P
    from softlab_plugins.hands.human_hand import manipulability as m

    sec = m.ellipse(Msec.numpy())
    pro = m.ellipse(Mpro.numpy())
    return {
        "Jeq": Jeq.numpy(),
        "section_semi_axes": sec["semi_axes"],
        "section_angle": sec["angle"],
        "section_area": sec["area"],
        "projection_semi_axes": pro["semi_axes"],
        "projection_angle": pro["angle"],
        "projection_area": pro["area"],
    }


def summarize(values: np.ndarray) -> dict[str, float]:
    """Mean, sd and the 5/50/95 % quantiles of a 1-D sample."""
    v = np.asarray(values, dtype=float)
    q5, q50, q95 = np.quantile(v, [0.05, 0.5, 0.95])
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if v.size > 1 else 0.0, "q05": float(q5), "median": float(q50), "q95": float(q95)}
