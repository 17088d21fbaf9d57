"""The FingerPen and FreeFinger postures: contacts, matrices and the FingerPen posture search (thesis §5.2).

FingerPen (§5.2.1): the index's distal phalanx (DP) is the grasped object,
held by the thumb (hard finger at 3/4 of the thumb's DP), the middle (hard
finger at 1/2 of its DP) and the rest of the index (complete constraint at
1/2 of the index DP). Joint vector q (12) = thumb, index, middle (4 each), in
that order; contacts are ordered thumb, index, middle (c_hh = [c_ti, c_ii,
c_mi]). The object's reference point is the index tip c_he, so the object's
translational velocity *is* the fingertip velocity ċ_he.

The thesis gives no joint angles for the FingerPen. :func:`solve_fingerpen`
finds them by least squares (scipy) on the contact constraints of a lateral
pinch: the thumb's and the middle's contact points (bone-line points, see
``kinematics``) lie on either side of the index DP's midpoint, one skin
thickness each (thumb radius + index radius, middle radius + index radius)
away along the index's flexion axis (thumb on the radial side, middle on the
ulnar side); joint limits bound the search; a small comfort term pulls the
joints towards a relaxed posture; and the index tip must be the hand's
lowest point over the writing plane (thumb and middle tips at least a
clearance above it), since it is the point that touches the screen.
Every number of this search is an assumption of softlab, listed below and in
the documentation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from softlab.errors import SoftlabError
from softlab_plugins.hands.human_hand import grasp, kinematics

FP_FINGERS: tuple[str, ...] = ("thumb", "index", "middle")
#: (contact model, fraction of the finger's distal phalanx) per FingerPen contact (thesis §5.2.1)
FP_CONTACTS: dict[str, tuple[str, float]] = {"thumb": ("hf", 0.75), "index": ("cc", 0.5), "middle": ("hf", 0.5)}
#: where thumb and middle press on the index DP (fraction of its length) — softlab's assumption
OBJECT_CONTACT_FRACTION = 0.5
#: skin radius around each bone line (m), adult distal-phalanx half-widths — softlab's assumption
SKIN_RADIUS: dict[str, float] = {"thumb": 9.0e-3, "index": 7.5e-3, "middle": 7.5e-3}
#: relaxed joint angles (rad) the comfort term pulls towards — softlab's assumption
COMFORT_Q = np.array([0.0, 0.4, 0.4, 0.0, 0.0, 0.6, 0.7, 0.35, 0.0, 0.6, 0.7, 0.35])
COMFORT_WEIGHT = 0.5e-3  # m of contact residual per rad of deviation from COMFORT_Q
CLEARANCE = 2.0e-3  # m: thumb and middle tips stay this far above the writing plane
#: FreeFinger reference configuration (rad): a mildly flexed pointing finger (the
#: facts' reference configuration without its 0.1 rad abduction); not from the thesis.
FREEFINGER_Q = np.array([0.0, 0.5, 0.5, 0.5])


def writing_plane(tilt: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Writing-plane basis P (3×2: transverse, longitudinal) and normal n (away from the screen), hand frame.

    The thesis gives no plane. softlab's default is the plane parallel to
    the palm through the index tip (transverse = hand +x, thumb → little;
    longitudinal = hand +y, along the fingers; normal +z, towards the back
    of the hand, since fingers flex towards −z). ``tilt`` (rad) rotates the
    plane about the transverse axis (right-handed about +x).
    """
    c, s = np.cos(tilt), np.sin(tilt)
    t = np.array([1.0, 0.0, 0.0])
    lon = np.array([0.0, c, s])
    n = np.array([0.0, -s, c])
    return np.stack([t, lon], axis=-1), n


def split_q(q12) -> dict[str, np.ndarray]:
    q12 = np.asarray(q12, dtype=float)
    if q12.shape[-1:] != (12,):
        raise SoftlabError(f"FingerPen needs 12 joint angles (thumb, index, middle), got shape {q12.shape}")
    return {f: q12[..., 4 * i : 4 * i + 4] for i, f in enumerate(FP_FINGERS)}


def _finger_scale(scale, batch) -> np.ndarray:
    """Scale as (..., 3): one factor per FingerPen finger (a scalar or (...) applies to all three)."""
    s = np.asarray(scale, dtype=float)
    if s.shape[-1:] == (3,) and s.ndim >= 1:
        return np.broadcast_to(s, batch + (3,))
    return np.broadcast_to(s[..., None], batch + (3,))


def fingerpen_frames(q12, scale=1.0) -> dict[str, np.ndarray]:
    """DH frames (..., 5, 4, 4) of thumb, index and middle."""
    parts = split_q(q12)
    batch = np.asarray(q12).shape[:-1]
    s = _finger_scale(scale, batch)
    return {f: kinematics.finger_frames(f, parts[f], s[..., i]) for i, f in enumerate(FP_FINGERS)}


