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
  the box lags behind the reference or when the operator sees the box tilt
  away from the patch (the instruction "do not lose the contact");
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

import numpy as np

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
        "push": (6.0, 0.10), "grip": (0.8, 0.10), "share": (0.5, 0.10), "speed": (0.032, 0.08),
        "tol": (0.006, 0.15), "lag": (0.02, 0.10), "tilt": (0.06, 0.10),
        "noise": (0.15, 0.15), "react": (0.3, 0.10),
    },
    "naive": {
        "k_lat": (300.0, 0.25), "k_vert": (400.0, 0.25), "k_fore": (600.0, 0.25),
        "yaw": (0.0, 0.25), "zeta": (0.5, 0.15), "k_rot": (15.0, 0.25),
        "push": (6.0, 0.25), "grip": (0.8, 0.25), "share": (0.4, 0.25), "speed": (0.022, 0.20),
        "tol": (0.015, 0.30), "lag": (0.015, 0.25), "tilt": (0.05, 0.25),
        "noise": (0.35, 0.30), "react": (0.6, 0.20),
    },
}
# what practice changes, as (asymptote relative to the start value, trials constant)
_LEARNING = {"speed": (1.5, 2.0), "tol": (0.6, 2.0), "noise": (0.6, 2.0), "lag": (1.4, 2.0)}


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
    for key, (asym, const) in _LEARNING.items():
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
        tilt_gain=1.0,
        noise_force=draw["noise"],
        noise_tau=0.15,
        reaction=draw["react"],
        place_tolerance=0.01,
        place_angle_tolerance=math.radians(5.0),
        settle_max=4.0,
    )


