"""The cooperative-transport world: a rigid box pressed by a human hand against a compliant patch on the robot.

This is the physics the ch. 4 sim devices share (the ``velocity_arm`` sim
backend moves the patch, the ``ati_netft`` sim backend reads its wrench) and
the virtual operator of :mod:`.operator` drives. Model, in the thesis's frame
(x to the operator's right, y up, z towards the operator; gravity along -y):

- the box: a 6-DoF rigid body (mass, box inertia, quaternion orientation) with
  the operator's effective hand mass added to its translational inertia;
- the patch: a flat l1 x l2 rectangle on the end-effector lined with an
  elastic foundation (Winkler layer): the local pressure is
  p = k_e * penetration + d_e * penetration rate, never pulling (p >= 0).
  For a rigid plate against a flat face the penetration is affine in the
  patch coordinates, so p is the linear field of Eq. 4.4 wherever it is
  positive; the contact region is the patch clipped by p > 0 and by the
  face's edges (a convex polygon), and the resultants are integrated over it
  exactly (polygon moments by Green's theorem): partial lift-off is exact,
  not a grid artefact;
- friction: a lumped elastic bristle at the centre of pressure (two
  tangential deflections and a torsional one) with an elliptic limit surface
  (|F_t| / mu N)^2 + (M_n / (mu rho N))^2 <= 1 (Howe and Cutkosky's
  ellipsoidal approximation; rho the torsional friction radius of the contact
  region): stick while inside, slip on the boundary (mu_k once slipping,
  mu_s to re-stick). It yields the torsional friction moment m_cz of
  §4.2.2.2;
- the end-effector follows the commanded twist of its contact frame C
  through a first-order lag (the velocity loop of Fig. 4.3);
- the hand: an impedance (stiffness ellipsoid, damping, push, weight share,
  noise) at the grasp point on the far face, computed by the operator model.

Integration is semi-implicit (symplectic) Euler at ``substeps`` per world step;
orientations are unit quaternions. The plate frame P (= the F/T sensor frame,
origin C) coincides with the world frame at rest: z_P is the patch's outward
normal (towards the box and the operator). The wrench the F/T sensor sees is
the wrench the box exerts on the plate, at C, in P.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from softlab.engine.api import World

from .operator import Operator, OperatorParams, TaskPath, operator_params

G = 9.81


# -- small rotation helpers (pure, scalar math: faster than numpy for 3-vectors) --
def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrix of a unit quaternion [w, x, y, z]."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_integrate(q, omega, dt: float):
    """Advance quaternion q by the world-frame angular velocity omega over dt (exact for constant omega)."""
    wx, wy, wz = float(omega[0]), float(omega[1]), float(omega[2])
    n = math.sqrt(wx * wx + wy * wy + wz * wz)
    if n * dt < 1e-15:
        return q
    half = 0.5 * n * dt
    s = math.sin(half) / n
    dw, dx, dy, dz = math.cos(half), wx * s, wy * s, wz * s
    w, x, y, z = q
    # world-frame increment: q' = dq * q
    out = (
        dw * w - dx * x - dy * y - dz * z,
        dw * x + dx * w + dy * z - dz * y,
        dw * y - dx * z + dy * w + dz * x,
        dw * z + dx * y - dy * x + dz * w,
    )
    a, b, c, d = out
    k = 1.0 / math.sqrt(a * a + b * b + c * c + d * d)
    return (a * k, b * k, c * k, d * k)


def quat_from_axis_angle(axis, angle: float):
    ax = np.asarray(axis, float)
    ax = ax / np.linalg.norm(ax)
    s = math.sin(angle / 2)
    return (math.cos(angle / 2), ax[0] * s, ax[1] * s, ax[2] * s)


def detachment_angles(R_plate: np.ndarray, R_box: np.ndarray) -> tuple[float, float]:
    """Angles (rad) between the patch and the box face about the plate's x and y axes.

    The box face's inward normal (box +z) expressed in the plate frame is
    n = (nx, ny, nz); the face is tilted by atan2(-ny, nz) about plate x and
    by atan2(nx, nz) about plate y (zero when the two surfaces are parallel).
    """
    n = R_plate.T @ R_box[:, 2]
    return math.atan2(-n[1], n[2]), math.atan2(n[0], n[2])


# -- options ---------------------------------------------------------------------
class BoxOptions(BaseModel):
    """The transported box."""

    model_config = ConfigDict(extra="forbid")
    size: list[float] = Field(
        [0.33, 0.25, 0.15], min_length=3, max_length=3,
        description="m, [width along x, height along y, depth along z (the plate presses the -z face)]",
    )
    mass: float = Field(0.5, gt=0, description="kg")


class PatchOptions(BaseModel):
    """The compliant rectangular patch on the end-effector (elastic foundation)."""

    model_config = ConfigDict(extra="forbid")
    size: list[float] = Field([0.10, 0.10], min_length=2, max_length=2, description="m, [l1 along x, l2 along y]")
    foundation_modulus: float = Field(
        2.0e6, gt=0, description="Pa/m, k_e: pressure per metre of penetration (E/h of the layer)"
    )
    foundation_damping: float = Field(
        6.0e3, ge=0, description="Pa·s/m, d_e: pressure per m/s of penetration rate"
    )
    tangential_modulus: float = Field(1.5e6, gt=0, description="Pa/m, bristle stiffness per contact area")
    tangential_damping: float = Field(4.0e3, ge=0, description="Pa·s/m, bristle damping per contact area (stick only)")
    mu_static: float = Field(1.0, gt=0, description="static friction coefficient box/patch (rubber on cardboard)")
    mu_kinetic: float = Field(0.9, gt=0, description="kinetic friction coefficient box/patch")


class WorldOptions(BaseModel):
    """Options of the cooperative-transport world."""

    model_config = ConfigDict(extra="forbid")
    box: BoxOptions = Field(default_factory=BoxOptions)
    patch: PatchOptions = Field(default_factory=PatchOptions)
    ee_time_constant: float = Field(0.04, gt=0, description="s, first-order lag of the end-effector velocity loop")
    substeps: int = Field(1, ge=1, le=64, description="physics substeps per world step")
    hand_mass: float = Field(1.0, ge=0, description="kg, the operator's effective hand/arm mass moving with the box")
    initial_gap: float = Field(0.004, ge=0, description="m, patch-to-box gap at the start (the approach)")
    gravity: float = Field(G, ge=0, description="m/s^2")


# -- polygon geometry (contact region) ------------------------------------------------------
def clip_polygon(poly, c0: float, cx: float, cy: float):
    """The part of a convex polygon where c0 + cx x + cy y >= 0 (Sutherland-Hodgman, one half-plane)."""
    vals = [c0 + cx * x + cy * y for x, y in poly]
    if min(vals) >= 0.0:
        return poly
    if max(vals) <= 0.0:
        return ()
    out = []
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        fa, fb = vals[i], vals[(i + 1) % n]
        if fa >= 0.0:
            out.append(a)
        if (fa >= 0.0) != (fb >= 0.0):
            t = fa / (fa - fb)
            out.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
    return tuple(out)


def polygon_moments(poly) -> tuple[float, float, float, float, float, float]:
    """Area and first/second moments (A, ∫x, ∫y, ∫x², ∫y², ∫xy) of a counter-clockwise polygon (Green's theorem)."""
    A = Sx = Sy = Ixx = Iyy = Ixy = 0.0
    n = len(poly)
    for i in range(n):
        x0, y0 = poly[i]
        x1, y1 = poly[(i + 1) % n]
        c = x0 * y1 - x1 * y0
        A += c
        Sx += (x0 + x1) * c
        Sy += (y0 + y1) * c
        Ixx += (x0 * x0 + x0 * x1 + x1 * x1) * c
        Iyy += (y0 * y0 + y0 * y1 + y1 * y1) * c
        Ixy += (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0) * c
    return A / 2, Sx / 6, Sy / 6, Ixx / 12, Iyy / 12, Ixy / 24


# -- the simulator -----------------------------------------------------------------
def _mat9(q) -> tuple:
    """Row-major rotation matrix entries of a unit quaternion, as 9 floats."""
    w, x, y, z = q
    return (
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    )


class TransportSim:
    """State and semi-implicit integration of box, patch and hand.

    The 1 kHz hot path keeps 3-vectors as Python floats: numpy's per-call
    overhead (about a microsecond) outweighs its arithmetic for 3 elements,
    and the contact needs no grid (the region is a polygon with at most eight
    vertices, integrated exactly).
    """

    def __init__(self, options: WorldOptions | None = None):
        self.o = options or WorldOptions()
        l1, l2 = self.o.patch.size
        self._lh = (l1 / 2, l2 / 2)
        # the patch outline, counter-clockwise, plate coordinates
        self._rect = ((-l1 / 2, -l2 / 2), (l1 / 2, -l2 / 2), (l1 / 2, l2 / 2), (-l1 / 2, l2 / 2))
        self._rect_moments = polygon_moments(self._rect)
        self._rect_corners = ((-l1 / 2, -l2 / 2), (-l1 / 2, l2 / 2), (l1 / 2, -l2 / 2), (l1 / 2, l2 / 2))
        a, b, c = self.o.box.size
        m = self.o.box.mass
        self.half = (a / 2, b / 2, c / 2)
        self.I_body = m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        self._I = tuple(float(x) for x in self.I_body)
        self.m_box = m
        self.m_eff = m + self.o.hand_mass
        self.operator = None
        self.trial_seed = 0  # set by the world's reset; seeds per-trial sensor noise
        self.reset()

    # -- state -------------------------------------------------------------------
    def reset(self, box_position=None, box_quat=(1.0, 0.0, 0.0, 0.0), plate_gap: float | None = None) -> None:
        c2 = self.half[2]
        gap = self.o.initial_gap if plate_gap is None else plate_gap
        xb = [float(v) for v in (box_position if box_position is not None else (0.0, 0.0, c2))]
        self._xb = xb
        self._qb = tuple(float(v) for v in box_quat)
        self._Rb = _mat9(self._qb)
        self._vb = [0.0, 0.0, 0.0]
        self._wb = [0.0, 0.0, 0.0]
        # the plate faces the box's -z face, parallel to it, `gap` away
        Rb = self._Rb
        off = c2 + gap
        self._xp = [xb[0] - Rb[2] * off, xb[1] - Rb[5] * off, xb[2] - Rb[8] * off]
        self._qp = self._qb
        self._Rp = self._Rb
        self._vp = [0.0, 0.0, 0.0]
        self._wp = [0.0, 0.0, 0.0]
        self._cmd = (0.0,) * 6
        self._z = [0.0, 0.0, 0.0]  # bristle: tangential (m, box face axes) and torsional (rad) deflection
        self.slipping = False
        self.t = 0.0
        self.normal_force = 0.0
        self.contact_area = 0.0
        self.in_contact = [False] * 4  # the patch corners (-,-), (-,+), (+,-), (+,+) touching the box
        self._wrench = (0.0,) * 6
        self.hand_wrench = np.zeros(6)
        self._h = 1e-3
        self._pose_cache = None

    # numpy views of the state, for observers (the method, the operator's planning, tests)
    x_b = property(lambda s: np.array(s._xb))
    v_b = property(lambda s: np.array(s._vb))
    w_b = property(lambda s: np.array(s._wb))
    x_p = property(lambda s: np.array(s._xp))
    v_p = property(lambda s: np.array(s._vp))
    w_p = property(lambda s: np.array(s._wp))
    R_b = property(lambda s: np.array(s._Rb).reshape(3, 3))
    R_p = property(lambda s: np.array(s._Rp).reshape(3, 3))
    q_b = property(lambda s: s._qb)
    q_p = property(lambda s: s._qp)

    @property
    def wrench_plate(self) -> np.ndarray:
        """What the box exerts on the plate, at C, in the plate frame [f (N), m (N·m)]."""
        return np.array(self._wrench)

    # -- commands ------------------------------------------------------------------
    def command_twist(self, twist) -> None:
        """Commanded twist of the contact frame C, base (world) frame: [v (m/s), omega (rad/s)]."""
        tw = [float(v) for v in twist]
        if len(tw) != 6:
            raise ValueError("a twist has 6 components")
        self._cmd = tuple(tw)

    def plate_pose(self) -> np.ndarray:
        """The plate's pose (4x4, m); a fresh array, built at most once per step (the 1 kHz loop asks every cycle)."""
        T = self._pose_cache
        if T is None:
            Rp, xp = self._Rp, self._xp
            T = np.array(((Rp[0], Rp[1], Rp[2], xp[0]), (Rp[3], Rp[4], Rp[5], xp[1]),
                          (Rp[6], Rp[7], Rp[8], xp[2]), (0.0, 0.0, 0.0, 1.0)))
            self._pose_cache = T
        return T.copy()

    def box_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.R_b
        T[:3, 3] = self._xb
        return T

    # -- physics -------------------------------------------------------------------
    def _contact(self) -> tuple[tuple, tuple]:
        """Contact force and moment on the box in the box frame (moment about the box centre); updates the bristle.

        A plate point (x, y) sits at q = x A0 + y A1 + d in the box frame B
        (A0, A1: the plate's axes in B; d: C in B) and moves relative to the
        box's material point there at v = V + Ω × q: all affine in (x, y). The
        pressed face is z = -c/2, so the penetration q_z + c/2 and the
        pressure are affine too.
        """
        p = self.o.patch
        h = self._h
        Rb, Rp = self._Rb, self._Rp
        # R_rel = R_b^T R_p: entry (i, j) = column i of R_b . column j of R_p
        a00 = Rb[0] * Rp[0] + Rb[3] * Rp[3] + Rb[6] * Rp[6]
        a01 = Rb[1] * Rp[0] + Rb[4] * Rp[3] + Rb[7] * Rp[6]
        a02 = Rb[2] * Rp[0] + Rb[5] * Rp[3] + Rb[8] * Rp[6]
        a10 = Rb[0] * Rp[1] + Rb[3] * Rp[4] + Rb[6] * Rp[7]
        a11 = Rb[1] * Rp[1] + Rb[4] * Rp[4] + Rb[7] * Rp[7]
        a12 = Rb[2] * Rp[1] + Rb[5] * Rp[4] + Rb[8] * Rp[7]
        a20 = Rb[0] * Rp[2] + Rb[3] * Rp[5] + Rb[6] * Rp[8]
        a21 = Rb[1] * Rp[2] + Rb[4] * Rp[5] + Rb[7] * Rp[8]
        a22 = Rb[2] * Rp[2] + Rb[5] * Rp[5] + Rb[8] * Rp[8]
        ex, ey, ez = self._xp[0] - self._xb[0], self._xp[1] - self._xb[1], self._xp[2] - self._xb[2]
        d0 = Rb[0] * ex + Rb[3] * ey + Rb[6] * ez
        d1 = Rb[1] * ex + Rb[4] * ey + Rb[7] * ez
        d2 = Rb[2] * ex + Rb[5] * ey + Rb[8] * ez
        wp, wb, vp, vb = self._wp, self._wb, self._vp, self._vb
        wpx = Rb[0] * wp[0] + Rb[3] * wp[1] + Rb[6] * wp[2]
        wpy = Rb[1] * wp[0] + Rb[4] * wp[1] + Rb[7] * wp[2]
        wpz = Rb[2] * wp[0] + Rb[5] * wp[1] + Rb[8] * wp[2]
        Ox = wpx - (Rb[0] * wb[0] + Rb[3] * wb[1] + Rb[6] * wb[2])
        Oy = wpy - (Rb[1] * wb[0] + Rb[4] * wb[1] + Rb[7] * wb[2])
        Oz = wpz - (Rb[2] * wb[0] + Rb[5] * wb[1] + Rb[8] * wb[2])
        gx, gy, gz = vp[0] - vb[0], vp[1] - vb[1], vp[2] - vb[2]
        # v_rel(q) = R^T (v_p - v_b) + ω_p,B × (q - d) - ω_b,B × q = V + Ω × q
        Vx = Rb[0] * gx + Rb[3] * gy + Rb[6] * gz - (wpy * d2 - wpz * d1)
        Vy = Rb[1] * gx + Rb[4] * gy + Rb[7] * gz - (wpz * d0 - wpx * d2)
        Vz = Rb[2] * gx + Rb[5] * gy + Rb[8] * gz - (wpx * d1 - wpy * d0)
        # affine fields f(x, y) = f0 + fx x + fy y
        # q: q = x A0 + y A1 + d with A0 = (a00, a01, a02), A1 = (a10, a11, a12)
        hx, hy, hz = self.half
        ke, de = p.foundation_modulus, p.foundation_damping
        v0x, v0y, v0z = Vx + Oy * d2 - Oz * d1, Vy + Oz * d0 - Ox * d2, Vz + Ox * d1 - Oy * d0
        vxx, vxy, vxz = Oy * a02 - Oz * a01, Oz * a00 - Ox * a02, Ox * a01 - Oy * a00  # Ω × A0
        vyx, vyy, vyz = Oy * a12 - Oz * a11, Oz * a10 - Ox * a12, Ox * a11 - Oy * a10  # Ω × A1
        dep0, depx, depy = d2 + hz, a02, a12
        p0, px, py = ke * dep0 + de * v0z, ke * depx + de * vxz, ke * depy + de * vyz
        # corner flags (what a participant keeps "in contact"), and which half-planes cut the patch:
        # a convex patch lies inside a half-plane when all its corners do, so only the others are clipped
        corners = []
        cut_dep = cut_p = cut_face = False
        for x, y in self._rect_corners:
            qx, qy = d0 + a00 * x + a10 * y, d1 + a01 * x + a11 * y
            in_dep = dep0 + depx * x + depy * y > 0.0
            in_p = p0 + px * x + py * y > 0.0
            in_face = -hx < qx < hx and -hy < qy < hy
            cut_dep = cut_dep or not in_dep
            cut_p = cut_p or not in_p
            cut_face = cut_face or not in_face
            corners.append(in_dep and in_p and in_face)
        self.in_contact = corners
        if not (cut_dep or cut_p or cut_face):
            moments = self._rect_moments  # the whole patch presses (the common case)
        else:
            # the contact region: patch ∩ {depth > 0} ∩ {p > 0} ∩ face
            planes = []
            if cut_dep:
                planes.append((dep0, depx, depy))
            if cut_p:
                planes.append((p0, px, py))
            if cut_face:
                planes += [(hx - d0, -a00, -a10), (hx + d0, a00, a10), (hy - d1, -a01, -a11), (hy + d1, a01, a11)]
            poly = self._rect
            for c0, cx, cy in planes:
                poly = clip_polygon(poly, c0, cx, cy)
                if not poly:
                    break
            if not poly:
                self.normal_force = 0.0
                self.contact_area = 0.0
                self._z = [0.0, 0.0, 0.0]
                self.slipping = False
                self._wrench = (0.0,) * 6
                return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
            moments = polygon_moments(poly)
        A, Sx, Sy, Ixx, Iyy, Ixy = moments
        N = p0 * A + px * Sx + py * Sy  # ∫ p dA
        Px = p0 * Sx + px * Ixx + py * Ixy  # ∫ p x dA
        Py = p0 * Sy + px * Ixy + py * Iyy  # ∫ p y dA
        self.normal_force = N
        self.contact_area = A
        if N <= 1e-12 or A <= 1e-12:
            self._wrench = (0.0,) * 6
            return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        xc, yc = Px / N, Py / N  # centre of pressure, plate coordinates
        # ∫ q p dA for the normal pressure's moment (q_x, q_y affine; q_z = -c/2 on the face)
        Qx = d0 * N + a00 * Px + a10 * Py
        Qy = d1 * N + a01 * Px + a11 * Py
        # the lumped bristle, driven by the relative motion at the centre of pressure
        vtx = v0x + vxx * xc + vyx * yc
        vty = v0y + vxy * xc + vyy * yc
        ax_, ay_ = Sx / A, Sy / A
        J = max(Ixx + Iyy - A * (ax_ * ax_ + ay_ * ay_), 1e-12)  # polar moment of the region about its centroid
        rho = 0.94 * math.sqrt(J / A)  # torsional friction radius (0.937 square, 0.943 disk: 2R/3)
        z = self._z
        z0, z1, z2 = z[0] + vtx * h, z[1] + vty * h, z[2] + Oz * h
        kt = p.tangential_modulus
        Kt, Kr = kt * A, kt * J
        Fe0, Fe1, Me = Kt * z0, Kt * z1, Kr * z2
        mu = p.mu_kinetic if self.slipping else p.mu_static
        fmax, mmax = mu * N, mu * rho * N
        s2 = (Fe0 * Fe0 + Fe1 * Fe1) / (fmax * fmax) + (Me * Me) / (mmax * mmax)
        if s2 > 1.0:
            k = 1.0 / math.sqrt(s2)  # back onto the limit surface: slip
            z0, z1, z2 = z0 * k, z1 * k, z2 * k
            Ft0, Ft1, Mn = Fe0 * k, Fe1 * k, Me * k
            self.slipping = True
        else:
            ct = p.tangential_damping
            Ft0, Ft1, Mn = Fe0 + ct * A * vtx, Fe1 + ct * A * vty, Me + ct * J * Oz
            if self.slipping:
                fk, mk = p.mu_kinetic * N, p.mu_kinetic * rho * N
                self.slipping = (Fe0 * Fe0 + Fe1 * Fe1) / (fk * fk) + (Me * Me) / (mk * mk) >= 1.0
        self._z = [z0, z1, z2]
        # resultants on the box, frame B, moments about the box centre
        qcx, qcy = d0 + a00 * xc + a10 * yc, d1 + a01 * xc + a11 * yc
        qcz = -hz
        F0, F1, F2 = Ft0, Ft1, N
        M0 = Qy - qcz * Ft1  # ∫ q_y p  +  (q_c × F_t)_x
        M1 = -Qx + qcz * Ft0
        M2 = qcx * Ft1 - qcy * Ft0 + Mn
        # the plate feels the opposite wrench; about C: -(M - d × F), then in plate axes (R_rel^T)
        mx = -(M0 - (d1 * F2 - d2 * F1))
        my = -(M1 - (d2 * F0 - d0 * F2))
        mz = -(M2 - (d0 * F1 - d1 * F0))
        self._wrench = (
            -(a00 * F0 + a01 * F1 + a02 * F2),
            -(a10 * F0 + a11 * F1 + a12 * F2),
            -(a20 * F0 + a21 * F1 + a22 * F2),
            a00 * mx + a01 * my + a02 * mz,
            a10 * mx + a11 * my + a12 * mz,
            a20 * mx + a21 * my + a22 * mz,
        )
        return (F0, F1, F2), (M0, M1, M2)

    def pressure_at(self, x, y) -> np.ndarray:
        """The patch pressure (Pa) at plate coordinates (x, y): the elastic foundation, zero off contact."""
        self._h = self._h or 1e-3
        Rb, Rp = self.R_b, self.R_p
        R_rel = Rb.T @ Rp
        d = Rb.T @ (self.x_p - self.x_b)
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        q = x[..., None] * R_rel[:, 0] + y[..., None] * R_rel[:, 1] + d
        Vrel = Rb.T @ (self.v_p - self.v_b)
        wpB, wbB = Rb.T @ self.w_p, Rb.T @ self.w_b
        v = Vrel + np.cross(wpB, q - d) - np.cross(wbB, q)
        hx, hy, hz = self.half
        depth = q[..., 2] + hz
        pr = self.o.patch.foundation_modulus * depth + self.o.patch.foundation_damping * v[..., 2]
        on = (depth > 0) & (np.abs(q[..., 0]) < hx) & (np.abs(q[..., 1]) < hy)
        return np.where(on, np.maximum(pr, 0.0), 0.0)

    def contact(self) -> tuple[np.ndarray, np.ndarray]:
        """Contact force and moment on the box, world frame (moment about the box centre)."""
        F, M = self._contact()
        Rb = self.R_b
        return Rb @ np.array(F), Rb @ np.array(M)

    def step(self, dt: float) -> None:
        n = self.o.substeps
        h = dt / n
        self._h = h
        for _ in range(n):
            self._substep(h)
        if self.operator is not None:
            self.operator.after_step(self, dt)

    def _substep(self, h: float) -> None:
        # end-effector: first-order lag towards the commanded twist
        a = h / (self.o.ee_time_constant + h)
        c0, c1, c2, c3, c4, c5 = self._cmd
        v0, v1, v2 = self._vp
        w0, w1, w2 = self._wp
        vp = [v0 + a * (c0 - v0), v1 + a * (c1 - v1), v2 + a * (c2 - v2)]
        wp = [w0 + a * (c3 - w0), w1 + a * (c4 - w1), w2 + a * (c5 - w2)]
        self._vp, self._wp = vp, wp
        FB, MB = self._contact()
        Rb = self._Rb
        # contact force to world
        F = [Rb[0] * FB[0] + Rb[1] * FB[1] + Rb[2] * FB[2],
             Rb[3] * FB[0] + Rb[4] * FB[1] + Rb[5] * FB[2] - self.m_box * self.o.gravity,
             Rb[6] * FB[0] + Rb[7] * FB[1] + Rb[8] * FB[2]]
        # moments in the box frame (the rotational dynamics are integrated there)
        Mb = list(MB)
        if self.operator is not None:
            Fh, Mh = self.operator.impedance(self)
            F[0] += Fh[0]
            F[1] += Fh[1]
            F[2] += Fh[2]
            # hand moment and the hand force's moment about the centre (the grasp point is
            # on the box's z axis, at +c/2): in B, r = (0, 0, c/2)
            hz = self.half[2]
            fbx = Rb[0] * Fh[0] + Rb[3] * Fh[1] + Rb[6] * Fh[2]
            fby = Rb[1] * Fh[0] + Rb[4] * Fh[1] + Rb[7] * Fh[2]
            Mb[0] += Rb[0] * Mh[0] + Rb[3] * Mh[1] + Rb[6] * Mh[2] - hz * fby
            Mb[1] += Rb[1] * Mh[0] + Rb[4] * Mh[1] + Rb[7] * Mh[2] + hz * fbx
            Mb[2] += Rb[2] * Mh[0] + Rb[5] * Mh[1] + Rb[8] * Mh[2]
        # semi-implicit Euler: velocities first, then positions with the new velocities
        k = h / self.m_eff
        vb0, vb1, vb2 = self._vb
        vb = [vb0 + F[0] * k, vb1 + F[1] * k, vb2 + F[2] * k]
        wb = self._wb
        wx = Rb[0] * wb[0] + Rb[3] * wb[1] + Rb[6] * wb[2]
        wy = Rb[1] * wb[0] + Rb[4] * wb[1] + Rb[7] * wb[2]
        wz = Rb[2] * wb[0] + Rb[5] * wb[1] + Rb[8] * wb[2]
        I0, I1, I2 = self._I
        # Euler's equations in the body frame: I dw/dt = M - w x I w
        wx += h * (Mb[0] - (wy * I2 * wz - wz * I1 * wy)) / I0
        wy += h * (Mb[1] - (wz * I0 * wx - wx * I2 * wz)) / I1
        wz += h * (Mb[2] - (wx * I1 * wy - wy * I0 * wx)) / I2
        wb = [Rb[0] * wx + Rb[1] * wy + Rb[2] * wz,
              Rb[3] * wx + Rb[4] * wy + Rb[5] * wz,
              Rb[6] * wx + Rb[7] * wy + Rb[8] * wz]
        self._vb, self._wb = vb, wb
        xb = self._xb
        self._xb = [xb[0] + vb[0] * h, xb[1] + vb[1] * h, xb[2] + vb[2] * h]
        self._qb = quat_integrate(self._qb, wb, h)
        self._Rb = _mat9(self._qb)
        xp = self._xp
        self._xp = [xp[0] + vp[0] * h, xp[1] + vp[1] * h, xp[2] + vp[2] * h]
        if wp[0] != 0.0 or wp[1] != 0.0 or wp[2] != 0.0:
            self._qp = quat_integrate(self._qp, wp, h)
            self._Rp = _mat9(self._qp)
        self.t += h
        self._pose_cache = None

    # -- observations ----------------------------------------------------------------
    def corner_contact(self) -> np.ndarray:
        """Which of the patch's four corners press on the box: (-,-), (-,+), (+,-), (+,+) in plate x, y."""
        return np.array(self.in_contact, bool)

    def detachment(self) -> tuple[float, float]:
        """Angles (rad) between patch and box face about the plate's x and y axes."""
        Rb, Rp = self._Rb, self._Rp
        # box z axis (column 2 of R_b) in plate coordinates: R_p^T R_b[:, 2]
        nx = Rp[0] * Rb[2] + Rp[3] * Rb[5] + Rp[6] * Rb[8]
        ny = Rp[1] * Rb[2] + Rp[4] * Rb[5] + Rp[7] * Rb[8]
        nz = Rp[2] * Rb[2] + Rp[5] * Rb[5] + Rp[8] * Rb[8]
        return math.atan2(-ny, nz), math.atan2(nx, nz)


class CooperativeTransportWorld(World):
    """Box, compliant patch, velocity-controlled end-effector and a virtual operator (thesis ch. 4)."""

    name = "cooperative_transport_world"
    summary = "Rigid box on an elastic-foundation patch with stick-slip friction, led by a virtual operator (ch. 4)"
    Options = WorldOptions

    def __init__(self, options: WorldOptions | None = None, seed: int = 0):
        super().__init__(options, seed)
        self.sim = TransportSim(self.options)
        self.operator: Operator | None = None
        self.params: OperatorParams | None = None
        self.task: TaskPath | None = None
        self._last_trial: Any = None

    def reset(self, trial: Any = None, participant: Any = None, task: TaskPath | None = None, start=None) -> None:
        """Initial state for a trial; idempotent. The method passes its task; the engine may call it without."""
        self.sim.reset(box_position=start)
        # per-trial randomness (operator noise, sensor noise) is seeded by the trial, so a resumed
        # run replays exactly what an uninterrupted one would have done
        self.sim.trial_seed = int(getattr(trial, "seed", self.seed) or 0) if trial is not None else int(self.seed)
        self.sim.operator = None
        self.operator = None
        if task is not None and participant is not None:
            self.task = task
            self.params = operator_params(participant, self.options.box.mass)
            seed = int(getattr(trial, "seed", self.seed) or 0)
            self.operator = Operator(self.params, task, self.sim, seed=seed)
            self.sim.operator = self.operator

    def step(self, dt: float) -> None:
        self.sim.step(dt)

    @property
    def t(self) -> float:
        return self.sim.t