def fingerpen_contacts(frames: dict[str, np.ndarray]) -> np.ndarray:
    """Hand-side contact points c_hh (..., 3, 3): thumb, index (CC), middle."""
    return np.stack([kinematics.link_point(frames[f], 4, FP_CONTACTS[f][1]) for f in FP_FINGERS], axis=-2)


def fingerpen_matrices(q12, scale=1.0, object_dofs: str = "translation"):
    """(G, J, c_he) of the FingerPen grasp.

    ``object_dofs='translation'`` keeps only the object's translation, as
    the thesis does (§5.2.1: G 3×12, J 12×12); ``'twist'`` keeps the full
    6×12 G. J = H J̃ is 12×12 either way (HF 3 + CC 6 + HF 3 rows).
    """
    if object_dofs not in ("translation", "twist"):
        raise SoftlabError(f"object_dofs must be 'translation' or 'twist', not '{object_dofs}'")
    frames = fingerpen_frames(q12, scale)
    c = fingerpen_contacts(frames)
    tip = frames["index"][..., 4, :3, 3]
    models = [FP_CONTACTS[f][0] for f in FP_FINGERS]
    H = grasp.selection_matrix(models)
    jacs = [kinematics.point_jacobian(frames[f], c[..., i, :], 4) for i, f in enumerate(FP_FINGERS)]
    Jfull = grasp.hand_jacobian_full(jacs, [slice(4 * i, 4 * i + 4) for i in range(3)], 12)
    J = H @ Jfull
    G = grasp.grasp_matrix_full(c, tip) @ H.T
    if object_dofs == "translation":
        G = G[..., :3, :]
    return G, J, tip


def characteristic_length(scale=1.0) -> np.ndarray:
    """Default characteristic length L (m) of the 'twist' model: the length of the index's distal phalanx.

    The grasped object is that phalanx, so a mismatch ω of its angular
    velocity is weighed as the speed ω·L it makes between the phalanx's two
    ends. (The pinch contacts lie 7.5–18 mm from the tip, RMS 14.7 mm at
    scale 1: the same order.) Scales with the index's length factor.
    """
    s = np.asarray(scale, dtype=float)
    s_index = s[..., 1] if s.shape[-1:] == (3,) and s.ndim >= 1 else s
    return kinematics.DH["index"][3, 1] * s_index


def fingerpen_jacobian(q12, scale=1.0, object_dofs: str = "translation", char_length=None) -> np.ndarray:
    """J_eq (..., 3, 12) of Eq. 5.1: ċ_he = J_eq q̇ (m/rad).

    With ``object_dofs='twist'`` the fit of Eq. 5.1 mixes contact velocities
    and the CC's angular velocity; its rotation rows are weighted by the
    characteristic length ``char_length`` (m; default
    :func:`characteristic_length`), which makes J_eq independent of the
    length unit (see ``grasp.twist_row_weights`` and docs/ch5_hand_model.md).
    The 'translation' model (the thesis's) needs no length: its rotation
    rows do not depend on the object's velocity, so no weight changes J_eq.
    """
    G, J, _ = fingerpen_matrices(q12, scale, object_dofs)
    if object_dofs == "translation":
        if char_length is not None:
            raise SoftlabError("a characteristic length applies to the 'twist' model only")
        return grasp.equivalent_jacobian(G, J)
    L = characteristic_length(scale) if char_length is None else char_length
    w = grasp.twist_row_weights([FP_CONTACTS[f][0] for f in FP_FINGERS], L)
    return grasp.equivalent_jacobian(G, J, w)[..., :3, :]


def freefinger_jacobian(q4, scale=1.0) -> np.ndarray:
    """J_i (..., 3, 4) of Eq. 5.2: the index fingertip's position Jacobian (m/rad)."""
    return kinematics.tip_jacobian("index", q4, scale)


# -- posture search ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class FingerPenPosture:
    """A solved FingerPen posture and how well it meets its constraints."""

    q: np.ndarray  # (12,) rad: thumb, index, middle
    scale: float
    tilt: float
    contact_error: float  # m, largest residual of the two pinch contacts
    clearance: dict[str, float] = field(default_factory=dict)  # m, thumb/middle tip height over the index tip
    cost: float = 0.0
    success: bool = True

    def to_dict(self) -> dict:
        return {
            "q_rad": {f: self.q[4 * i : 4 * i + 4].round(6).tolist() for i, f in enumerate(FP_FINGERS)},
            "scale": self.scale,
            "plane_tilt_rad": self.tilt,
            "contact_error_m": self.contact_error,
            "tip_clearance_m": self.clearance,
            "cost": self.cost,
            "success": self.success,
        }


