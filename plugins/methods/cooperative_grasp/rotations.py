"""Rotation vector (axis × angle) of a rotation matrix, accurate at every angle in [0, π].

The recorded plate orientation and the box's angle to its target (ch. 4) are
rotation vectors. The textbook formula θ = acos((tr R − 1) / 2) cannot
resolve θ near 0 or near π (cos θ is flat there), and its axis
(R − Rᵀ) / (2 sin θ) vanishes at π: a box turned half a turn off its target
would read as on target. Here R goes through its unit quaternion (Shepperd's
method: the largest of w, x, y, z is taken from a square root, the others from
sums and differences of entries, so no division by a small number), and
θ = 2·atan2(|q_xyz|, q_w), which is accurate everywhere.

Pure Python on 9 floats: the control loop calls it at the recording rate, and a
NumPy call per 3×3 costs more than the arithmetic.
"""

from __future__ import annotations

import math

from softlab.lazyimport import module

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy


def rotvec9(r0: float, r1: float, r2: float, r3: float, r4: float, r5: float,
            r6: float, r7: float, r8: float) -> tuple[float, float, float]:
    """Rotation vector (rad; norm in [0, π]) of a rotation matrix given as its 9 entries, row-major."""
    tr = r0 + r4 + r8
    big = max(tr, r0, r4, r8)
    if big == tr:
        w = 0.5 * math.sqrt(max(0.0, 1.0 + tr))
        f = 0.25 / w
        x, y, z = (r7 - r5) * f, (r2 - r6) * f, (r3 - r1) * f
    elif big == r0:
        x = 0.5 * math.sqrt(max(0.0, 1.0 + r0 - r4 - r8))
        f = 0.25 / x
        w, y, z = (r7 - r5) * f, (r1 + r3) * f, (r2 + r6) * f
    elif big == r4:
        y = 0.5 * math.sqrt(max(0.0, 1.0 - r0 + r4 - r8))
        f = 0.25 / y
        w, x, z = (r2 - r6) * f, (r1 + r3) * f, (r5 + r7) * f
    else:
        z = 0.5 * math.sqrt(max(0.0, 1.0 - r0 - r4 + r8))
        f = 0.25 / z
        w, x, y = (r3 - r1) * f, (r2 + r6) * f, (r5 + r7) * f
    if w < 0.0:  # q and −q are the same rotation: take the one with θ ≤ π
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0.0:
        return (0.0, 0.0, 0.0)
    k = 2.0 * math.atan2(n, w) / n
    return (x * k, y * k, z * k)


def rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector of a 3×3 rotation matrix (see :func:`rotvec9`)."""
    return np.array(rotvec9(*np.asarray(R, float).ravel().tolist()))


def rotation_angle(R: np.ndarray) -> float:
    """Angle (rad, in [0, π]) of a 3×3 rotation matrix."""
    return math.hypot(*rotvec9(*np.asarray(R, float).ravel().tolist()))


def detachment_angles(R_plate: np.ndarray, R_box: np.ndarray) -> tuple[float, float]:
    """Angles (rad) between the patch and the box face about the plate's x and y axes.

    The box face's inward normal (box +z) expressed in the plate frame is
    n = (nx, ny, nz); the face is tilted by atan2(-ny, nz) about plate x and
    by atan2(nx, nz) about plate y (zero when the two surfaces are parallel).
    """
    n = R_plate.T @ R_box[:, 2]
    return math.atan2(-n[1], n[2]), math.atan2(n[0], n[2])
