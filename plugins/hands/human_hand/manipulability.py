"""Velocity ellipsoids of FingerPen and FreeFinger and their ellipses on the writing plane (thesis §5.3).

With q̇ᵀq̇ = 1 (Eq. 5.3) and ċ = J q̇, the reachable fingertip velocities
fill the ellipsoid ċᵀ (J Jᵀ)⁻¹ ċ = 1 (Eqs. 5.4, 5.5; J = J_eq of Eq. 5.1
for FingerPen, J_i of Eq. 5.2 for FreeFinger): its axes are the eigenvectors
of A = J Jᵀ and its semi-axes the square roots of the eigenvalues (the
thesis writes "eigenvalues"; the semi-axes are their square roots).

On a writing plane through the fingertip with orthonormal basis P (3×2):

- the *section* (ellipsoid ∩ plane) is {P u : uᵀ (Pᵀ A⁻¹ P) u ≤ 1}, ellipse
  matrix (Pᵀ A⁻¹ P)⁻¹: the velocities reachable while the normal velocity
  is zero, i.e. while the finger stays on the screen;
- the *projection* (the ellipsoid's shadow) has matrix Pᵀ A P: the in-plane
  parts of all reachable velocities, normal component ignored.

The section always lies inside the projection. §5.3.3 says the ellipsoids'
closed-form equations were "intersected with the writing plane equation",
which yields the section, and calls the resulting ellipses "the projection
of the ellipsoids", as Fig. 5.3c's caption does. softlab reports both and
uses the section as "the writing-plane ellipse" (see docs/ch5_hand_model.md).

An ellipse matrix M (2×2) describes {u : uᵀ M⁻¹ u ≤ 1}; its ray length along
a unit direction e (the thesis's "ray vector") is 1/√(eᵀ M⁻¹ e).
Everything broadcasts over leading batch dimensions; units are m/s for a
unit joint-velocity norm (1 rad/s).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from softlab.errors import SoftlabError

POSTURES = ("fingerpen", "freefinger")


def ellipsoid(A) -> tuple[np.ndarray, np.ndarray]:
    """Semi-axes (..., 3), descending, and their directions (..., 3, 3) as columns, of vᵀA⁻¹v = 1."""
    w, V = np.linalg.eigh(np.asarray(A, dtype=float))
    w, V = w[..., ::-1], V[..., :, ::-1]
    return np.sqrt(np.clip(w, 0.0, None)), _sign_fix(V)


def _sign_fix(V: np.ndarray) -> np.ndarray:
    """Make each column's largest-magnitude component positive (eigenvector signs are arbitrary)."""
    idx = np.argmax(np.abs(V), axis=-2)
    sign = np.sign(np.take_along_axis(V, idx[..., None, :], axis=-2))
    sign[sign == 0] = 1.0
    return V * sign


def _inv2(M: np.ndarray) -> np.ndarray:
    a, b, c, d = M[..., 0, 0], M[..., 0, 1], M[..., 1, 0], M[..., 1, 1]
    det = a * d - b * c
    out = np.empty_like(M)
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = d / det, -b / det, -c / det, a / det
    return out


def plane_section(A, P) -> np.ndarray:
    """Ellipse matrix (..., 2, 2) of the section of vᵀA⁻¹v = 1 by the plane spanned by P (3×2)."""
    A = np.asarray(A, dtype=float)
    P = np.asarray(P, dtype=float)
    X = np.linalg.solve(A, np.broadcast_to(P, A.shape[:-2] + P.shape))
    return _inv2(np.swapaxes(P, -1, -2) @ X)


def plane_projection(A, P) -> np.ndarray:
    """Ellipse matrix (..., 2, 2) of the orthogonal projection of vᵀA⁻¹v = 1 onto the plane spanned by P."""
    P = np.asarray(P, dtype=float)
    return np.swapaxes(P, -1, -2) @ np.asarray(A, dtype=float) @ P


