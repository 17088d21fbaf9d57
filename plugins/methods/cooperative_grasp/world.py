"""The cooperative-transport world: a rigid box pressed by a human hand against a compliant patch on the robot.

This is the physics the ch. 4 sim devices share (``velocity_arm`` moves the
patch, ``ati_netft`` reads its wrench, ``mocap_pose`` the box's pose,
``patch_contact`` its corners, ``virtual_operator`` gives the operator the
task) and the virtual operator of :mod:`.operator` drives. Model, in the thesis's frame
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

from pydantic import BaseModel, ConfigDict, Field

from softlab.lazyimport import module
from softlab.api import World

from .contact import clip_polygon, polygon_moments  # noqa: F401 (the contact region's geometry, re-exported)
from .operator import Operator, OperatorParams, TaskPath, operator_params
from .rotations import detachment_angles  # noqa: F401 (re-exported)

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

G = 9.81


# -- small rotation helpers (pure, scalar math: faster than numpy for 3-vectors) --
def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrix of a unit quaternion [w, x, y, z]."""
    return np.array(_mat9(q)).reshape(3, 3)


def quat_integrate(q, omega, dt: float):
    """Advance quaternion q by the world-frame angular velocity omega over dt (exact for constant omega)."""
    return _rotate(q, float(omega[0]), float(omega[1]), float(omega[2]), dt)[0]


def _rotate(q, wx: float, wy: float, wz: float, dt: float) -> tuple[tuple, tuple]:
    """:func:`quat_integrate` on floats, with the new rotation matrix (:func:`_mat9`): the substep's form."""
    # world-frame increment: q' = dq * q, renormalised
    n = math.sqrt(wx * wx + wy * wy + wz * wz)
    if n * dt < 1e-15:
        return q, _mat9(q)
    half = 0.5 * n * dt
    s = math.sin(half) / n
    dw, dx, dy, dz = math.cos(half), wx * s, wy * s, wz * s
    w, x, y, z = q
    a = dw * w - dx * x - dy * y - dz * z
    b = dw * x + dx * w + dy * z - dz * y
    c = dw * y - dx * z + dy * w + dz * x
    d = dw * z + dx * y - dy * x + dz * w
    k = 1.0 / math.sqrt(a * a + b * b + c * c + d * d)
    q = (a * k, b * k, c * k, d * k)
    return q, _mat9(q)


def quat_from_axis_angle(axis, angle: float):
    ax = np.asarray(axis, float)
    ax = ax / np.linalg.norm(ax)
    s = math.sin(angle / 2)
    return (math.cos(angle / 2), ax[0] * s, ax[1] * s, ax[2] * s)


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


# -- the simulator -----------------------------------------------------------------
def _polar(A: float, Sx: float, Sy: float, Ixx: float, Iyy: float) -> tuple[float, float]:
    """Polar moment J of a contact region about its centroid and its torsional friction radius rho."""
    ax, ay = Sx / A, Sy / A
    J = max(Ixx + Iyy - A * (ax * ax + ay * ay), 1e-12)
    return J, 0.94 * math.sqrt(J / A)  # rho: 0.937 for a square, 0.943 for a disk (2R/3)


_ZERO3 = (0.0, 0.0, 0.0)
_ZERO6 = (0.0,) * 6


def _mat9(q) -> tuple:
    """Row-major rotation matrix entries of a unit quaternion, as 9 floats."""
    w, x, y, z = q
    return (
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    )


