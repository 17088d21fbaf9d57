"""The cooperative-transport world: a rigid box pressed by a human hand against a compliant patch on the robot.

This is the physics the ch. 4 sim devices share (the ``velocity_arm`` sim
backend moves the patch, the ``ati_netft`` sim backend reads its wrench) and
the virtual operator of :mod:`.operator` drives. Model, in the thesis's frame
(x to the operator's right, y up, z towards the operator; gravity along -y):

- the box: a 6-DoF rigid body (mass, box inertia, quaternion orientation) with
  the operator's effective hand mass added to its translational inertia;
- the patch: a flat l1 x l2 rectangle on the end-effector, discretised into a
  grid of cells (midpoint rule). Each cell carries an elastic-foundation
  (Winkler) spring: pressure = k_e * penetration + d_e * penetration rate,
  never pulling (p >= 0). A flat contact therefore yields the linear pressure
  field of Eq. 4.4; partial lift-off is simply cells with no penetration;
- friction: one elastic bristle per cell (stick), capped by Coulomb's law
  |tau| <= mu p (slip; mu_k once a cell slips, mu_s to re-stick): a
  regularised stick-slip model that also produces the torsional friction
  moment m_cz of §4.2.2.2 from the distributed tangential stresses;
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
    k = 1.0 / math.sqrt(sum(c * c for c in out))
    return tuple(c * k for c in out)


def quat_from_axis_angle(axis, angle: float):
    ax = np.asarray(axis, float)
    ax = ax / np.linalg.norm(ax)
    s = math.sin(angle / 2)
    return (math.cos(angle / 2), ax[0] * s, ax[1] * s, ax[2] * s)


def rotvec_from_matrix(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, rad) of a rotation matrix."""
    c = max(-1.0, min(1.0, (R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0))
    ang = math.acos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = math.sin(ang)
    if s < 1e-9:
        return 0.5 * v  # small angle: v = 2 sin(a) axis ~ 2 a axis
    return v * (ang / (2 * s))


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
    grid: list[int] = Field([5, 5], min_length=2, max_length=2, description="cells [nx, ny] of the midpoint rule")
    foundation_modulus: float = Field(
        2.0e6, gt=0, description="Pa/m, k_e: pressure per metre of penetration (E/h of the layer)"
    )
    foundation_damping: float = Field(
        6.0e3, ge=0, description="Pa·s/m, d_e: pressure per m/s of penetration rate"
    )
    tangential_modulus: float = Field(1.5e6, gt=0, description="Pa/m, bristle stiffness per area")
    tangential_damping: float = Field(4.0e3, ge=0, description="Pa·s/m, bristle damping per area (stick only)")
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
class TransportSim:
    """State and semi-implicit integration of box, patch and hand. Plain numpy, no I/O."""

    def __init__(self, options: WorldOptions | None = None):
        self.o = options or WorldOptions()
        p = self.o.patch
        l1, l2 = p.size
        nx, ny = p.grid
        xs = (np.arange(nx) + 0.5) / nx * l1 - l1 / 2
        ys = (np.arange(ny) + 0.5) / ny * l2 - l2 / 2
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        self.grid = np.column_stack([gx.ravel(), gy.ravel()])  # (N, 2) in the plate frame, z = 0
        self.n = self.grid.shape[0]
        self.dA = l1 * l2 / (nx * ny)
        a, b, c = self.o.box.size
        m = self.o.box.mass
        self.half = (a / 2, b / 2, c / 2)
        self.I_body = m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        self.m_box = m
        self.m_eff = m + self.o.hand_mass
        self.operator: Operator | None = None
        self.fault_hook = None
        self.reset()

    # -- state -------------------------------------------------------------------
    def reset(self, box_position=None, box_quat=(1.0, 0.0, 0.0, 0.0), plate_gap: float | None = None) -> None:
        c2 = self.half[2]
        gap = self.o.initial_gap if plate_gap is None else plate_gap
        self.x_b = np.array(box_position if box_position is not None else [0.0, 0.0, c2], float)
        self.q_b = tuple(box_quat)
        self.R_b = quat_to_matrix(self.q_b)
        self.v_b = np.zeros(3)
        self.w_b = np.zeros(3)
        # the plate faces the box's -z face, parallel to it, `gap` away
        self.q_p = self.q_b
        self.R_p = self.R_b.copy()
        self.x_p = self.x_b - self.R_b[:, 2] * (c2 + gap)
        self.v_p = np.zeros(3)
        self.w_p = np.zeros(3)
        self.cmd = np.zeros(6)
        self.u = np.zeros((self.n, 2))  # bristle deflections (box face coordinates)
        self.slipping = np.zeros(self.n, bool)
        self.t = 0.0
        self.pressure = np.zeros(self.n)
        self.wrench_plate = np.zeros(6)  # what the box exerts on the plate, at C, in P
        self.hand_wrench = np.zeros(6)
        self.in_contact = np.zeros(self.n, bool)

    # -- commands ------------------------------------------------------------------
    def command_twist(self, twist) -> None:
        """Commanded twist of the contact frame C, base (world) frame: [v (m/s), omega (rad/s)]."""
        self.cmd = np.asarray(twist, float).reshape(6)

    def plate_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.R_p
        T[:3, 3] = self.x_p
        return T

    def box_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.R_b
        T[:3, 3] = self.x_b
        return T

    # -- physics -------------------------------------------------------------------
    def contact(self) -> tuple[np.ndarray, np.ndarray]:
        """Contact force and moment on the box (world frame, moment about the box centre); updates bristles.

        Everything per cell is computed in the box frame B, where the pressed
        face is the plane z = -c/2.
        """
        p = self.o.patch
        R_bT = self.R_b.T
        R_rel = R_bT @ self.R_p  # plate axes in B
        d = R_bT @ (self.x_p - self.x_b)  # C in B
        q = self.grid @ R_rel[:, :2].T + d  # cell centres in B, (N, 3)
        hx, hy, hz = self.half
        depth = q[:, 2] + hz
        on = (depth > 0.0) & (np.abs(q[:, 0]) < hx) & (np.abs(q[:, 1]) < hy)
        # relative velocity of the plate's material point w.r.t. the box's, in B:
        # v_rel = R^T (v_p - v_b) + (w_p - w_b)_B x q - (w_p)_B x d
        wpB = R_bT @ self.w_p
        wrel = wpB - R_bT @ self.w_b
        V = R_bT @ (self.v_p - self.v_b) - np.array(
            [wpB[1] * d[2] - wpB[2] * d[1], wpB[2] * d[0] - wpB[0] * d[2], wpB[0] * d[1] - wpB[1] * d[0]]
        )
        S = np.array([[0.0, -wrel[2], wrel[1]], [wrel[2], 0.0, -wrel[0]], [-wrel[1], wrel[0], 0.0]])
        v_rel = q @ S.T + V
        pres = np.maximum(p.foundation_modulus * depth + p.foundation_damping * v_rel[:, 2], 0.0) * on
        self.pressure = pres
        self.in_contact = on
        # bristles: the plate drags each stuck cell's bristle along with it
        dt = self._h
        u = (self.u + v_rel[:, :2] * dt) * on[:, None]
        tau = p.tangential_modulus * u
        mag = np.sqrt(tau[:, 0] ** 2 + tau[:, 1] ** 2)
        mu = np.where(self.slipping, p.mu_kinetic, p.mu_static)
        cap = mu * pres
        slip = mag > cap
        scale = np.where(slip, cap / np.maximum(mag, 1e-300), 1.0)
        u *= scale[:, None]
        tau = p.tangential_modulus * u + (p.tangential_damping * (~slip & on))[:, None] * v_rel[:, :2]
        self.u = u
        # a slipping cell re-sticks once its bristle load falls below the kinetic cap
        self.slipping = slip | (self.slipping & (mag >= p.mu_kinetic * pres) & on)
        dA = self.dA
        fx, fy, fz = tau[:, 0] * dA, tau[:, 1] * dA, pres * dA
        F = np.array([fx.sum(), fy.sum(), fz.sum()])
        qx, qy, qz = q[:, 0], q[:, 1], q[:, 2]
        M = np.array([qy @ fz - qz @ fy, qz @ fx - qx @ fz, qx @ fy - qy @ fx])
        # the plate feels the opposite wrench; moment about C: sum (q - d) x (-f) = -(M - d x F)
        dxF = np.array([d[1] * F[2] - d[2] * F[1], d[2] * F[0] - d[0] * F[2], d[0] * F[1] - d[1] * F[0]])
        RrT = R_rel.T
        self.wrench_plate = np.concatenate([-(RrT @ F), -(RrT @ (M - dxF))])
        return self.R_b @ F, self.R_b @ M

    def step(self, dt: float) -> None:
        n = self.o.substeps
        h = dt / n
        self._h = h
        for _ in range(n):
            self._substep(h)

    def _substep(self, h: float) -> None:
        # end-effector: first-order lag towards the commanded twist, then integrate its pose
        a = h / (self.o.ee_time_constant + h)
        self.v_p = self.v_p + a * (self.cmd[:3] - self.v_p)
        self.w_p = self.w_p + a * (self.cmd[3:] - self.w_p)
        F_c, M_c = self.contact()
        F = F_c + np.array([0.0, -self.m_box * self.o.gravity, 0.0])
        M = M_c
        if self.operator is not None:
            Fh, Mh, r = self.operator.wrench(self, h)
            self.hand_wrench = np.concatenate([Fh, Mh])
            F = F + Fh
            # moment of the hand force about the box centre
            M = M + Mh + np.array([r[1] * Fh[2] - r[2] * Fh[1], r[2] * Fh[0] - r[0] * Fh[2], r[0] * Fh[1] - r[1] * Fh[0]])
        # semi-implicit Euler: velocities first, then positions with the new velocities
        self.v_b = self.v_b + F * (h / self.m_eff)
        wB = self.R_b.T @ self.w_b
        I = self.I_body
        MB = self.R_b.T @ M
        Iw = I * wB
        gyro = np.array([wB[1] * Iw[2] - wB[2] * Iw[1], wB[2] * Iw[0] - wB[0] * Iw[2], wB[0] * Iw[1] - wB[1] * Iw[0]])
        wB = wB + (MB - gyro) / I * h
        self.w_b = self.R_b @ wB
        self.x_b = self.x_b + self.v_b * h
        self.q_b = quat_integrate(self.q_b, self.w_b, h)
        self.R_b = quat_to_matrix(self.q_b)
        self.x_p = self.x_p + self.v_p * h
        self.q_p = quat_integrate(self.q_p, self.w_p, h)
        self.R_p = quat_to_matrix(self.q_p)
        self.t += h

    # -- observations ----------------------------------------------------------------
    def corner_contact(self) -> np.ndarray:
        """Which of the patch's four corner cells touch the box (the corners of the midpoint grid)."""
        nx, ny = self.o.patch.grid
        idx = [0, ny - 1, (nx - 1) * ny, nx * ny - 1]
        return self.in_contact[idx]

    def detachment(self) -> tuple[float, float]:
        return detachment_angles(self.R_p, self.R_b)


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
