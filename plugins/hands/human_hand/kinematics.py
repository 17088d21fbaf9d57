"""Kinematics of the 20-DoF paradigmatic human hand (SynGrasp ``SGparadigmatic``; thesis §5.2, Fig. 5.2a).

Each finger is an open chain of four revolute joints described by standard
Denavit–Hartenberg rows ``[alpha, a, theta, d]``: MCP abduction, MCP flexion,
PIP and DIP (for the thumb: TM abduction, TM flexion, MCP and IP). Every
finger base is a translation followed by ``Rz(+90°)``, so that at ``q = 0``
the fingers point along the hand frame's +y axis, +x goes from the thumb
towards the little finger and flexion moves the fingers towards -z (the palm
side). Lengths are metres here (the published table is in mm).

Two implementations that the tests cross-check:

- single configurations and batches in numpy (this module: ``(..., 4)``
  joint arrays broadcast, so one posture and a million postures share the
  same code);
- batches through pytorch-kinematics on the URDF in ``devices/hands``
  (``batch.py``), built from the same table by :func:`urdf_text`.

A "link" ``k`` (1..4) is the segment from the origin of DH frame ``k-1`` to
the origin of frame ``k``; link 4 is the distal phalanx. Points on a link are
given by the fraction of its length from its proximal joint.
"""

from __future__ import annotations

import math

import numpy as np

from softlab.errors import SoftlabError

FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
JOINT_NAMES: tuple[str, ...] = ("abd", "mcp", "pip", "dip")  # thumb: TM abd, TM flex, MCP, IP

_MM = 1e-3
# Standard DH rows [alpha (rad), a (m), theta offset (rad), d (m)] — SGparadigmatic.
DH: dict[str, np.ndarray] = {
    "thumb": np.array([[-math.pi / 2, 0, 0, 0], [0, 25, 0, 0], [math.pi / 2, 15, 0, 0], [0, 10, 0, 0]]),
    "index": np.array([[-math.pi / 2, 0, 0, 0], [0, 37, 0, 0], [0, 30, 0, 0], [0, 15, 0, 0]]),
    "middle": np.array([[-math.pi / 2, 0, 0, 0], [0, 40, 0, 0], [0, 35, 0, 0], [0, 17, 0, 0]]),
    "ring": np.array([[-math.pi / 2, 0, 0, 0], [0, 37, 0, 0], [0, 30, 0, 0], [0, 15, 0, 0]]),
    "little": np.array([[-math.pi / 2, 0, 0, 0], [0, 27, 0, 0], [0, 25, 0, 0], [0, 10, 0, 0]]),
}
for _row in DH.values():
    _row[:, 1] *= _MM
    _row[:, 3] *= _MM

#: finger base positions in the hand frame (m); each base is then rotated Rz(+90°)
BASE_POSITION: dict[str, np.ndarray] = {
    "thumb": np.array([-37.0, 45.0, 0.0]) * _MM,
    "index": np.array([-24.0, 73.0, 0.0]) * _MM,
    "middle": np.array([-8.0, 73.0, 0.0]) * _MM,
    "ring": np.array([8.0, 73.0, 0.0]) * _MM,
    "little": np.array([24.0, 73.0, 0.0]) * _MM,
}
BASE_ROTATION = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # Rz(+90°)

#: Joint limits (rad), [lower, upper] per joint, from typical active ranges of
#: motion of the adult hand (abduction ±20°, MCP −20..90°, PIP 0..110°, DIP
#: 0..90°; thumb ranges widened because the paradigmatic thumb's joints are
#: abstract). They bound the posture search only; the kinematics ignores them.
JOINT_LIMITS: dict[str, np.ndarray] = {
    "thumb": np.radians([[-60.0, 60.0], [-20.0, 90.0], [-10.0, 90.0], [-60.0, 60.0]]),
    "index": np.radians([[-20.0, 20.0], [-20.0, 90.0], [0.0, 110.0], [0.0, 90.0]]),
    "middle": np.radians([[-20.0, 20.0], [-20.0, 90.0], [0.0, 110.0], [0.0, 90.0]]),
    "ring": np.radians([[-20.0, 20.0], [-20.0, 90.0], [0.0, 110.0], [0.0, 90.0]]),
    "little": np.radians([[-20.0, 20.0], [-20.0, 90.0], [0.0, 110.0], [0.0, 90.0]]),
}


