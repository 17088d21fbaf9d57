"""CS-alignment (thesis §1.2.3, Fig. 1.8, §1.4.2) and the S-alignment baseline (§1.3.3), as pure functions.

Everything is expressed in the world frame {W}: xy-plane on the table, z up.
The CS (``v_cs``, ``o_h``) must already be in {W} (use
:func:`..model.transform_frame` with the hand's current pose); the planner's
grasp gives ``v_nn`` (a direction in the table plane) and ``o_nn``. The
result is the transform ``T`` (4x4) to apply on the left of the hand's pose:
``H_new = T @ H``.

CS-alignment, derived (the thesis leaves the axis of α unnamed): α rotates
``v_cs`` into the table plane about the horizontal axis ``k = z × v_cs``
(the only horizontal axis about which the smallest rotation does so; it
leaves the azimuth of ``v_cs`` unchanged), α = asin(v_cs,z) (computed as
atan2(v_cs,z, |v_cs,xy|), accurate also for a near-vertical v_cs, where asin
cannot resolve the last 1e-8 rad); θ then rotates
the now-horizontal ``v_cs`` about z onto ``v_nn``; last, ``o_h`` is
translated onto ``o_nn``. ``v_cs`` and ``v_nn`` are lines, not arrows, so θ
and θ + π both align: the smaller rotation is tried first. When neither is
feasible (a caller's check: arm reach, collisions with the table), α is given
up and θ kept (§1.4.2: a wrong α is absorbed by the hand's compliance, a
wrong θ is not).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from softlab.errors import SoftlabError

from .model import canonical_sign

Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Alignment:
    """An alignment of the hand: rotation R, the 4x4 transform T, and the angles chosen (rad)."""

    R: np.ndarray
    T: np.ndarray
    alpha: float  # rotation about the horizontal axis (0 when given up)
    theta: float  # rotation about z, in (-π, π]
    axis: np.ndarray  # the horizontal axis of α
    flipped: bool  # θ + π was chosen instead of θ
    alpha_dropped: bool
    method: str  # "cs" or "s"

    def to_dict(self) -> dict:
        return {
            "method": self.method,
            "alpha_deg": float(np.degrees(self.alpha)),
            "theta_deg": float(np.degrees(self.theta)),
            "axis": self.axis.tolist(),
            "flipped": self.flipped,
            "alpha_dropped": self.alpha_dropped,
            "T": self.T.tolist(),
        }


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about a unit axis by angle (rad), Rodrigues' formula."""
    k = np.asarray(axis, float)
    k = k / np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _wrap(a: float) -> float:
    """Angle in (-π, π]."""
    a = (a + np.pi) % (2 * np.pi) - np.pi
    return np.pi if np.isclose(a, -np.pi) else float(a)


def _horizontal_unit(v: np.ndarray, what: str) -> np.ndarray:
    h = np.array([v[0], v[1], 0.0])
    n = np.linalg.norm(h)
    if n < 1e-9:
        raise SoftlabError(f"{what} is vertical: it has no direction in the table plane")
    return h / n


def _transform(R: np.ndarray, o_from: np.ndarray, o_to: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(o_to, float) - R @ np.asarray(o_from, float)
    return T


def cs_alignment(
    v_cs: np.ndarray,
    o_h: np.ndarray,
    v_nn: np.ndarray,
    o_nn: np.ndarray,
    feasible: Callable[[np.ndarray], bool] | None = None,
) -> Alignment:
    """The CS-alignment T_CS bringing o_h onto o_nn and v_cs along v_nn (all in {W}, metres).

    ``feasible(T)`` may refuse a candidate; candidates are tried in this order:
    (α, θ), (α, θ ± π), then with α given up (0, θ), (0, θ ± π).
    """
    # the sign convention of the model makes "flipped" (θ + π chosen) mean the same for every caller
    v = canonical_sign(np.asarray(v_cs, float) / np.linalg.norm(v_cs))
    g = _horizontal_unit(np.asarray(v_nn, float), "the grasp direction v_nn")
    kz = np.cross(Z, v)
    if np.linalg.norm(kz) < 1e-9:
        # v_cs vertical: any horizontal axis works; the one normal to v_nn lands it on ±v_nn
        kz = np.cross(Z, g)
    k = kz / np.linalg.norm(kz)
    alpha = float(np.arctan2(v[2], np.hypot(v[0], v[1])))
    candidates = []
    for use_alpha in (True, False):
        Ra = rotation(k, alpha) if use_alpha else np.eye(3)
        va = Ra @ v
        if np.linalg.norm(va[:2]) < 1e-9:
            continue  # vertical without α: no θ exists
        h = _horizontal_unit(va, "v_cs")
        theta = float(np.arctan2(np.cross(h, g)[2], h @ g))
        pair = sorted([_wrap(theta), _wrap(theta + np.pi)], key=abs)
        for th in pair:
            flipped = not np.isclose(th, _wrap(theta))
            candidates.append((use_alpha, th, flipped, rotation(Z, th) @ Ra))
    for use_alpha, th, flipped, R in candidates:
        T = _transform(R, o_h, o_nn)
        if feasible is None or feasible(T):
            return Alignment(R, T, alpha if use_alpha else 0.0, th, k, flipped, not use_alpha, "cs")
    raise SoftlabError(
        "no feasible CS-alignment: every candidate rotation was refused",
        hint="relax the feasibility check (reach, table clearance) or move the object",
    )


def s_alignment(
    middle_finger: np.ndarray,
    point: np.ndarray,
    v_nn: np.ndarray,
    o_nn: np.ndarray,
) -> Alignment:
    """S-alignment (the thesis's baseline): the middle finger parallel to the grasp direction.

    ``middle_finger``: the hand's distal direction (wrist-frame x) in {W};
    ``point``: the hand point put on ``o_nn`` (the same ``o_h`` as the CS
    alignment, so the two differ in orientation only). Rotates about z only,
    the smaller of θ and θ + π.
    """
    h = _horizontal_unit(np.asarray(middle_finger, float), "the middle-finger direction")
    g = _horizontal_unit(np.asarray(v_nn, float), "the grasp direction v_nn")
    theta = float(np.arctan2(np.cross(h, g)[2], h @ g))
    th = min([_wrap(theta), _wrap(theta + np.pi)], key=abs)
    R = rotation(Z, th)
    return Alignment(R, _transform(R, point, o_nn), 0.0, th, Z.copy(), not np.isclose(th, _wrap(theta)), False, "s")