def _pinch_residuals(q12, scale: float, n_plane: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contact (..., 6), clearance shortfall (..., 2) and tip heights (..., 2) of postures q12 (..., 12)."""
    frames = fingerpen_frames(q12, scale)
    idx = frames["index"]
    c_obj = kinematics.link_point(idx, 4, OBJECT_CONTACT_FRACTION)
    # the index's flexion axis (z of DH frame 1) is the hand's −x at zero abduction: it points
    # to the radial (thumb) side, so the thumb sits along +side and the middle along −side
    side = idx[..., 1, :3, 2]
    c = fingerpen_contacts(frames)
    r_t = scale * (SKIN_RADIUS["thumb"] + SKIN_RADIUS["index"])
    r_m = scale * (SKIN_RADIUS["middle"] + SKIN_RADIUS["index"])
    contact = np.concatenate([c[..., 0, :] - (c_obj + r_t * side), c[..., 2, :] - (c_obj - r_m * side)], axis=-1)
    tip = idx[..., 4, :3, 3]
    heights = np.stack([(frames[f][..., 4, :3, 3] - tip) @ n_plane for f in ("thumb", "middle")], axis=-1)
    below = np.minimum(heights - scale * CLEARANCE, 0.0)
    return contact, below, heights


def _forward_difference(fun, lo: np.ndarray, hi: np.ndarray):
    """The Jacobian of ``fun`` by forward differences, every perturbed posture in one batched call.

    The steps are scipy's "2-point" ones (√eps·max(1, |x|), sign of x, turned back where a step would
    leave the bounds), so the search takes the same path as with ``jac="2-point"``; only the kinematics
    runs once on a (13, 12) batch instead of 13 times on one posture, which is where the time went.
    """
    rel = np.finfo(float).eps ** 0.5

    def jac(x):
        h = rel * np.where(x >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(x))
        out = (x + h < lo) | (x + h > hi)
        h = np.where(out, -h, h)
        X = np.repeat(x[None, :], x.size + 1, axis=0)
        X[1:][np.diag_indices(x.size)] += h
        dx = np.diagonal(X[1:]) - x
        F = fun(X)
        return (F[1:] - F[0]).T / dx

    return jac


def solve_fingerpen(scale: float = 1.0, tilt: float = 0.0, starts: int = 4, seed: int = 0,
                    jac: str = "batched") -> FingerPenPosture:
    """Find a FingerPen posture (see the module docstring): least squares with bounds, several starts.

    ``jac="batched"`` (default) computes the finite-difference Jacobian on one batch of postures;
    ``"2-point"`` leaves it to scipy, one posture per call (the slower path, kept for the benchmark
    ``benchmarks/bench_ch5_hand_cli.py`` and the test that both agree).
    """
    if jac not in ("batched", "2-point"):
        raise SoftlabError(f"jac must be 'batched' or '2-point', not '{jac}'")
    from scipy.optimize import least_squares

    if not (np.isfinite(scale) and 0.3 <= scale <= 3.0):
        raise SoftlabError(f"hand scale {scale} is outside 0.3..3", hint="1.0 is the paradigmatic hand")
    _, n_plane = writing_plane(tilt)
    lo = np.concatenate([kinematics.JOINT_LIMITS[f][:, 0] for f in FP_FINGERS])
    hi = np.concatenate([kinematics.JOINT_LIMITS[f][:, 1] for f in FP_FINGERS])
    unit = 1e-3 * scale  # residuals in mm of the scaled hand: conditioning, and scale-free angles

    def fun(q):
        contact, below, _ = _pinch_residuals(q, scale, n_plane)
        comfort = scale * COMFORT_WEIGHT * (q - COMFORT_Q)
        return np.concatenate([contact, 10.0 * below, comfort], axis=-1) / unit

    jacobian = _forward_difference(fun, lo, hi) if jac == "batched" else "2-point"

    rng = np.random.default_rng(seed)
    best = None
    for k in range(starts):
        x0 = COMFORT_Q if k == 0 else np.clip(COMFORT_Q + rng.normal(0.0, 0.4, 12), lo, hi)
        x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
        res = least_squares(fun, x0, jac=jacobian, bounds=(lo, hi), xtol=1e-12, ftol=1e-12, gtol=1e-12,
                            max_nfev=2000)
        if best is None or res.cost < best.cost:
            best = res
    contact, below, heights = _pinch_residuals(best.x, scale, n_plane)
    err = float(np.max(np.linalg.norm(contact.reshape(2, 3), axis=1)))
    return FingerPenPosture(
        q=best.x.copy(),
        scale=float(scale),
        tilt=float(tilt),
        contact_error=err,
        clearance={"thumb": float(heights[0]), "middle": float(heights[1])},
        cost=float(best.cost),
        success=bool(best.success and err < 0.5e-3 * scale),
    )


@lru_cache(maxsize=32)
def _cached_fingerpen(scale: float, tilt: float) -> FingerPenPosture:
    return solve_fingerpen(scale, tilt)


def fingerpen_posture(scale: float = 1.0, tilt: float = 0.0) -> FingerPenPosture:
    """The solved FingerPen posture (cached per scale and tilt)."""
    return _cached_fingerpen(float(scale), float(tilt))
