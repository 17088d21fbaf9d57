"""The virtual operator of the ch. 4 experiments: an impedance-controlled human hand leading the box.

The operator grasps the centre of the box's far face (the face opposite the
robot's patch) and acts on it through an arm impedance:

    F = K (x_ref - x_G)_comfort + D (v_ref - v_G) - push n_box + w m g y + noise
    M = K_r(tilt) rotvec(R_ref R^T) + D_r (w_ref - w) + noise

- K is the arm's stiffness ellipsoid (principal stiffnesses, major axis along
  the forearm, i.e. towards the operator, rotated by the participant's posture),
  D its damping (damping ratio on the moved mass);
- x_ref follows a minimum-jerk path (10s^3 - 15s^4 + 6s^5) from the start to
  the task's target pose; the path's phase advances at 1/T and slows down when
  the box lags behind the reference, when the operator sees it slide on the
  patch (the robot is not keeping up) or tilt away from the patch (the
  instruction "do not lose the contact");
- comfort versus precision (§4.4.1's instruction): deviations perpendicular to
  the path are corrected only beyond a tolerance (a dead band), because
  correcting them costs effort; a skilled operator's band is narrower;
- the operator pushes the box against the patch (grip force) and carries a
  share of its weight as feed-forward; the rest is friction at the patch;
- band-limited motor noise (Ornstein-Uhlenbeck) on force and moment.

Participants differ through their seed; skilled ones differ less. They learn
with practice: the parameters are a pure function of the participant's seed,
the protocol's model options and the number of completed trials
(``ParticipantState.practice()``), never of the controller a trial runs, so
what differs between SP and EP comes from the contact and the controller only.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, fields
from typing import Any

from softlab.lazyimport import module

from .rotations import rotation_angle

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

SKILLS = ("skilled", "naive")


def min_jerk(phase: float) -> tuple[float, float]:
    """Minimum-jerk profile s(phase) and ds/dphase for phase in [0, 1]."""
    p = min(max(phase, 0.0), 1.0)
    s = p * p * p * (10.0 + p * (-15.0 + 6.0 * p))
    ds = 30.0 * p * p * (1.0 - p) * (1.0 - p)
    return s, ds


@dataclass(frozen=True)
class TaskPath:
    """Start pose of the box centre and the displacement the operator must make."""

    start: tuple[float, float, float]
    displacement: tuple[float, float, float]  # m, world frame
    rotation_axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    rotation: float = 0.0  # rad about rotation_axis (world)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.displacement))

    def target(self) -> np.ndarray:
        return np.asarray(self.start, float) + np.asarray(self.displacement, float)

    def target_rotation(self) -> np.ndarray:
        return axis_angle_matrix(self.rotation_axis, self.rotation)


def axis_angle_matrix(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * (K @ K)


@dataclass(frozen=True)
class OperatorParams:
    """One virtual operator at one point of their learning (SI units)."""

    skill: str
    stiffness: tuple[float, float, float]  # N/m principal stiffnesses: lateral x, vertical y, forearm z
    posture_yaw: float  # rad, rotation of the ellipsoid about the vertical
    damping_ratio: float
    rot_stiffness: float  # N·m/rad
    rot_damping_ratio: float
    push: float  # N, grip force pressing the box on the patch
    grip_load: float  # extra push per newton of load along the patch (grip-load coupling)
    weight_share: float  # fraction of the box weight carried as feed-forward
    speed: float  # m/s, mean speed of the unhindered minimum-jerk movement
    rot_radius: float  # m, converts the rotation into path length for the duration
    tolerance: float  # m, comfort dead band on deviations off the path
    lag_scale: float  # m, lag at which the operator's progress halves
    tilt_scale: float  # rad, seen patch/box angle at which progress halves
    slide_scale: float  # m/s, sliding speed of the box on the patch at which progress halves
    tilt_gain: float  # co-contraction: rotational stiffness grows by this per tilt_scale
    noise_force: float  # N, std of the motor noise force
    noise_tau: float  # s, correlation time of the noise
    reaction: float  # s, from feeling the contact to starting the movement
    place_tolerance: float  # m
    place_angle_tolerance: float  # rad
    settle_max: float  # s, after the path ends the operator places the box within this time

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


# population of each skill level: (mean, relative spread between participants)
_POPULATION: dict[str, dict[str, tuple[float, float]]] = {
    "skilled": {
        "k_lat": (300.0, 0.10), "k_vert": (400.0, 0.10), "k_fore": (600.0, 0.10),
        "yaw": (0.0, 0.10), "zeta": (0.6, 0.05), "k_rot": (20.0, 0.10),
        "push": (6.0, 0.10), "grip": (0.3, 0.10), "share": (0.5, 0.10), "speed": (0.032, 0.08),
        "tol": (0.006, 0.15), "lag": (0.03, 0.10), "tilt": (0.06, 0.10), "slide": (0.01, 0.10),
        "noise": (0.15, 0.15), "react": (0.3, 0.10),
    },
    "naive": {
        "k_lat": (300.0, 0.25), "k_vert": (400.0, 0.25), "k_fore": (600.0, 0.25),
        "yaw": (0.0, 0.25), "zeta": (0.5, 0.15), "k_rot": (15.0, 0.25),
        "push": (6.0, 0.25), "grip": (0.3, 0.25), "share": (0.4, 0.25), "speed": (0.022, 0.20),
        "tol": (0.015, 0.30), "lag": (0.025, 0.25), "tilt": (0.05, 0.25), "slide": (0.008, 0.25),
        "noise": (0.35, 0.30), "react": (0.6, 0.20),
    },
}
# what practice changes, as (asymptote relative to the start value, trials constant): a skilled
# operator has already learned the task (a few per cent left), a naive one improves a lot
_LEARNING = {
    "skilled": {"speed": (1.05, 2.0), "tol": (0.95, 2.0), "noise": (0.95, 2.0), "lag": (1.05, 2.0)},
    "naive": {"speed": (1.5, 2.0), "tol": (0.6, 2.0), "noise": (0.6, 2.0), "lag": (1.4, 2.0)},
}


def _participant_rng(seed: int) -> np.random.Generator:
    # independent of anything but the seed (not Python's salted hash)
    digest = hashlib.sha256(f"ch4-operator:{int(seed)}".encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def operator_params(participant: Any, box_mass: float = 0.5) -> OperatorParams:
    """The operator for a participant state: a pure function of seed, model options and completed trials.

    ``participant.model`` may set ``skill`` ("skilled" | "naive") and override
    any population mean as ``<name>`` (e.g. ``speed: 0.03``). Only the number
    of completed trials enters (``practice()`` with no levels), so the
    controller a trial runs cannot change the operator.
    """
    model = dict(getattr(participant, "model", {}) or {})
    skill = str(model.get("skill", "skilled"))
    if skill not in _POPULATION:
        raise ValueError(f"unknown operator skill {skill!r}; expected one of {SKILLS}")
    pop = dict(_POPULATION[skill])
    rng = _participant_rng(getattr(participant, "seed", 0))
    draw: dict[str, float] = {}
    for key in sorted(pop):
        mean, spread = pop[key]
        mean = float(model.get(key, mean))
        z = float(np.clip(rng.standard_normal(), -2.5, 2.5))
        draw[key] = mean + spread * z if key == "yaw" else mean * math.exp(spread * z)
    k = participant.practice() if hasattr(participant, "practice") else 0
    for key, (asym, const) in _LEARNING[skill].items():
        factor = asym + (1.0 - asym) * math.exp(-k / const)
        draw[key] *= factor
    return OperatorParams(
        skill=skill,
        stiffness=(draw["k_lat"], draw["k_vert"], draw["k_fore"]),
        posture_yaw=draw["yaw"],
        damping_ratio=draw["zeta"],
        rot_stiffness=draw["k_rot"],
        rot_damping_ratio=0.7,
        push=draw["push"],
        grip_load=draw["grip"],
        weight_share=min(max(draw["share"], 0.0), 1.0),
        speed=draw["speed"],
        rot_radius=0.2,
        tolerance=draw["tol"],
        lag_scale=draw["lag"],
        tilt_scale=draw["tilt"],
        slide_scale=draw["slide"],
        tilt_gain=1.0,
        noise_force=draw["noise"],
        noise_tau=0.15,
        reaction=draw["react"],
        place_tolerance=0.01,
        place_angle_tolerance=math.radians(5.0),
        settle_max=4.0,
    )


class Operator:
    """The operator's state during one trial: path phase, noise, start and end.

    Two rates, as in human motor control: the hand's impedance acts on every
    physics step (it is mechanics: muscle and tendon stiffness), while the
    operator's planning (the path's phase, what they see, grip force, noise
    and the decision that the box is placed) updates at ``plan_rate_hz``;
    between planning instants the reference moves on at its planned velocity.
    """

    plan_rate_hz = 100.0

    def __init__(self, params: OperatorParams, task: TaskPath, sim: Any, seed: int = 0):
        self.p = params
        self.task = task
        self.rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0xC4])
        m_move = sim.m_eff
        c, s = math.cos(params.posture_yaw), math.sin(params.posture_yaw)
        V = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        k = np.asarray(params.stiffness, float)
        self.K = V @ np.diag(k) @ V.T
        self.D = V @ np.diag(2.0 * params.damping_ratio * np.sqrt(k * m_move)) @ V.T
        self._K = tuple(float(x) for x in self.K.ravel())
        self._D = tuple(float(x) for x in self.D.ravel())
        I_mean = float(np.mean(sim.I_body))
        self.D_r = 2.0 * params.rot_damping_ratio * math.sqrt(params.rot_stiffness * I_mean)
        self.weight = sim.m_box * sim.o.gravity
        self.hz = sim.half[2]
        self.grasp = np.array([0.0, 0.0, self.hz])  # centre of the far face, box frame
        self.x0 = np.asarray(task.start, float)
        self.delta = np.asarray(task.displacement, float)
        L = task.length
        self.u = self.delta / L if L > 1e-9 else None
        self._u = tuple(float(x) for x in self.u) if self.u is not None else None
        self.axis = np.asarray(task.rotation_axis, float) / np.linalg.norm(task.rotation_axis)
        self.R0 = sim.R_b.copy()
        self.xp0 = sim.x_p.copy()
        eq_len = L + params.rot_radius * abs(task.rotation)
        # minimum-jerk mean speed is length / duration
        self.duration = max(eq_len / params.speed, 1.0)
        self.phase = 0.0
        self.phase_rate = 0.0
        self._noise = (0.0,) * 6
        self._normals: list = []
        self._kn = 0
        self._x0 = tuple(float(v) for v in self.x0)
        self._delta = tuple(float(v) for v in self.delta)
        self._length = L
        self._axis = tuple(float(v) for v in self.axis)
        self._R0 = tuple(float(v) for v in self.R0.ravel())
        self.started = False
        self.contact_time = 0.0
        self.t_start: float | None = None
        self.t_path_end: float | None = None
        self.t_done: float | None = None
        self.hold = 0.0
        self.place_bias = np.zeros(3)  # the visual correction of the placement (see _check_placed)
        self._next_plan = 0.0
        self._since_plan = 0.0
        self._plan_dt = 1.0 / self.plan_rate_hz
        self.push_factor = 1.0
        self.k_rot = params.rot_stiffness
        # the parameters the impedance reads every physics step, as plain attributes
        self._tolerance, self._push, self._grip_load = params.tolerance, params.push, params.grip_load
        self._carried = params.weight_share * self.weight  # the weight share carried as feed-forward
        self.plans = 0
        self._plan(sim)

    @property
    def done(self) -> bool:
        return self.t_done is not None

    def reference(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Box-centre reference pose and its velocity at the current phase."""
        s, ds = min_jerk(self.phase)
        x = self.x0 + s * self.delta
        R = axis_angle_matrix(self.axis, s * self.task.rotation) @ self.R0 if self.task.rotation else self.R0
        v = ds * self.phase_rate * self.delta
        w = ds * self.phase_rate * self.task.rotation * self.axis
        return x, R, v, w

    # -- planning (plan_rate_hz) -------------------------------------------------------
    def _reference9(self) -> tuple:
        """The reference as floats: x (3), R (9, row-major), v (3), w (3); Rodrigues for the rotation."""
        s, ds = min_jerk(self.phase)
        x0, d, R0 = self._x0, self._delta, self._R0
        x = (x0[0] + s * d[0], x0[1] + s * d[1], x0[2] + s * d[2])
        th = self.task.rotation
        if th:
            ax, ay, az = self._axis
            phi = s * th
            c, sn = math.cos(phi), math.sin(phi)
            t = 1.0 - c
            Q = (t * ax * ax + c, t * ax * ay - sn * az, t * ax * az + sn * ay,
                 t * ax * ay + sn * az, t * ay * ay + c, t * ay * az - sn * ax,
                 t * ax * az - sn * ay, t * ay * az + sn * ax, t * az * az + c)
            q0, q1, q2, q3, q4, q5, q6, q7, q8 = Q
            r0, r1, r2, r3, r4, r5, r6, r7, r8 = R0
            # Q R0, row i of Q . column j of R0 (unrolled: a generator here cost a tenth of the plan)
            R = (q0 * r0 + q1 * r3 + q2 * r6, q0 * r1 + q1 * r4 + q2 * r7, q0 * r2 + q1 * r5 + q2 * r8,
                 q3 * r0 + q4 * r3 + q5 * r6, q3 * r1 + q4 * r4 + q5 * r7, q3 * r2 + q4 * r5 + q5 * r8,
                 q6 * r0 + q7 * r3 + q8 * r6, q6 * r1 + q7 * r4 + q8 * r7, q6 * r2 + q7 * r5 + q8 * r8)
        else:
            R = R0
        k = ds * self.phase_rate
        v = (k * d[0], k * d[1], k * d[2])
        kw = k * th
        w = (kw * self._axis[0], kw * self._axis[1], kw * self._axis[2])
        return x, R, v, w

    @staticmethod
    def _vee_error(Rr, Rb) -> tuple[float, float, float]:
        """Small-angle rotation vector of R_ref R_b^T (the vee of its skew part; within 5 % up to 30°)."""
        e21 = Rr[6] * Rb[3] + Rr[7] * Rb[4] + Rr[8] * Rb[5]
        e12 = Rr[3] * Rb[6] + Rr[4] * Rb[7] + Rr[5] * Rb[8]
        e02 = Rr[0] * Rb[6] + Rr[1] * Rb[7] + Rr[2] * Rb[8]
        e20 = Rr[6] * Rb[0] + Rr[7] * Rb[1] + Rr[8] * Rb[2]
        e10 = Rr[3] * Rb[0] + Rr[4] * Rb[1] + Rr[5] * Rb[2]
        e01 = Rr[0] * Rb[3] + Rr[1] * Rb[4] + Rr[2] * Rb[5]
        return 0.5 * (e21 - e12), 0.5 * (e02 - e20), 0.5 * (e10 - e01)

    def _plan(self, sim: Any) -> None:
        p = self.p
        self.plans += 1  # the compiled world copies the impedance's parameters again after each plan
        x, R, v, w = self._reference9()
        self._xref, self._Rref_plain = x, R
        pb = self.place_bias.tolist()  # plain floats: numpy scalars would slow every impedance step
        g = (R[2] * self.hz, R[5] * self.hz, R[8] * self.hz)
        self._xG = (x[0] + pb[0] + g[0], x[1] + pb[1] + g[1], x[2] + pb[2] + g[2])
        self._vG = (v[0] + w[1] * g[2] - w[2] * g[1], v[1] + w[2] * g[0] - w[0] * g[2],
                    v[2] + w[0] * g[1] - w[1] * g[0])
        self._Rref = R
        self._wref = w
        # what the operator sees: the gap angle between patch and box; it makes them press harder
        ax, ay = sim.detachment()
        self.seen = math.hypot(ax, ay)
        self.push_factor = 1.0 + min(self.seen / p.tilt_scale, 2.0)
        ex, ey, ez = self._vee_error(R, sim._Rb)
        tilt = math.sqrt(ex * ex + ey * ey + ez * ez)
        # co-contraction: the arm stiffens against a tilt
        self.k_rot = p.rot_stiffness * (1.0 + p.tilt_gain * tilt / p.tilt_scale)
        # band-limited motor noise (Ornstein-Uhlenbeck), held between planning instants
        if self._kn >= len(self._normals):
            self._normals = self.rng.standard_normal((1024, 6)).tolist()
            self._kn = 0
        z = self._normals[self._kn]
        self._kn += 1
        a = self._plan_dt / p.noise_tau
        keep, kick = 1.0 - a, math.sqrt(2.0 * a) * p.noise_force
        n0, n1, n2, n3, n4, n5 = self._noise
        z0, z1, z2, z3, z4, z5 = z
        kick_m = 0.05 * kick  # the moment channels' share
        self._noise = (n0 * keep + kick * z0, n1 * keep + kick * z1, n2 * keep + kick * z2,
                       n3 * keep + kick_m * z3, n4 * keep + kick_m * z4, n5 * keep + kick_m * z5)
        self._since_plan = 0.0

    @property
    def x_ref(self) -> np.ndarray:
        return np.array(self._xref)

    @property
    def R_ref(self) -> np.ndarray:
        return np.array(self._Rref_plain).reshape(3, 3)

    @property
    def noise(self) -> np.ndarray:
        return np.array(self._noise)

    def after_step(self, sim: Any, dt: float) -> None:
        """Advance the operator's decisions after a world step of dt."""
        p = self.p
        if not self.started:
            if sim.normal_force > 0.0:
                self.contact_time += dt
                if self.contact_time >= p.reaction:
                    self.started = True
                    self.t_start = sim.t
        self._since_plan += dt
        if self._since_plan + 1e-12 < self._plan_dt:
            return
        self.plan_due(sim)

    def plan_due(self, sim: Any) -> None:
        """The rest of :meth:`after_step` once a plan is due: progress or placement, then the plan (the
        compiled batch of cycles, trial.py, runs the part before it in C and calls this)."""
        p = self.p
        step = self._since_plan
        if self.started and self.phase < 1.0:
            # progress along the path: slower when the box lags the reference, when it is seen
            # sliding on the patch (the robot is not keeping up) or the contact opening
            lag = 0.0
            u = self._u
            if u is not None:
                progress = min_jerk(self.phase)[0] * self._length
                xb, x0 = sim._xb, self._x0
                box = (xb[0] - x0[0]) * u[0] + (xb[1] - x0[1]) * u[1] + (xb[2] - x0[2]) * u[2]
                lag = max(progress - box, 0.0)
            th = self.task.rotation
            if th:
                ex, ey, ez = self._vee_error(self._Rref_plain, sim._Rb)
                a0, a1, a2 = self._axis
                lag += p.rot_radius * max((ex * a0 + ey * a1 + ez * a2) * math.copysign(1.0, th), 0.0)
            vb, vp, Rp = sim._vb, sim._vp, sim._Rp
            dx, dy, dz = vb[0] - vp[0], vb[1] - vp[1], vb[2] - vp[2]
            rx = Rp[0] * dx + Rp[3] * dy + Rp[6] * dz
            ry = Rp[1] * dx + Rp[4] * dy + Rp[7] * dz
            slide = math.sqrt(rx * rx + ry * ry)
            g = 1.0 / ((1.0 + (lag / p.lag_scale) ** 2) * (1.0 + (self.seen / p.tilt_scale) ** 2)
                       * (1.0 + (slide / p.slide_scale) ** 2))
            self.phase_rate = g / self.duration
            self.phase = min(self.phase + self.phase_rate * step, 1.0)
            if self.phase >= 1.0:
                self.phase_rate = 0.0
                self.t_path_end = sim.t
        elif self.phase >= 1.0 and not self.done:
            self._check_placed(sim, step)
        self._plan(sim)

    # -- impedance (every physics step) ---------------------------------------------------
    def impedance(self, sim: Any) -> tuple[tuple, tuple]:
        """Hand force and moment on the box (world frame; the force acts at the grasp point)."""
        # every physics step: the state comes unpacked into locals (cheaper than indexing)
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = sim._Rb
        hz = self.hz
        # grasp point r = R_b (0, 0, c/2) and its velocity
        rx, ry, rz = r2 * hz, r5 * hz, r8 * hz
        xb0, xb1, xb2 = sim._xb
        vb0, vb1, vb2 = sim._vb
        wb0, wb1, wb2 = sim._wb
        tau = self._since_plan
        xG0, xG1, xG2 = self._xG
        vG0, vG1, vG2 = self._vG
        ex = xG0 + vG0 * tau - (xb0 + rx)
        ey = xG1 + vG1 * tau - (xb1 + ry)
        ez = xG2 + vG2 * tau - (xb2 + rz)
        dvx = vG0 - (vb0 + wb1 * rz - wb2 * ry)
        dvy = vG1 - (vb1 + wb2 * rx - wb0 * rz)
        dvz = vG2 - (vb2 + wb0 * ry - wb1 * rx)
        # comfort: deviations off the path are only corrected beyond the tolerance
        u = self._u
        if u is not None:
            u0, u1, u2 = u
            s = ex * u0 + ey * u1 + ez * u2
            ax_, ay_, az_ = s * u0, s * u1, s * u2
        else:
            ax_ = ay_ = az_ = 0.0
        px, py, pz = ex - ax_, ey - ay_, ez - az_
        n_perp = math.sqrt(px * px + py * py + pz * pz)
        k = max(n_perp - self._tolerance, 0.0) / n_perp if n_perp > 1e-12 else 0.0
        ex, ey, ez = ax_ + k * px, ay_ + k * py, az_ + k * pz
        K0, K1, K2, K3, K4, K5, K6, K7, K8 = self._K
        D0, D1, D2, D3, D4, D5, D6, D7, D8 = self._D
        Fx = K0 * ex + K1 * ey + K2 * ez + D0 * dvx + D1 * dvy + D2 * dvz
        Fy = K3 * ex + K4 * ey + K5 * ez + D3 * dvx + D4 * dvy + D5 * dvz
        Fz = K6 * ex + K7 * ey + K8 * ez + D6 * dvx + D7 * dvy + D8 * dvz
        # grip-load coupling: the operator presses harder the more load they put along the patch
        fn = Fx * r2 + Fy * r5 + Fz * r8
        tx, ty, tz = Fx - fn * r2, Fy - fn * r5, Fz - fn * r8
        push = (self._push + self._grip_load * math.sqrt(tx * tx + ty * ty + tz * tz)) * self.push_factor
        n0, n1, n2, n3, n4, n5 = self._noise
        Fx += -push * r2 + n0
        Fy += -push * r5 + self._carried + n1
        Fz += -push * r8 + n2
        # rotational impedance: rotvec(R_ref R_b^T), small-angle (vee of the skew part) form
        q0, q1, q2, q3, q4, q5, q6, q7, q8 = self._Rref
        # only the off-diagonal entries of E = R_ref R_b^T are needed: E_ij = row i of R_ref . row j of R_b
        e21 = q6 * r3 + q7 * r4 + q8 * r5
        e12 = q3 * r6 + q4 * r7 + q5 * r8
        e02 = q0 * r6 + q1 * r7 + q2 * r8
        e20 = q6 * r0 + q7 * r1 + q8 * r2
        e10 = q3 * r0 + q4 * r1 + q5 * r2
        e01 = q0 * r3 + q1 * r4 + q2 * r5
        kr, dr = 0.5 * self.k_rot, self.D_r
        wr0, wr1, wr2 = self._wref
        F = (Fx, Fy, Fz)
        M = (kr * (e21 - e12) + dr * (wr0 - wb0) + n3,
             kr * (e02 - e20) + dr * (wr1 - wb1) + n4,
             kr * (e10 - e01) + dr * (wr2 - wb2) + n5)
        sim.hand_wrench = (F, M)
        return F, M

    def _check_placed(self, sim: Any, h: float) -> None:
        p = self.p
        # placing precisely: the operator looks at the box and shifts their hand until it sits on the
        # target (a slow visual loop, 0.5 s time constant): what the hand's springs and the comfort
        # band left over during the transport is removed here
        e = self.task.target() - sim.x_b
        self.place_bias = self.place_bias + e * (h / 0.5)
        err = float(np.linalg.norm(e))
        ang = rotation_angle(self.task.target_rotation() @ self.R0 @ sim.R_b.T)
        still = float(np.linalg.norm(sim.v_b)) < 0.005
        if err < p.place_tolerance and ang < p.place_angle_tolerance and still:
            self.hold += h
        else:
            self.hold = 0.0
        if self.hold >= 0.3 or (self.t_path_end is not None and sim.t - self.t_path_end >= p.settle_max):
            self.t_done = sim.t