def ellipse(M) -> dict[str, np.ndarray]:
    """Semi-axes (..., 2) descending, unit directions (..., 2, 2) as columns, major-axis angle (rad) and area.

    Closed form for symmetric 2×2 M: λ = m ± √(((a−c)/2)² + b²); the major
    axis is at ½·atan2(2b, a − c) from the first plane axis, wrapped to (−π/2, π/2].
    """
    M = np.asarray(M, dtype=float)
    a, b, c = M[..., 0, 0], 0.5 * (M[..., 0, 1] + M[..., 1, 0]), M[..., 1, 1]
    m = 0.5 * (a + c)
    r = np.hypot(0.5 * (a - c), b)
    lam = np.stack([m + r, np.clip(m - r, 0.0, None)], axis=-1)
    semi = np.sqrt(lam)
    theta = 0.5 * np.arctan2(2 * b, a - c)
    ct, st = np.cos(theta), np.sin(theta)
    dirs = np.stack([np.stack([ct, st], -1), np.stack([-st, ct], -1)], axis=-1)
    return {"semi_axes": semi, "directions": dirs, "angle": theta, "area": np.pi * semi[..., 0] * semi[..., 1]}


def ray_length(M, e) -> np.ndarray:
    """Ray length of the ellipse {uᵀM⁻¹u ≤ 1} along the unit plane direction e."""
    e = np.asarray(e, dtype=float)
    Minv = _inv2(np.asarray(M, dtype=float))
    return 1.0 / np.sqrt(np.einsum("...i,...ij,...j->...", e, Minv, e))


def velocity_matrix(posture: str, q=None, scale=1.0, tilt: float = 0.0, model: str = "thesis",
                    char_length=None) -> tuple[np.ndarray, np.ndarray]:
    """(A, q) for a posture: A = J Jᵀ (3×3, (m/s)² per (rad/s)²) and the joint angles used.

    FingerPen: ``q`` (12) defaults to the solved posture; ``model`` is
    'thesis' (Eq. 5.1 with the 3×12 G), 'twist' (Eq. 5.1 with the full
    6×12 G, its rotation rows weighted by the characteristic length
    ``char_length`` in m, default ``posture.characteristic_length``; tip
    rows) or 'rigid' (only contact-compatible q̇, see
    ``grasp.rigid_velocity_matrix``). FreeFinger: ``q`` (4) defaults to
    ``posture.FREEFINGER_Q``. ``char_length`` is refused for every model
    but 'twist', the only one whose fit mixes rotations and translations.
    """
    if char_length is not None and not (posture == "fingerpen" and model == "twist"):
        raise SoftlabError("a characteristic length applies to the FingerPen 'twist' model only",
                           hint="add --model twist, or drop the length")
    from softlab_plugins.hands.human_hand import grasp, posture as pst

    if posture == "fingerpen":
        q = pst.fingerpen_posture(scale, tilt).q if q is None else np.asarray(q, dtype=float)
        if model == "rigid":
            G, J, _ = pst.fingerpen_matrices(q, scale, "translation")
            return grasp.rigid_velocity_matrix(G, J), q
        if model not in ("thesis", "twist"):
            raise SoftlabError(f"unknown FingerPen model '{model}'", hint="use thesis, twist or rigid")
        if model == "thesis":
            Jeq = pst.fingerpen_jacobian(q, scale, "translation")
        else:
            Jeq = pst.fingerpen_jacobian(q, scale, "twist", char_length)
        return Jeq @ np.swapaxes(Jeq, -1, -2), q
    if posture == "freefinger":
        q = pst.FREEFINGER_Q if q is None else np.asarray(q, dtype=float)
        Ji = pst.freefinger_jacobian(q, scale)
        return Ji @ np.swapaxes(Ji, -1, -2), q
    from softlab.errors import did_you_mean

    raise SoftlabError(f"unknown posture '{posture}'", hint=did_you_mean(posture, POSTURES))