def _check_finger(finger: str) -> None:
    if finger not in DH:
        from softlab.errors import did_you_mean

        raise SoftlabError(f"unknown finger '{finger}'", hint=did_you_mean(finger, FINGERS))


def base_transform(finger: str, scale: float | np.ndarray = 1.0) -> np.ndarray:
    """The 4×4 base of a finger in the hand frame; ``scale`` (hand size factor) scales its position."""
    _check_finger(finger)
    scale = np.asarray(scale, dtype=float)
    T = np.zeros(scale.shape + (4, 4))
    T[..., :3, :3] = BASE_ROTATION
    T[..., :3, 3] = scale[..., None] * BASE_POSITION[finger]
    T[..., 3, 3] = 1.0
    return T


def dh_transform(alpha, a, theta, d) -> np.ndarray:
    """Standard DH transform Rz(θ)·Tz(d)·Tx(a)·Rx(α); arguments broadcast, result (..., 4, 4)."""
    alpha, a, theta, d = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (alpha, a, theta, d)))
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0] = ct
    T[..., 0, 1] = -st * ca
    T[..., 0, 2] = st * sa
    T[..., 0, 3] = a * ct
    T[..., 1, 0] = st
    T[..., 1, 1] = ct * ca
    T[..., 1, 2] = -ct * sa
    T[..., 1, 3] = a * st
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = d
    T[..., 3, 3] = 1.0
    return T


def finger_frames(finger: str, q, scale=1.0) -> np.ndarray:
    """DH frames 0..4 of a finger in the hand frame: array (..., 5, 4, 4).

    ``q`` is (..., 4) joint angles (rad); ``scale`` (scalar or (...)) is a hand
    size factor applied to every length of the finger and to its base position.
    """
    _check_finger(finger)
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise SoftlabError(f"{finger}: expected 4 joint angles, got shape {q.shape}")
    batch = q.shape[:-1]
    scale = np.broadcast_to(np.asarray(scale, dtype=float), batch)
    rows = DH[finger]
    frames = np.empty(batch + (5, 4, 4))
    frames[..., 0, :, :] = base_transform(finger, scale)
    for k in range(4):
        alpha, a, theta0, d = rows[k]
        step = dh_transform(alpha, scale * a, q[..., k] + theta0, scale * d)
        frames[..., k + 1, :, :] = frames[..., k, :, :] @ step
    return frames


def fingertip(finger: str, q, scale=1.0) -> np.ndarray:
    """Fingertip position (..., 3) in the hand frame (m)."""
    return finger_frames(finger, q, scale)[..., 4, :3, 3]


def link_point(frames: np.ndarray, link: int, fraction: float) -> np.ndarray:
    """Point at ``fraction`` of link ``link`` (1..4) along its bone line, from frames (..., 5, 4, 4)."""
    if not 1 <= link <= 4:
        raise SoftlabError(f"link must be 1..4, got {link}")
    p0 = frames[..., link - 1, :3, 3]
    p1 = frames[..., link, :3, 3]
    return p0 + float(fraction) * (p1 - p0)


def point_jacobian(frames: np.ndarray, point: np.ndarray, link: int) -> np.ndarray:
    """Geometric Jacobian (..., 6, 4) of a point rigidly attached to link ``link``: rows [v; ω].

    Column j (joint j+1 rotates about z of frame j): v = z_j × (p − o_j),
    ω = z_j, for the joints up to ``link``; zero beyond it.
    """
    batch = frames.shape[:-3]
    J = np.zeros(batch + (6, 4))
    for j in range(link):
        z = frames[..., j, :3, 2]
        o = frames[..., j, :3, 3]
        J[..., :3, j] = np.cross(z, point - o)
        J[..., 3:, j] = z
    return J


def tip_jacobian(finger: str, q, scale=1.0) -> np.ndarray:
    """Position Jacobian (..., 3, 4) of the fingertip (m/rad)."""
    frames = finger_frames(finger, q, scale)
    return point_jacobian(frames, frames[..., 4, :3, 3], 4)[..., :3, :]


def hand_fingertips(q20, scale=1.0) -> dict[str, np.ndarray]:
    """All five fingertips for a 20-vector (thumb, index, middle, ring, little; 4 joints each)."""
    q20 = np.asarray(q20, dtype=float)
    if q20.shape[-1:] != (20,):
        raise SoftlabError(f"expected 20 joint angles, got shape {q20.shape}")
    return {f: fingertip(f, q20[..., 4 * i : 4 * i + 4], scale) for i, f in enumerate(FINGERS)}