class TransportSim:
    """State and semi-implicit integration of box, patch and hand (this Python is the reference kernel).

    The state is Python floats (numpy's per-call overhead outweighs its
    arithmetic for 3-vectors; the contact region is a polygon, integrated
    exactly). ``step`` runs ch4_kernel.c (:mod:`.fast_kernel`) unless
    SOFTLAB_CH4_KERNEL=reference; code that writes the state sets ``_stale``.
    """

    def __init__(self, options: WorldOptions | None = None):
        self.o = options or WorldOptions()
        l1, l2 = self.o.patch.size
        self._lh = (l1 / 2, l2 / 2)
        # the patch outline, counter-clockwise, plate coordinates
        self._rect = ((-l1 / 2, -l2 / 2), (l1 / 2, -l2 / 2), (l1 / 2, l2 / 2), (-l1 / 2, l2 / 2))
        self._rect_moments = polygon_moments(self._rect)
        self._rect_polar = _polar(*self._rect_moments[:5])
        self._rect_corners = ((-l1 / 2, -l2 / 2), (-l1 / 2, l2 / 2), (l1 / 2, -l2 / 2), (l1 / 2, l2 / 2))
        a, b, c = self.o.box.size
        m = self.o.box.mass
        self.half = (a / 2, b / 2, c / 2)
        self.I_body = m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        self._I = tuple(float(x) for x in self.I_body)
        self.m_box = m
        self.m_eff = m + self.o.hand_mass
        # the options as plain floats, read once (not through the pydantic models every substep)
        p = self.o.patch
        self._ke, self._de = float(p.foundation_modulus), float(p.foundation_damping)
        self._kt, self._ct = float(p.tangential_modulus), float(p.tangential_damping)
        self._mu_s, self._mu_k = float(p.mu_static), float(p.mu_kinetic)
        self._tau = float(self.o.ee_time_constant)
        self._weight = m * self.o.gravity
        self._substeps = int(self.o.substeps)
        self.operator = None
        self.trial_seed = 0  # set by the world's reset; seeds per-trial sensor noise
        from .fast_kernel import Compiled, kernel  # the C substep unless SOFTLAB_CH4_KERNEL asks for the reference

        lib = kernel()
        self._fast, self.kernel = (None, "reference") if lib is None else (Compiled(self, lib), "fast")
        self.reset()

    # -- state -------------------------------------------------------------------
    def reset(self, box_position=None, box_quat=(1.0, 0.0, 0.0, 0.0), plate_gap: float | None = None) -> None:
        c2 = self.half[2]
        gap = self.o.initial_gap if plate_gap is None else plate_gap
        xb = [float(v) for v in (box_position if box_position is not None else (0.0, 0.0, c2))]
        self._qb = tuple(float(v) for v in box_quat)
        self._Rb = _mat9(self._qb)
        self._vb = _ZERO3
        self._wb = _ZERO3
        # the plate faces the box's -z face, parallel to it, `gap` away
        Rb = self._Rb
        off = c2 + gap
        self._xp = (xb[0] - Rb[2] * off, xb[1] - Rb[5] * off, xb[2] - Rb[8] * off)
        self._xb = tuple(xb)
        self._qp = self._qb
        self._Rp = self._Rb
        self._vp = _ZERO3
        self._wp = _ZERO3
        self._cmd = _ZERO6
        self._z = _ZERO3  # bristle: tangential (m, box face axes) and torsional (rad) deflection
        self.slipping = False
        self.t = 0.0
        self.normal_force = 0.0
        self.contact_area = 0.0
        self._corner_fields = None  # the last contact's affine fields, for in_contact
        self._wrench = _ZERO6
        self.hand_wrench = np.zeros(6)
        self._h = 1e-3
        self._stale = True  # the compiled kernel's copy of the state is out of date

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
        # an array's tolist() gives Python floats in one call (iterating it makes numpy scalars)
        tw = tuple(twist.tolist() if type(twist) is np.ndarray else [float(v) for v in twist])
        if len(tw) != 6 or type(tw[0]) is not float:
            tw = tuple(float(v) for v in np.asarray(twist, float).reshape(-1))
            if len(tw) != 6:
                raise ValueError("a twist has 6 components")
        self._cmd = tw

    def plate_pose(self) -> np.ndarray:
        """The plate's pose (4x4, m), a fresh array (the 1 kHz loop asks every cycle: one array, no copy)."""
        (r0, r1, r2, r3, r4, r5, r6, r7, r8), (x, y, z) = self._Rp, self._xp  # from a flat tuple: cheaper for numpy
        return np.array((r0, r1, r2, x, r3, r4, r5, y, r6, r7, r8, z, 0.0, 0.0, 0.0, 1.0)).reshape(4, 4)

    def box_pose(self) -> np.ndarray:
        (r0, r1, r2, r3, r4, r5, r6, r7, r8), (x, y, z) = self._Rb, self._xb  # from a flat tuple, as plate_pose
        return np.array((r0, r1, r2, x, r3, r4, r5, y, r6, r7, r8, z, 0.0, 0.0, 0.0, 1.0)).reshape(4, 4)

    # -- physics -------------------------------------------------------------------
    @property
    def in_contact(self) -> list[bool]:
        """Which patch corners (-,-), (-,+), (+,-), (+,+) touched the box at the last contact evaluation.

        On demand, from the affine fields the contact left (the 1 kHz step only needs the fields' extremes).
        """
        cc = self._corner_fields
        if cc is None:
            return [False] * 4
        d0, a00, a10, d1, a01, a11, dep0, depx, depy, p0, px, py = cc
        hx, hy = self.half[0], self.half[1]
        out = []
        for x, y in self._rect_corners:
            qx, qy = d0 + a00 * x + a10 * y, d1 + a01 * x + a11 * y
            out.append(dep0 + depx * x + depy * y > 0.0 and p0 + px * x + py * y > 0.0
                       and -hx < qx < hx and -hy < qy < hy)
        return out

    def _contact(self) -> tuple[tuple, tuple]:
        """Contact force and moment on the box in the box frame (moment about the box centre); updates the bristle.

        A plate point (x, y) sits at q = x A0 + y A1 + d in the box frame B
        (A0, A1: the plate's axes in B; d: C in B) and moves relative to the
        box's material point there at v = V + Ω × q: all affine in (x, y). The
        pressed face is z = -c/2, so the penetration q_z + c/2 and the
        pressure are affine too.
        """
        # unpacked once: indexing the 9-tuples in every product costs more than the arithmetic
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = self._Rb
        s0, s1, s2, s3, s4, s5, s6, s7, s8 = self._Rp
        # R_rel = R_b^T R_p: entry (i, j) = column i of R_b . column j of R_p
        a00 = r0 * s0 + r3 * s3 + r6 * s6
        a01 = r1 * s0 + r4 * s3 + r7 * s6
        a02 = r2 * s0 + r5 * s3 + r8 * s6
        a10 = r0 * s1 + r3 * s4 + r6 * s7
        a11 = r1 * s1 + r4 * s4 + r7 * s7
        a12 = r2 * s1 + r5 * s4 + r8 * s7
        a20 = r0 * s2 + r3 * s5 + r6 * s8
        a21 = r1 * s2 + r4 * s5 + r7 * s8
        a22 = r2 * s2 + r5 * s5 + r8 * s8
        xp0, xp1, xp2 = self._xp
        xb0, xb1, xb2 = self._xb
        ex, ey, ez = xp0 - xb0, xp1 - xb1, xp2 - xb2
        d0 = r0 * ex + r3 * ey + r6 * ez
        d1 = r1 * ex + r4 * ey + r7 * ez
        d2 = r2 * ex + r5 * ey + r8 * ez
        wp0, wp1, wp2 = self._wp
        wb0, wb1, wb2 = self._wb
        vp0, vp1, vp2 = self._vp
        vb0, vb1, vb2 = self._vb
        wpx = r0 * wp0 + r3 * wp1 + r6 * wp2
        wpy = r1 * wp0 + r4 * wp1 + r7 * wp2
        wpz = r2 * wp0 + r5 * wp1 + r8 * wp2
        Ox = wpx - (r0 * wb0 + r3 * wb1 + r6 * wb2)
        Oy = wpy - (r1 * wb0 + r4 * wb1 + r7 * wb2)
        Oz = wpz - (r2 * wb0 + r5 * wb1 + r8 * wb2)
        gx, gy, gz = vp0 - vb0, vp1 - vb1, vp2 - vb2
        # v_rel(q) = R^T (v_p - v_b) + ω_p,B × (q - d) - ω_b,B × q = V + Ω × q
        Vx = r0 * gx + r3 * gy + r6 * gz - (wpy * d2 - wpz * d1)
        Vy = r1 * gx + r4 * gy + r7 * gz - (wpz * d0 - wpx * d2)
        Vz = r2 * gx + r5 * gy + r8 * gz - (wpx * d1 - wpy * d0)
        # affine fields f(x, y) = f0 + fx x + fy y
        # q: q = x A0 + y A1 + d with A0 = (a00, a01, a02), A1 = (a10, a11, a12)
        hx, hy, hz = self.half
        ke, de = self._ke, self._de
        v0z = Vz + Ox * d1 - Oy * d0
        vxz, vyz = Ox * a01 - Oy * a00, Ox * a11 - Oy * a10  # z of Ω × A0, Ω × A1
        dep0, depx, depy = d2 + hz, a02, a12
        p0, px, py = ke * dep0 + de * v0z, ke * depx + de * vxz, ke * depy + de * vyz
        self._corner_fields = (d0, a00, a10, d1, a01, a11, dep0, depx, depy, p0, px, py)
        self._stale = True  # this (reference) contact moved the bristle: the compiled copy must be refreshed
        # which half-planes cut the patch: a convex patch lies inside a half-plane when all its
        # corners do, i.e. when the affine field's smallest corner value (its extremes over the
        # rectangle |x| <= lx, |y| <= ly) is positive; only the others are clipped
        lx, ly = self._lh
        cut_dep = not (dep0 - abs(depx) * lx - abs(depy) * ly > 0.0)
        cut_p = not (p0 - abs(px) * lx - abs(py) * ly > 0.0)
        ux, vx_ = abs(a00) * lx, abs(a10) * ly
        uy, vy_ = abs(a01) * lx, abs(a11) * ly
        cut_face = not (d0 + ux + vx_ < hx and d0 - ux - vx_ > -hx and d1 + uy + vy_ < hy and d1 - uy - vy_ > -hy)
        if not (cut_dep or cut_p or cut_face):
            A, Sx, Sy, Ixx, Iyy, Ixy = self._rect_moments  # the whole patch presses (the common case)
            polar = self._rect_polar
        else:
            # the contact region: patch ∩ {depth > 0} ∩ {p > 0} ∩ face
            poly = self._rect
            if cut_dep:
                poly = clip_polygon(poly, dep0, depx, depy)
            if cut_p and poly:
                poly = clip_polygon(poly, p0, px, py)
            if cut_face:
                for c0, cx, cy in ((hx - d0, -a00, -a10), (hx + d0, a00, a10),
                                   (hy - d1, -a01, -a11), (hy + d1, a01, a11)):
                    if not poly:
                        break
                    poly = clip_polygon(poly, c0, cx, cy)
            if not poly:
                self.normal_force = 0.0
                self.contact_area = 0.0
                self._z = (0.0, 0.0, 0.0)
                self.slipping = False
                self._wrench = _ZERO6
                return _ZERO3, _ZERO3
            A, Sx, Sy, Ixx, Iyy, Ixy = polygon_moments(poly)
            polar = None
        N = p0 * A + px * Sx + py * Sy  # ∫ p dA
        Px = p0 * Sx + px * Ixx + py * Ixy  # ∫ p x dA
        Py = p0 * Sy + px * Ixy + py * Iyy  # ∫ p y dA
        self.normal_force = N
        self.contact_area = A
        if N <= 1e-12 or A <= 1e-12:
            self._wrench = _ZERO6
            return _ZERO3, _ZERO3
        xc, yc = Px / N, Py / N  # centre of pressure, plate coordinates
        # ∫ q p dA for the normal pressure's moment (q_x, q_y affine; q_z = -c/2 on the face)
        Qx = d0 * N + a00 * Px + a10 * Py
        Qy = d1 * N + a01 * Px + a11 * Py
        # the lumped bristle, driven by the relative motion at the centre of pressure:
        # the tangential relative velocity there, (V + Ω × q)_x,y with q = d + xc A0 + yc A1
        vtx = Vx + Oy * d2 - Oz * d1 + (Oy * a02 - Oz * a01) * xc + (Oy * a12 - Oz * a11) * yc
        vty = Vy + Oz * d0 - Ox * d2 + (Oz * a00 - Ox * a02) * xc + (Oz * a10 - Ox * a12) * yc
        J, rho = polar or _polar(A, Sx, Sy, Ixx, Iyy)
        z0, z1, z2 = self._z
        h = self._h
        z0, z1, z2 = z0 + vtx * h, z1 + vty * h, z2 + Oz * h
        kt = self._kt
        Kt, Kr = kt * A, kt * J
        Fe0, Fe1, Me = Kt * z0, Kt * z1, Kr * z2
        slipping = self.slipping
        mu = self._mu_k if slipping else self._mu_s
        fmax, mmax = mu * N, mu * rho * N
        s2 = (Fe0 * Fe0 + Fe1 * Fe1) / (fmax * fmax) + (Me * Me) / (mmax * mmax)
        if s2 > 1.0:
            k = 1.0 / math.sqrt(s2)  # back onto the limit surface: slip
            z0, z1, z2 = z0 * k, z1 * k, z2 * k
            Ft0, Ft1, Mn = Fe0 * k, Fe1 * k, Me * k
            self.slipping = True
        else:
            ct = self._ct
            Ft0, Ft1, Mn = Fe0 + ct * A * vtx, Fe1 + ct * A * vty, Me + ct * J * Oz
            if slipping:
                fk, mk = self._mu_k * N, self._mu_k * rho * N
                self.slipping = (Fe0 * Fe0 + Fe1 * Fe1) / (fk * fk) + (Me * Me) / (mk * mk) >= 1.0
        self._z = (z0, z1, z2)
        # resultants on the box, frame B, moments about the box centre
        qcx, qcy = d0 + a00 * xc + a10 * yc, d1 + a01 * xc + a11 * yc
        F0, F1, F2 = Ft0, Ft1, N
        M0 = Qy + hz * Ft1  # ∫ q_y p  +  (q_c × F_t)_x, q_c,z = -c/2
        M1 = -Qx - hz * Ft0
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
        if self._fast is not None:
            return self._fast.step(dt)
        n = self._substeps
        if n == 1:
            self._h = dt
            self._substep(dt)
        else:
            h = dt / n
            self._h = h
            for _ in range(n):
                self._substep(h)
        op = self.operator
        if op is not None:
            op.after_step(self, dt)

    def _substep(self, h: float) -> None:
        # end-effector: first-order lag towards the commanded twist
        a = h / (self._tau + h)
        c0, c1, c2, c3, c4, c5 = self._cmd
        v0, v1, v2 = self._vp
        w0, w1, w2 = self._wp
        v0, v1, v2 = v0 + a * (c0 - v0), v1 + a * (c1 - v1), v2 + a * (c2 - v2)
        w0, w1, w2 = w0 + a * (c3 - w0), w1 + a * (c4 - w1), w2 + a * (c5 - w2)
        self._vp = (v0, v1, v2)
        self._wp = (w0, w1, w2)
        (f0, f1, f2), (M0, M1, M2) = self._contact()
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = self._Rb
        # contact force to world
        Fx = r0 * f0 + r1 * f1 + r2 * f2
        Fy = r3 * f0 + r4 * f1 + r5 * f2 - self._weight
        Fz = r6 * f0 + r7 * f1 + r8 * f2
        # moments in the box frame (the rotational dynamics are integrated there)
        op = self.operator
        if op is not None:
            (hx, hy, hzf), (mx, my, mz) = op.impedance(self)
            Fx += hx
            Fy += hy
            Fz += hzf
            # hand moment and the hand force's moment about the centre (the grasp point is
            # on the box's z axis, at +c/2): in B, r = (0, 0, c/2)
            hz = self.half[2]
            fbx = r0 * hx + r3 * hy + r6 * hzf
            fby = r1 * hx + r4 * hy + r7 * hzf
            M0 += r0 * mx + r3 * my + r6 * mz - hz * fby
            M1 += r1 * mx + r4 * my + r7 * mz + hz * fbx
            M2 += r2 * mx + r5 * my + r8 * mz
        # semi-implicit Euler: velocities first, then positions with the new velocities
        k = h / self.m_eff
        vb0, vb1, vb2 = self._vb
        vb0, vb1, vb2 = vb0 + Fx * k, vb1 + Fy * k, vb2 + Fz * k
        wb0, wb1, wb2 = self._wb
        wx = r0 * wb0 + r3 * wb1 + r6 * wb2
        wy = r1 * wb0 + r4 * wb1 + r7 * wb2
        wz = r2 * wb0 + r5 * wb1 + r8 * wb2
        I0, I1, I2 = self._I
        # Euler's equations in the body frame: I dw/dt = M - w x I w
        wx += h * (M0 - (wy * I2 * wz - wz * I1 * wy)) / I0
        wy += h * (M1 - (wz * I0 * wx - wx * I2 * wz)) / I1
        wz += h * (M2 - (wx * I1 * wy - wy * I0 * wx)) / I2
        wb0 = r0 * wx + r1 * wy + r2 * wz
        wb1 = r3 * wx + r4 * wy + r5 * wz
        wb2 = r6 * wx + r7 * wy + r8 * wz
        self._vb = (vb0, vb1, vb2)
        self._wb = (wb0, wb1, wb2)
        xb0, xb1, xb2 = self._xb
        self._xb = (xb0 + vb0 * h, xb1 + vb1 * h, xb2 + vb2 * h)
        self._qb, self._Rb = _rotate(self._qb, wb0, wb1, wb2, h)
        xp0, xp1, xp2 = self._xp
        self._xp = (xp0 + v0 * h, xp1 + v1 * h, xp2 + v2 * h)
        if w0 != 0.0 or w1 != 0.0 or w2 != 0.0:
            self._qp, self._Rp = _rotate(self._qp, w0, w1, w2, h)
        self.t += h

    # -- observations ----------------------------------------------------------------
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
        self._trial: Any = None
        self._participant: Any = None

    bodies = ("box",)  # what motion capture tracks here (the mocap_pose device's sim backend)

    def reset(self, trial: Any = None, participant: Any = None, task: TaskPath | None = None, start=None) -> None:
        """Initial state for a trial (the engine calls it before each); with a task, the operator takes it up."""
        self._trial, self._participant = trial, participant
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

    def begin_task(self, task: TaskPath) -> None:
        """The operator is told the trial's task (the virtual_operator device): the trial's reset, with it."""
        self.reset(self._trial, self._participant, task=task, start=task.start)

    def body_pose(self, name: str) -> np.ndarray:
        """The pose (4x4, m) of a tracked body (:attr:`bodies`), as the sim motion capture reports it."""
        if name != "box":
            raise KeyError(f"the transport world tracks {self.bodies}, not {name!r}")
        return self.sim.box_pose()

    def step(self, dt: float) -> None:
        self.sim.step(dt)

    def stepper(self):
        return self.sim.step  # the clock calls it once per control cycle: no wrapper in between

    @property
    def t(self) -> float:
        return self.sim.t