def _ellipse_report(M: np.ndarray, P: np.ndarray) -> dict:
    e = ellipse(M)
    dirs3 = P @ e["directions"]
    return {
        "semi_axes": e["semi_axes"].tolist(),
        "directions_plane": e["directions"].T.tolist(),  # rows: major, minor in (transverse, longitudinal)
        "directions": dirs3.T.tolist(),  # rows: major, minor in the hand frame
        "major_angle_deg": float(np.degrees(e["angle"])),
        "area": float(e["area"]),
        "ray_transverse": float(ray_length(M, [1.0, 0.0])),
        "ray_longitudinal": float(ray_length(M, [0.0, 1.0])),
    }


def analyze(posture: str, q=None, scale: float = 1.0, tilt: float = 0.0, model: str = "thesis",
            char_length: float | None = None) -> dict:
    """Ellipsoid, writing-plane section and projection of a posture, as a JSON-able dict (SI units).

    ``char_length`` (m) is the 'twist' model's characteristic length (see :func:`velocity_matrix`).
    """
    from softlab_plugins.hands.human_hand import posture as pst

    if not (np.isfinite(tilt) and abs(tilt) <= np.pi / 2):
        raise SoftlabError(f"plane tilt {tilt} rad is outside ±π/2")
    A, q = velocity_matrix(posture, q, scale, tilt, model, char_length)
    semi, V = ellipsoid(A)
    P, n = pst.writing_plane(tilt)
    out = {
        "posture": posture,
        "model": model if posture == "fingerpen" else "jacobian",
        "q_rad": np.asarray(q).tolist(),
        "scale": scale,
        "units": "m/s per unit joint-velocity norm (rad/s)",
        "writing_plane": {"tilt_rad": tilt, "transverse": P[:, 0].tolist(), "longitudinal": P[:, 1].tolist(), "normal": n.tolist()},
        "ellipsoid": {"semi_axes": semi.tolist(), "directions": V.T.tolist(), "volume": float(4 / 3 * np.pi * np.prod(semi))},
    }
    if posture == "fingerpen" and model == "twist":
        L = pst.characteristic_length(scale) if char_length is None else char_length
        out["characteristic_length_m"] = float(L)
    if semi[-1] < 1e-6 * max(semi[0], 1e-300):
        out["section"] = None  # a flat ellipsoid: the section is undefined (degenerate)
    else:
        out["section"] = _ellipse_report(plane_section(A, P), P)
    out["projection"] = _ellipse_report(plane_projection(A, P), P)
    return out


@lru_cache(maxsize=16)
def _cached_plane_ellipse(posture: str, kind: str, scale: float, tilt: float) -> tuple:
    rep = analyze(posture, scale=scale, tilt=tilt)[kind]
    return tuple(rep["semi_axes"]), tuple(map(tuple, rep["directions_plane"])), rep["area"]


def writing_plane_ellipse(posture: str, kind: str = "section", scale: float = 1.0, tilt: float = 0.0) -> dict:
    """The writing-plane velocity ellipse of a posture at its default configuration — for the virtual writer.

    Returns ``{"semi_axes": (major, minor) m/s per rad/s, "directions":
    ((t, l), (t, l)) unit vectors of the major and minor axes in the plane's
    (transverse, longitudinal) coordinates, "area": π·major·minor (m/s)²}``.
    ``kind`` is 'section' (default: the finger stays on the screen) or
    'projection'. Postures: 'fingerpen' (solved posture, Eq. 5.1) and
    'freefinger' (``posture.FREEFINGER_Q``, Eq. 5.2). Cached.
    """
    if kind not in ("section", "projection"):
        raise SoftlabError(f"unknown ellipse kind '{kind}'", hint="use section or projection")
    semi, dirs, area = _cached_plane_ellipse(str(posture), kind, float(scale), float(tilt))
    return {"semi_axes": semi, "directions": dirs, "area": area}