# -- URDF ---------------------------------------------------------------------------------------------


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(yaw)·Ry(pitch)·Rx(roll)) of a rotation matrix."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if abs(math.cos(pitch)) < 1e-9:
        roll, yaw = math.atan2(-R[1, 2], R[1, 1]), 0.0
    else:
        roll, yaw = math.atan2(R[2, 1], R[2, 2]), math.atan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def _origin(T: np.ndarray) -> str:
    xyz = " ".join(f"{v:.6g}" for v in T[:3, 3] + 0.0)
    rpy = " ".join(f"{v:.9g}" for v in np.array(_rpy(T[:3, :3])) + 0.0)
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def urdf_text() -> str:
    """The URDF of the paradigmatic hand, generated from :data:`DH` (the file in ``devices/hands``).

    Link ``<finger>_l<k>`` is DH frame k−1 rotated by joint k (before the
    row's Tx(a)·Rx(α), which becomes the next joint's origin), so a point at
    fraction s of link k sits at (s·a_k, 0, 0) in it; ``<finger>_tip`` is DH
    frame 4.
    """
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Paradigmatic 20-DoF human hand (SynGrasp SGparadigmatic DH table), metres and radians.",
        "     Generated by softlab_plugins.hands.human_hand.kinematics.urdf_text(); a test keeps them equal. -->",
        '<robot name="human_hand">',
        '  <link name="palm"/>',
    ]
    for finger in FINGERS:
        rows = DH[finger]
        parent = "palm"
        origin = base_transform(finger)
        for k in range(4):
            child = f"{finger}_l{k + 1}"
            lo, hi = JOINT_LIMITS[finger][k]
            lines += [
                f'  <link name="{child}"/>',
                f'  <joint name="{finger}_{JOINT_NAMES[k]}" type="revolute">',
                f'    <parent link="{parent}"/>',
                f'    <child link="{child}"/>',
                f"    {_origin(origin)}",
                '    <axis xyz="0 0 1"/>',
                f'    <limit lower="{lo:.6f}" upper="{hi:.6f}" effort="1" velocity="10"/>',
                "  </joint>",
            ]
            alpha, a, theta0, d = rows[k]
            # the row's fixed part after the joint rotation; theta0 and d are 0 in this table
            origin = dh_transform(alpha, a, 0.0, d)
            if theta0 or d:
                raise ValueError("urdf_text assumes zero theta offsets and d")
            parent = child
        lines += [
            f'  <link name="{finger}_tip"/>',
            f'  <joint name="{finger}_tip_fixed" type="fixed">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{finger}_tip"/>',
            f"    {_origin(origin)}",
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def finger_origins_axes(finger: str, q, scale=1.0) -> tuple[np.ndarray, np.ndarray]:
    """Frame origins and z axes (each (..., 5, 3)) of a finger: the lean FK for large batches.

    The same DH chain as :func:`finger_frames`, propagated column by column
    (x ← cθ x + sθ y; then Rx(α) mixes y and z) instead of 4×4 products:
    a few element-wise operations per joint, which is what makes 10⁵–10⁶
    postures per second possible in numpy.
    """
    _check_finger(finger)
    q = np.asarray(q, dtype=float)
    batch = q.shape[:-1]
    scale = np.broadcast_to(np.asarray(scale, dtype=float), batch)[..., None]
    x = np.broadcast_to(BASE_ROTATION[:, 0], batch + (3,))
    y = np.broadcast_to(BASE_ROTATION[:, 1], batch + (3,))
    z = np.broadcast_to(BASE_ROTATION[:, 2], batch + (3,))
    p = scale * BASE_POSITION[finger]
    origins, axes = [p], [z]
    for k, (alpha, a, theta0, d) in enumerate(DH[finger]):
        th = q[..., k : k + 1] + theta0
        c, s = np.cos(th), np.sin(th)
        x, y1 = c * x + s * y, c * y - s * x
        p = p + scale * (a * x + d * z)
        ca, sa = math.cos(alpha), math.sin(alpha)
        y, z = ca * y1 + sa * z, ca * z - sa * y1
        origins.append(p)
        axes.append(z)
    return np.stack(origins, axis=-2), np.stack(axes, axis=-2)