class Operator:
    """The operator's state during one trial: path phase, noise, start and end."""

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
        I_mean = float(np.mean(sim.I_body))
        self.D_r = 2.0 * params.rot_damping_ratio * math.sqrt(params.rot_stiffness * I_mean)
        self.weight = sim.m_box * sim.o.gravity
        self.grasp = np.array([0.0, 0.0, sim.half[2]])  # centre of the far face, box frame
        self.x0 = np.asarray(task.start, float)
        self.delta = np.asarray(task.displacement, float)
        L = task.length
        self.u = self.delta / L if L > 1e-9 else None
        self.axis = np.asarray(task.rotation_axis, float) / np.linalg.norm(task.rotation_axis)
        self.R0 = sim.R_b.copy()
        self.xp0 = sim.x_p.copy()
        eq_len = L + params.rot_radius * abs(task.rotation)
        # minimum-jerk mean speed is length / duration
        self.duration = max(eq_len / params.speed, 1.0)
        self.phase = 0.0
        self.phase_rate = 0.0
        self.noise = np.zeros(6)
        self.started = False
        self.contact_time = 0.0
        self.t_start: float | None = None
        self.t_path_end: float | None = None
        self.t_done: float | None = None
        self.hold = 0.0
        self.x_ref = self.x0.copy()
        self.R_ref = self.R0.copy()

    @property
    def done(self) -> bool:
        return self.t_done is not None

    def reference(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        s, ds = min_jerk(self.phase)
        x = self.x0 + s * self.delta
        R = axis_angle_matrix(self.axis, s * self.task.rotation) @ self.R0
        v = ds * self.phase_rate * self.delta
        w = ds * self.phase_rate * self.task.rotation * self.axis
        return x, R, v, w

    def wrench(self, sim: Any, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hand force and moment on the box (world) and the grasp point relative to the box centre."""
        p = self.p
        t = sim.t
        if not self.started:
            if sim.in_contact.any():
                self.contact_time += h
                if self.contact_time >= p.reaction:
                    self.started = True
                    self.t_start = t
        x_ref, R_ref, v_ref, w_ref = self.reference()
        self.x_ref, self.R_ref = x_ref, R_ref
        R = sim.R_b
        r = R @ self.grasp
        x_G = sim.x_b + r
        w_b = sim.w_b
        v_G = sim.v_b + np.array([w_b[1] * r[2] - w_b[2] * r[1], w_b[2] * r[0] - w_b[0] * r[2], w_b[0] * r[1] - w_b[1] * r[0]])
        x_Gref = x_ref + R_ref @ self.grasp
        e = x_Gref - x_G
        # comfort: deviations off the path are only corrected beyond the tolerance
        if self.u is not None:
            along = float(e @ self.u) * self.u
            perp = e - along
        else:
            along = np.zeros(3)
            perp = e
        n_perp = math.sqrt(float(perp @ perp))
        perp = perp * (max(n_perp - p.tolerance, 0.0) / n_perp) if n_perp > 1e-12 else perp
        # what the operator sees: the gap angle between patch and box
        ax, ay = sim.detachment()
        seen = math.hypot(ax, ay)
        F = self.K @ (along + perp) + self.D @ (v_ref - v_G)
        # grip-load coupling: the operator presses harder the more load they put along the patch
        n_box = R[:, 2]
        F_t = F - float(F @ n_box) * n_box
        push = (p.push + p.grip_load * math.sqrt(float(F_t @ F_t))) * (1.0 + min(seen / p.tilt_scale, 2.0))
        F = F - push * R[:, 2] + np.array([0.0, p.weight_share * self.weight, 0.0])
        rot_err = _rotvec(R_ref @ R.T)
        tilt = math.sqrt(float(rot_err @ rot_err))
        k_r = p.rot_stiffness * (1.0 + p.tilt_gain * tilt / p.tilt_scale)
        M = k_r * rot_err + self.D_r * (w_ref - w_b)
        # band-limited motor noise (Ornstein-Uhlenbeck)
        a = h / p.noise_tau
        sig = np.array([1.0, 1.0, 1.0, 0.05, 0.05, 0.05]) * p.noise_force
        self.noise = self.noise * (1.0 - a) + sig * math.sqrt(2.0 * a) * self.rng.standard_normal(6)
        F = F + self.noise[:3]
        M = M + self.noise[3:]
        # progress along the path: slower when the box lags or the contact is seen to open
        if self.started and self.phase < 1.0:
            # the operator waits for the box and for the robot (the patch's progress along the path)
            lag = 0.0
            if self.u is not None:
                progress = float((x_ref - self.x0) @ self.u)
                lag = max(progress - float((sim.x_b - self.x0) @ self.u),
                          progress - float((sim.x_p - self.xp0) @ self.u), 0.0)
            lag += p.rot_radius * _angle_lag(R_ref, R, self.axis, self.task.rotation)
            g = 1.0 / (1.0 + (lag / p.lag_scale) ** 2) / (1.0 + (seen / p.tilt_scale) ** 2)
            self.phase_rate = g / self.duration
            self.phase = min(self.phase + self.phase_rate * h, 1.0)
            if self.phase >= 1.0:
                self.phase_rate = 0.0
                self.t_path_end = t
        elif self.phase >= 1.0 and not self.done:
            self._check_placed(sim, h)
        return F, M, r

    def _check_placed(self, sim: Any, h: float) -> None:
        p = self.p
        err = float(np.linalg.norm(sim.x_b - self.task.target()))
        ang = math.sqrt(float(np.sum(_rotvec(self.task.target_rotation() @ self.R0 @ sim.R_b.T) ** 2)))
        still = float(np.linalg.norm(sim.v_b)) < 0.005
        if err < p.place_tolerance and ang < p.place_angle_tolerance and still:
            self.hold += h
        else:
            self.hold = 0.0
        if self.hold >= 0.3 or (self.t_path_end is not None and sim.t - self.t_path_end >= p.settle_max):
            self.t_done = sim.t


def _rotvec(R: np.ndarray) -> np.ndarray:
    c = max(-1.0, min(1.0, (R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0))
    ang = math.acos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = math.sin(ang)
    return 0.5 * v if s < 1e-9 else v * (ang / (2 * s))


def _angle_lag(R_ref: np.ndarray, R: np.ndarray, axis: np.ndarray, total: float) -> float:
    """How far (rad) the box's rotation about the task axis lags the reference's."""
    if abs(total) < 1e-9:
        return 0.0
    lag = float(_rotvec(R_ref @ R.T) @ axis) * math.copysign(1.0, total)
    return max(lag, 0.0)
