"""Straight-line Cartesian moves of the wrist: one ruckig time law for position and orientation, IK-checked.

A move goes from pose A to pose B on the straight segment, the orientation
by slerp, both driven by one path phase u in [0, 1] whose time law ruckig
computes (jerk-limited, time-optimal, from rest to rest). ruckig limits each
of its degrees of freedom separately, not the Cartesian norm; so the arm's
norm limits (speed m/s, acceleration m/s², jerk m/s³; the same for the
rotation in rad) are scaled by the move's direction into limits on u:
``v_u = min(v_lin / L, v_rot / θ)`` (L the segment's length, θ the rotation
angle), which is exactly what per-axis limits ``v_lin |Δp_i| / L`` would give
ruckig under phase synchronisation, and keeps the path straight by
construction. :meth:`CartesianMove.brake` replaces the rest of a move with
the shortest stop ruckig finds from the current phase velocity and
acceleration (velocity interface, same limits): a stop halts on the path.

:func:`check_path` samples the segment (every ``step_m`` and ``step_rad``,
at least 10 samples) and solves the IK at each sample warm-started from the
previous one: the move is refused when a sample has no solution inside the
limits or when the joints jump between two samples by more than
``max_joint_step`` (the arm would have to swap its elbow or wrist branch,
which a straight line does not allow).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from softlab.lazyimport import module
from softlab_plugins.arms.chain import Chain, transform

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy


@dataclass(frozen=True)
class CartesianLimits:
    """Norm limits of the wrist's motion (all > 0)."""

    speed: float = 0.25           # m/s
    acceleration: float = 1.0     # m/s²
    jerk: float = 10.0            # m/s³
    angular_speed: float = 1.0    # rad/s
    angular_acceleration: float = 4.0
    angular_jerk: float = 40.0


def slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical interpolation of unit quaternions (w x y z), the shorter way round."""
    d = float(q0 @ q1)
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    th = math.acos(min(1.0, d))
    return (math.sin((1 - s) * th) * q0 + math.sin(s * th) * q1) / math.sin(th)


def quat_angle(q0: np.ndarray, q1: np.ndarray) -> float:
    """The rotation angle (rad, in [0, π]) between two unit quaternions (atan2 of the relative rotation's
    parts: exact near 0, where acos of the dot product loses half the digits)."""
    w0, v0 = q0[0], np.asarray(q0[1:], float)
    w1, v1 = q1[0], np.asarray(q1[1:], float)
    w = w0 * w1 + v0 @ v1  # conj(q0) * q1
    v = w0 * v1 - w1 * v0 - np.cross(v0, v1)
    return 2.0 * math.atan2(float(np.linalg.norm(v)), abs(float(w)))


def _plan_rest_to_rest(limits: tuple[float, float, float]):
    """ruckig's time-optimal law for u: 0 -> 1 from rest to rest under (v, a, j) limits.

    ruckig 0.19 fails ("error in step 1") on inputs within rounding of a
    profile's boundary, where the cruise and the constant-acceleration phases
    both vanish (e.g. v, a, j = 5, 50, 500 computed as 4.999...6, 49.999...6,
    499.999...5); the jerk limit is then lowered by 0.1 % and 1 % (a law a
    little slower, never faster than the limits allow).
    """
    from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory

    v, a, j = limits
    for scale in (1.0, 0.999, 0.99):
        inp = InputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [1.0], [0.0], [0.0]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j * scale]
        traj = Trajectory(1)
        try:
            res = Ruckig(1).calculate(inp, traj)
        except RuckigError:
            continue
        if res in (Result.Working, Result.Finished):
            return traj
    raise ValueError(f"ruckig could not plan a move under the limits {limits}")


class CartesianMove:
    """A straight wrist move from (p0, q0) to (p1, q1) on one ruckig time law; ``at(t)`` samples it."""

    def __init__(self, p0: Any, q0: Any, p1: Any, q1: Any, limits: CartesianLimits, speed: float | None = None):
        self.p0, self.p1 = np.asarray(p0, float), np.asarray(p1, float)
        self.q0, self.q1 = np.asarray(q0, float), np.asarray(q1, float)
        self.length = float(np.linalg.norm(self.p1 - self.p0))
        self.angle = quat_angle(self.q0, self.q1)
        v = limits.speed if speed is None else min(speed, limits.speed)
        lin = (v, limits.acceleration, limits.jerk)
        rot = (limits.angular_speed, limits.angular_acceleration, limits.angular_jerk)
        self.limits = limits
        # the norm limits divided by the distance each part covers: limits on the phase u
        self._u_limits = tuple(min(lin[k] / self.length if self.length > 1e-12 else math.inf,
                                   rot[k] / self.angle if self.angle > 1e-12 else math.inf) for k in range(3))
        self._traj = None
        self._brake_at: float | None = None
        self._brake = None
        self.duration = 0.0
        if self.length < 1e-9 and self.angle < 1e-9:
            return
        self._traj = _plan_rest_to_rest(self._u_limits)
        self.duration = float(self._traj.duration)

    def phase(self, t: float) -> tuple[float, float, float]:
        """(u, du/dt, d²u/dt²) at time t (s) from the move's start; u stays in [0, 1]."""
        if self._brake is not None and t >= self._brake_at:
            tb = min(t - self._brake_at, self._brake.duration)
            u, du, ddu = (x[0] for x in self._brake.at_time(tb))
            return min(max(u, 0.0), 1.0), du, ddu
        if self._traj is None or t >= self.duration:
            return (1.0 if self._traj is not None or self.duration == 0 else 0.0), 0.0, 0.0
        u, du, ddu = (x[0] for x in self._traj.at_time(max(t, 0.0)))
        return min(max(u, 0.0), 1.0), du, ddu

    def at_phase(self, u: float) -> tuple[np.ndarray, np.ndarray]:
        if self.angle < 1e-12:  # a pure translation (the usual move): no slerp to pay for
            return self.p0 + u * (self.p1 - self.p0), self.q1.copy()
        return self.p0 + u * (self.p1 - self.p0), slerp(self.q0, self.q1, u)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The wrist pose (pos, quat) at time t (s) from the move's start."""
        return self.at_phase(self.phase(t)[0])

    def done(self, t: float) -> bool:
        return t >= self.end_time

    @property
    def end_time(self) -> float:
        if self._brake is not None:
            return self._brake_at + self._brake.duration
        return self.duration

    def time_at_phase(self, u: float) -> float:
        """The first time (s) the phase reaches u (no brake): how a sampled path is timed."""
        if self._traj is None:
            return 0.0
        if u <= 0:
            return 0.0
        if u >= 1:
            return self.duration
        t = self._traj.get_first_time_at_position(0, float(u))
        return float(t) if t is not None else self.duration

    def brake(self, t: float) -> None:
        """From time t on, stop as soon as the limits allow, on the path (idempotent once braking).

        Should ruckig fail on the brake (see :func:`_plan_rest_to_rest`), the
        move halts at once where it is: a stop must never fail.
        """
        if self._brake is not None or self._traj is None or t >= self.duration:
            return  # already braking, or nothing left to stop
        from ruckig import ControlInterface, InputParameter, Result, Ruckig, RuckigError, Trajectory

        u, du, ddu = self.phase(t)
        v, a, j = self._u_limits
        brake = None
        for scale in (1.0, 0.999, 0.99):
            inp = InputParameter(1)
            inp.control_interface = ControlInterface.Velocity
            inp.current_position, inp.current_velocity, inp.current_acceleration = [u], [du], [ddu]
            inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
            inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j * scale]
            traj = Trajectory(1)
            try:
                if Ruckig(1).calculate(inp, traj) in (Result.Working, Result.Finished):
                    brake = traj
                    break
            except RuckigError:
                continue
        self._brake, self._brake_at = brake if brake is not None else _Halt(u), t


class _Halt:
    """A brake that holds the phase where it is (ruckig's fallback)."""

    duration = 0.0

    def __init__(self, u: float):
        self.u = u

    def at_time(self, t: float):
        return [self.u], [0.0], [0.0]


def check_path(chain: Chain, move: CartesianMove, q_start: np.ndarray, *, step_m: float = 0.01,
               step_rad: float = 0.05, max_joint_step: float = 0.35) -> tuple[np.ndarray | None, np.ndarray, str | None]:
    """IK along the move, warm-started sample by sample from ``q_start``.

    Returns (joint samples (k, n) or None, their phases (k,), None or the
    reason the arm cannot follow the segment).
    """
    n = max(10, math.ceil(move.length / step_m), math.ceil(move.angle / step_rad))
    us = np.linspace(0.0, 1.0, n + 1)
    qs = np.empty((n + 1, chain.n))
    q = np.asarray(q_start, float)
    for k, u in enumerate(us):
        p, quat = move.at_phase(float(u))
        sol, why = chain.ik(transform(p, quat), q, restarts=0 if k else 4)
        if sol is None:
            at = ", ".join(f"{x:.3f}" for x in p)
            return None, us, f"unreachable: the arm cannot follow the straight path beyond {u:.0%} (wrist at {at} m): {why}"
        jump = float(np.max(np.abs(sol - q))) if k else 0.0
        if jump > max_joint_step:
            return None, us, (f"unreachable on a straight line: at {u:.0%} of the path the joints would jump by "
                              f"{jump:.2f} rad (a change of the arm's branch)")
        qs[k] = q = sol
    return qs, us, None
