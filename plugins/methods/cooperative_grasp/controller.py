"""The cooperative-grasp force controller with inner velocity loop (thesis Fig. 4.3) as a synchronous step.

One call of :meth:`ForceController.step` per control cycle (1 kHz in
simulation): tare and filter the F/T reading, evaluate Alg. 1 (SP) or Alg. 2
(EP) for e_c, form ξ_d = K_c e_c, bound the twist on its Cartesian norms and
smooth it jerk-limited with ruckig's velocity interface. The step returns the
commanded twist [vx, vy, vz, wx, wy, wz] (m/s, rad/s).

Frames: the raw wrench, the normal and the returned twist are in the patch
frame (origin at the patch centroid C, z along the plate's outward normal,
x, y along its edges; for the flat plate ``normal = (0, 0, 1)``). A caller
with base-frame devices rotates the wrench in and the twist out (both halves
by the plate's orientation). The raw wrench is, by default, what an F/T
sensor reports: the load the object applies to the plate (``wrench_convention
= "load_on_plate"``); the algorithms use its opposite, the wrench the plate
applies to the object (contact.py).

:class:`ControllerOptions` is the pydantic model a method's Options embed, so
``softlab validate`` refuses bad values with their location. Defaults are
chosen for a 0.5 kg box pushed by a person at about 10-30 N with a 10 × 10 cm
plate; docs/ch4_science.md gives the reasons.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from softlab.lazyimport import module
from softlab.errors import DeviceFault, SoftlabError
from softlab_plugins.methods.cooperative_grasp.algorithms import _ep_kernel, patch_kernel_data
from softlab_plugins.methods.cooperative_grasp.contact import (
    polygon_patch,
    rectangle_patch,
    section_modulus,
    torsional_friction_length,
)

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

Method = Literal["sp", "ep"]
_ZERO6 = (0.0,) * 6

#: the smoother aims at this fraction of the velocity bounds: a target that changes while the
#: twist is still accelerating curves its path in velocity space, and the margin keeps that
#: path inside the norm ball, so the hard clip at the bound (a jerk discontinuity) stays rare
TARGET_MARGIN = 0.98


class ControllerOptions(BaseModel):
    """Parameters of the cooperative-grasp force controller (SI units)."""

    model_config = ConfigDict(extra="forbid")

    rate_hz: float = Field(1000.0, gt=0, description="control rate (Hz)")
    f_min: float = Field(5.0, gt=0, description="lower bound of the normal force f_n (N)")
    f_max: float = Field(25.0, gt=0, validate_default=True, description="upper bound of the normal force f_n (N)")
    mu_s: float = Field(0.8, gt=0, description="estimated static friction coefficient mu'_s (plate rubber on the object)")
    c_s: float = Field(0.7, gt=0, le=1, description="safety coefficient on mu_s, in (0, 1]: mu_s = c_s mu'_s")
    mu_t: float | None = Field(
        None, gt=0, description="estimated torsional friction coefficient mu'_t (m); default mu'_s times the patch's mean radius"
    )
    c_t: float = Field(0.7, gt=0, le=1, description="safety coefficient on mu_t, in (0, 1]")
    patch: tuple[float, float] = Field((0.10, 0.10), description="plate sides l1 (along x), l2 (along y) (m)")
    polygon: list[tuple[float, float]] | None = Field(
        None, min_length=3, description="convex patch outline in the patch frame (m); replaces `patch` when given"
    )
    k_mb: float | None = Field(None, gt=0, description="pressure-to-moment gain of Alg. 2 (m^3); default the patch's section modulus")
    k_f: float = Field(0.05, gt=0, description="K_f diagonal (m/s per N), same for SP and EP")
    k_m_sp: float = Field(1.0, gt=0, description="K_m,SP diagonal (rad/s per N*m)")
    k_m_ep: float = Field(3.0, gt=0, description="K_m,EP diagonal (rad/s per N*m)")
    max_linear_velocity: float = Field(0.25, gt=0, description="bound on |v| (m/s)")
    max_angular_velocity: float = Field(0.6, gt=0, description="bound on |omega| (rad/s)")
    max_linear_acceleration: float = Field(1.0, gt=0, description="bound on |dv/dt| (m/s^2)")
    max_angular_acceleration: float = Field(3.0, gt=0, description="bound on |domega/dt| (rad/s^2)")
    max_linear_jerk: float = Field(20.0, gt=0, description="bound on the linear jerk (m/s^3)")
    max_angular_jerk: float = Field(60.0, gt=0, description="bound on the angular jerk (rad/s^3)")
    ft_noise_force: float = Field(0.05, gt=0, description="F/T force noise, rms (N): the filter's measurement noise")
    ft_noise_torque: float = Field(0.0025, gt=0, description="F/T torque noise, rms (N*m)")
    filter_accel_force: float = Field(300.0, gt=0, description="filter process noise: rms rate of change of the force rate (N/s^2)")
    filter_accel_torque: float = Field(15.0, gt=0, description="filter process noise for torques (N*m/s^2)")
    stale_cycles: int = Field(20, ge=1, description="cycles without a new F/T timestamp before a stale-data fault")
    wrench_convention: Literal["load_on_plate", "plate_on_object"] = Field(
        "load_on_plate", description="what the raw wrench is: the sensor's load on the plate, or the plate's wrench on the object"
    )

    # field validators (not one model validator) so that `softlab validate` points at the key
    @field_validator("f_max")
    @classmethod
    def _band(cls, v: float, info: ValidationInfo) -> float:
        f_min = info.data.get("f_min")
        if f_min is not None and not f_min < v:
            raise ValueError(f"f_min ({f_min:g} N) must be below f_max ({v:g} N)")
        return v

    @field_validator("patch")
    @classmethod
    def _sides(cls, v: tuple[float, float]) -> tuple[float, float]:
        if any(not (math.isfinite(s) and s > 0) for s in v):
            raise ValueError(f"patch sides must be positive lengths (m), got {list(v)}")
        return v

    @field_validator("polygon")
    @classmethod
    def _convex(cls, v):
        if v is not None:
            try:
                polygon_patch(v)
            except SoftlabError as exc:
                raise ValueError(exc.message) from None
        return v

    def contact_patch(self):
        """The contact.Patch these options describe."""
        if self.polygon is not None:
            return polygon_patch(self.polygon)
        return rectangle_patch(*self.patch)

    def effective(self) -> dict[str, float]:
        """The values the algorithms use: mu_s = c_s mu'_s, mu_t = c_t mu'_t (m), k_mb (m^3)."""
        patch = self.contact_patch()
        mu_t_est = self.mu_t if self.mu_t is not None else torsional_friction_length(self.mu_s, patch)
        return {
            "mu_s": self.c_s * self.mu_s,
            "mu_t": self.c_t * mu_t_est,
            "k_mb": self.k_mb if self.k_mb is not None else section_modulus(patch),
        }


def options_from(**values) -> ControllerOptions:
    """ControllerOptions from keyword values, turning pydantic's error into a SoftlabError (for CLIs)."""
    from pydantic import ValidationError

    try:
        return ControllerOptions(**values)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err.get("loc", ()))
        msg = err.get("msg", "invalid value").removeprefix("Value error, ")
        raise SoftlabError(f"{where + ': ' if where else ''}{msg}") from None


@lru_cache(maxsize=32)
def steady_state_gain(dt: float, noise: float, accel: float) -> tuple[float, float]:
    """Steady-state Kalman gain (K_pos, K_rate) of a constant-velocity model of one F/T channel.

    Designed with filterpy: state [w, dw/dt], F = [[1, dt], [0, 1]], H = [1, 0],
    R = noise², Q = filterpy's discrete white-noise model with variance
    accel². The covariance recursion is run until the gain stops changing; the
    controller then applies the gain as a fixed-gain (alpha-beta) filter.
    """
    from filterpy.common import Q_discrete_white_noise
    from filterpy.kalman import KalmanFilter

    kf = KalmanFilter(dim_x=2, dim_z=1)
    kf.F = np.array([[1.0, dt], [0.0, 1.0]])
    kf.H = np.array([[1.0, 0.0]])
    kf.R = np.array([[noise * noise]])
    kf.Q = Q_discrete_white_noise(dim=2, dt=dt, var=accel * accel)
    kf.P = np.eye(2) * 1e3 * noise * noise
    prev = np.zeros(2)
    for _ in range(100000):
        kf.predict()
        kf.update(np.array([0.0]))
        gain = kf.K[:, 0].copy()
        if np.max(np.abs(gain - prev)) < 1e-13:
            break
        prev = gain
    return float(gain[0]), float(gain[1])


class Diagnostics:
    """What the last step saw and decided (refreshed every step).

    The vectors are kept as the step's tuples and become arrays when read:
    the 1 kHz loop reads only the scalars, so it never pays for four arrays
    a cycle.
    """

    __slots__ = ("_wrench", "_e_c", "_xi_d", "_twist", "p_min", "f_n", "f_t", "m_n", "fault")

    def __init__(self) -> None:
        self._wrench = self._e_c = self._xi_d = self._twist = (0.0,) * 6
        self.p_min = math.nan  # smallest vertex pressure (Pa); also computed for SP
        self.f_n = 0.0
        self.f_t = 0.0
        self.m_n = 0.0
        self.fault = ""

    # filtered contact wrench, plate on object (N, N·m)
    wrench = property(lambda s: np.array(s._wrench), lambda s, v: setattr(s, "_wrench", tuple(v)))
    # correction [e_f, e_m]
    e_c = property(lambda s: np.array(s._e_c), lambda s, v: setattr(s, "_e_c", tuple(v)))
    # K_c e_c before limits
    xi_d = property(lambda s: np.array(s._xi_d), lambda s, v: setattr(s, "_xi_d", tuple(v)))
    # commanded twist after limits and smoothing
    twist = property(lambda s: np.array(s._twist), lambda s, v: setattr(s, "_twist", tuple(v)))


class ForceController:
    """Force control with inner velocity loop for SP or EP cooperative grasping (thesis §4.3, Fig. 4.3).

    ``ForceController(options, "ep", rate_hz=1000)``; per cycle
    ``twist = ctrl.step(raw_wrench, normal, stamp)`` (``step_floats``: the same
    twist as a tuple, for loops that want no array). ``tare(wrench)`` takes a
    reading as the zero; ``reset()`` clears the filter, the smoother and any
    latched fault (the tare is kept). ``stamp`` is the F/T sample's timestamp
    (s): when it has not advanced for ``options.stale_cycles`` consecutive
    steps, ``step`` raises ``DeviceFault(kind="stale")`` and every later step
    returns a zero twist until ``reset()``.
    """

    def __init__(self, options: ControllerOptions | None = None, method: Method = "ep", rate_hz: float | None = None):
        from ruckig import ControlInterface, InputParameter, OutputParameter, Ruckig, RuckigError

        opts = options or ControllerOptions()
        if method not in ("sp", "ep"):
            raise SoftlabError(f"unknown method '{method}'", hint="use 'sp' (Single Point) or 'ep' (Extended Patch)")
        rate = float(rate_hz if rate_hz is not None else opts.rate_hz)
        if not (math.isfinite(rate) and rate > 0):
            raise SoftlabError(f"rate_hz must be positive, got {rate:g}")
        self.options = opts
        self.method = method
        self.rate_hz = rate
        self.dt = 1.0 / rate
        eff = opts.effective()
        # plain floats for the hot path: no pydantic attribute access per step
        self._f_min, self._f_max = float(opts.f_min), float(opts.f_max)
        self._mu_s, self._mu_t, self._k_mb = eff["mu_s"], eff["mu_t"], eff["k_mb"]
        self._ginv, self._verts = patch_kernel_data(opts.contact_patch())
        self._k_f = float(opts.k_f)
        self._k_m = float(opts.k_m_ep if method == "ep" else opts.k_m_sp)
        self._vmax, self._wmax = float(opts.max_linear_velocity), float(opts.max_angular_velocity)
        self._amax, self._aamax = float(opts.max_linear_acceleration), float(opts.max_angular_acceleration)
        self._jmax, self._jjmax = float(opts.max_linear_jerk), float(opts.max_angular_jerk)
        self._sign = -1.0 if opts.wrench_convention == "load_on_plate" else 1.0
        self._stale_cycles = int(opts.stale_cycles)
        kf = steady_state_gain(self.dt, float(opts.ft_noise_force), float(opts.filter_accel_force))
        km = steady_state_gain(self.dt, float(opts.ft_noise_torque), float(opts.filter_accel_torque))
        self._gf, self._gfr = kf  # position and rate gains of the force channels
        self._gm, self._gmr = km  # and of the torque channels
        self._ep = method == "ep"
        self._vaim, self._waim = self._vmax * TARGET_MARGIN, self._wmax * TARGET_MARGIN
        self._normal_in: tuple | None = None  # the last normal given as a tuple, and its unit vector
        self._normal_unit = (0.0, 0.0, 1.0)
        self.filter_gains = {"force": kf, "torque": km}
        self._bias = [0.0] * 6
        # ruckig: 6 axes, velocity interface, one cycle per step
        self._ruckig_error = RuckigError
        self._otg = Ruckig(6, self.dt)
        self._inp = InputParameter(6)
        self._out = OutputParameter(6)
        self._inp.control_interface = ControlInterface.Velocity
        self.last = Diagnostics()
        # the compiled arithmetic (ch4_kernel.c) and ruckig's step (ch4_smoother.cpp) unless
        # SOFTLAB_CH4_KERNEL asks for this reference
        from .fast_control import ControlKernel
        from .fast_kernel import kernel, smoother

        lib = kernel()
        self._sstale = 2  # the compiled smoother's copy of ruckig's input: 2 all of it, 1 v and a, 0 none
        self._ck, self.kernel = (None, "reference") if lib is None else (ControlKernel(self, lib, smoother()), "fast")
        if self._ck is not None and self._ck.sm is not None:
            self.step_floats = self._ck.step_floats  # the same checks, then one C call: no extra call a cycle
        self.reset()

    # -- state ---------------------------------------------------------------
    def reset(self) -> None:
        """Forget the filter state, the smoother's velocity and any latched fault (the tare stays)."""
        self._x = [0.0] * 6
        self._xd = [0.0] * 6
        self._started = False
        self._v = [0.0] * 6
        self._a = [0.0] * 6
        self._faulted = False
        self._last_stamp: float | None = None
        self._same = 0
        self._kstale = True  # the compiled kernel's filter state and tare are out of date
        self._sstale = 2  # and the compiled smoother's input: all of it
        self.fallback_count = 0  # cycles where ruckig failed with the direction-scaled limits
        self.clip_count = 0  # cycles where the smoothed twist was clipped back onto a norm bound
        inp = self._inp
        inp.current_position = [0.0] * 6
        # unused by the velocity interface, but ruckig compares it to decide whether to recompute, and its
        # constructor leaves it unset: memory garbage (a NaN never equals itself) changed the trajectory
        inp.target_position = [0.0] * 6
        inp.current_velocity = [0.0] * 6
        inp.current_acceleration = [0.0] * 6
        inp.target_acceleration = [0.0] * 6
        inp.max_velocity = [1e3] * 6  # the norm bound is applied to the target instead
        self.last = Diagnostics()

    def tare(self, wrench) -> None:
        """Take ``wrench`` (a raw reading with no contact, N and N·m) as the zero of later readings."""
        w = np.asarray(wrench, dtype=float).reshape(-1)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise SoftlabError("tare needs a finite 6-component wrench")
        self._bias = [float(x) for x in w]
        self._started = False
        self._kstale = True

    @property
    def faulted(self) -> bool:
        return self._faulted

    # -- one cycle -----------------------------------------------------------
    def step(self, raw_wrench, normal, stamp: float | None = None) -> np.ndarray:
        """One control cycle: raw F/T wrench (6) and contact normal (3) in, commanded twist (6) out."""
        return np.array(self.step_floats(raw_wrench, normal, stamp))

    def step_floats(self, raw_wrench, normal, stamp: float | None = None) -> tuple:
        """:meth:`step` with the twist as a tuple of 6 floats (the 1 kHz loop's form: no array per cycle)."""
        if self._faulted:
            return _ZERO6
        if stamp is not None:
            if self._last_stamp is not None and stamp <= self._last_stamp:
                self._same += 1
                if self._same >= self._stale_cycles:
                    self._faulted = True
                    self._halt()
                    self.last.fault = "stale"
                    raise DeviceFault(
                        f"F/T data stale: timestamp {stamp!r} has not advanced for {self._same} cycles",
                        device="ft",
                        kind="stale",
                    )
            else:
                self._same = 0
                self._last_stamp = stamp
        # an array's tolist() gives the six Python floats in one call
        w = raw_wrench.tolist() if type(raw_wrench) is np.ndarray and raw_wrench.ndim == 1 else raw_wrench
        w0, w1, w2, w3, w4, w5 = float(w[0]), float(w[1]), float(w[2]), float(w[3]), float(w[4]), float(w[5])
        if self._ck is not None:
            return self._ck.step(w0, w1, w2, w3, w4, w5, normal)
        sign = self._sign
        b0, b1, b2, b3, b4, b5 = self._bias
        z0, z1, z2 = sign * (w0 - b0), sign * (w1 - b1), sign * (w2 - b2)
        z3, z4, z5 = sign * (w3 - b3), sign * (w4 - b4), sign * (w5 - b5)
        # x * 0 is 0 for every finite x and nan for inf and nan: one test for all six channels
        if z0 * 0.0 + z1 * 0.0 + z2 * 0.0 + z3 * 0.0 + z4 * 0.0 + z5 * 0.0 != 0.0:
            # a corrupt sample must not poison the filter state
            z = [z0, z1, z2, z3, z4, z5]
            self._faulted = True
            self._halt()
            self.last.fault = "wrench"
            raise DeviceFault(f"F/T sample is not finite: {z}", device="ft", kind="fault")
        if not self._started:
            x0, x1, x2, x3, x4, x5 = z0, z1, z2, z3, z4, z5
            self._xd = (0.0,) * 6
            self._started = True
        else:
            # the fixed-gain (alpha-beta) filter, unrolled: force channels share one gain pair,
            # torque channels the other
            dt, gf, gfr, gm, gmr = self.dt, self._gf, self._gfr, self._gm, self._gmr
            x0, x1, x2, x3, x4, x5 = self._x
            d0, d1, d2, d3, d4, d5 = self._xd
            p = x0 + dt * d0
            r = z0 - p
            x0, d0 = p + gf * r, d0 + gfr * r
            p = x1 + dt * d1
            r = z1 - p
            x1, d1 = p + gf * r, d1 + gfr * r
            p = x2 + dt * d2
            r = z2 - p
            x2, d2 = p + gf * r, d2 + gfr * r
            p = x3 + dt * d3
            r = z3 - p
            x3, d3 = p + gm * r, d3 + gmr * r
            p = x4 + dt * d4
            r = z4 - p
            x4, d4 = p + gm * r, d4 + gmr * r
            p = x5 + dt * d5
            r = z5 - p
            x5, d5 = p + gm * r, d5 + gmr * r
            self._xd = (d0, d1, d2, d3, d4, d5)
        self._x = x = (x0, x1, x2, x3, x4, x5)
        if type(normal) is tuple and normal is self._normal_in:
            nx, ny, nz = self._normal_unit  # the same (immutable) normal as last cycle
        else:
            nx, ny, nz = float(normal[0]), float(normal[1]), float(normal[2])
            nn = math.sqrt(nx * nx + ny * ny + nz * nz)
            if not nn > 1e-12:
                self._faulted = True
                self._halt()
                self.last.fault = "normal"
                raise DeviceFault("contact normal is zero or not finite", device="normal", kind="fault")
            nx, ny, nz = nx / nn, ny / nn, nz / nn
            self._normal_in, self._normal_unit = normal, (nx, ny, nz)
        out = _ep_kernel(
            x0, x1, x2, x3, x4, x5, nx, ny, nz,
            self._f_min, self._f_max, self._mu_s, self._mu_t, self._k_mb, self._ginv, self._verts,
        )
        # e_f is the same for both (Alg. 2 line 2); SP's e_m = -m_c (Alg. 1 line 18)
        e = out[:6] if self._ep else (out[0], out[1], out[2], -x3, -x4, -x5)
        kf, km = self._k_f, self._k_m
        xi = (kf * e[0], kf * e[1], kf * e[2], km * e[3], km * e[4], km * e[5])
        twist = tuple(self._smooth(xi))
        last = self.last
        last._wrench, last._e_c, last._xi_d, last._twist = x, e, xi, twist
        last.p_min, last.f_n, last.f_t, last.m_n = out[9], out[6], out[7], out[8]
        return twist

    # -- limits and smoothing ------------------------------------------------
    def _halt(self) -> None:
        self.last.twist = np.zeros(6)
        self._v = [0.0] * 6
        self._a = [0.0] * 6
        self._inp.current_velocity = [0.0] * 6
        self._inp.current_acceleration = [0.0] * 6
        self._sstale = max(self._sstale, 1)  # the compiled smoother's velocity and acceleration too

    def _smooth(self, xi) -> list:
        """Bound |v|, |ω| on the target, then one jerk-limited ruckig step with direction-scaled axis limits.

        ruckig's limits are per axis; scaling them by |Δv_i| / |Δv| (per
        linear and angular group) makes the limits act on the norm of the
        acceleration and jerk of a straight change in velocity. Returns the
        new twist as a list of 6 floats.
        """
        vx, vy, vz, wx, wy, wz = xi
        s = math.sqrt(vx * vx + vy * vy + vz * vz)
        vaim, waim = self._vaim, self._waim
        if s > vaim:
            k = vaim / s
            vx, vy, vz = vx * k, vy * k, vz * k
        s = math.sqrt(wx * wx + wy * wy + wz * wz)
        if s > waim:
            k = waim / s
            wx, wy, wz = wx * k, wy * k, wz * k
        target = [vx, vy, vz, wx, wy, wz]
        v, acur = self._v, self._a
        a0, a1, a2, j0, j1, j2 = _axis_limits(vx - v[0], vy - v[1], vz - v[2], acur[0], acur[1], acur[2],
                                              self._amax, self._jmax)
        a3, a4, a5, j3, j4, j5 = _axis_limits(wx - v[3], wy - v[4], wz - v[5], acur[3], acur[4], acur[5],
                                              self._aamax, self._jjmax)
        return self._otg_step(target, [a0, a1, a2, a3, a4, a5], [j0, j1, j2, j3, j4, j5])

    def _otg_step(self, target: list, amax: list, jerk: list) -> list:
        """ruckig's step towards ``target`` with the axis limits, then the clip back onto the norm bounds."""
        v = self._v
        inp, out = self._inp, self._out
        inp.target_velocity = target
        inp.max_acceleration = amax
        inp.max_jerk = jerk
        try:
            result = int(self._otg.update(inp, out))
        except self._ruckig_error:
            # a rare synchronisation failure with very unequal axis limits: retry once with the
            # unscaled per-axis limits (the norm bound is then only approximate for this cycle)
            self.fallback_count += 1
            inp.max_acceleration = [self._amax] * 3 + [self._aamax] * 3
            inp.max_jerk = [self._jmax] * 3 + [self._jjmax] * 3
            try:
                result = int(self._otg.update(inp, out))
            except self._ruckig_error:
                result = -1
        if result < 0:  # ruckig failed twice: an acceleration-bounded step towards the target
            nv = []
            for i in range(6):
                lim = amax[i] * self.dt
                d = target[i] - v[i]
                nv.append(v[i] + (lim if d > lim else -lim if d < -lim else d))
            acc = [(nv[i] - v[i]) / self.dt for i in range(6)]
            inp.current_velocity = nv
            inp.current_acceleration = acc
        else:
            out.pass_to_input(inp)
            nv = out.new_velocity
            acc = out.new_acceleration
        # a change of target mid-transition curves the path in velocity space, which can
        # poke out of the norm ball by a fraction of a percent: clip it back on the norm
        # and drop the outward part of the acceleration so the next cycle does not push out again
        n0, n1, n2, n3, n4, n5 = nv
        vmax, wmax = self._vmax, self._wmax
        # a cheap screen first (squared norms, with a margin so that it never misses a case the
        # exact test below catches): the clip is rare
        if (n0 * n0 + n1 * n1 + n2 * n2 > vmax * vmax * (1.0 - 1e-9)
                or n3 * n3 + n4 * n4 + n5 * n5 > wmax * wmax * (1.0 - 1e-9)):
            nv, acc = list(nv), list(acc)
            clipped = False
            for lo, lim in ((0, vmax), (3, wmax)):
                s = math.sqrt(nv[lo] ** 2 + nv[lo + 1] ** 2 + nv[lo + 2] ** 2)
                if s > lim:
                    k = lim / s
                    nv[lo], nv[lo + 1], nv[lo + 2] = nv[lo] * k, nv[lo + 1] * k, nv[lo + 2] * k
                    radial = (acc[lo] * nv[lo] + acc[lo + 1] * nv[lo + 1] + acc[lo + 2] * nv[lo + 2]) / (lim * lim)
                    if radial > 0.0:
                        for i in (lo, lo + 1, lo + 2):
                            acc[i] -= radial * nv[i]
                    clipped = True
            if clipped:
                self.clip_count += 1
                inp.current_velocity = nv
                inp.current_acceleration = acc
        self._v = nv
        self._a = acc
        return nv


def _axis_limits(d0: float, d1: float, d2: float, c0: float, c1: float, c2: float, a_lim: float, j_lim: float):
    """Per-axis acceleration and jerk limits of one group (linear or angular) for a change d in velocity.

    Each axis gets the norm bound times |d_i| / |d| (at least 1e-3 of it: ruckig
    refuses zero limits), and never an acceleration limit below the axis's
    present acceleration |c_i|: ruckig's synchronisation can fail when a limit
    sits an ulp under it (the norm was already within the bound).
    """
    dn = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if dn > 1e-12:
        f0, f1, f2 = abs(d0) / dn, abs(d1) / dn, abs(d2) / dn
        f0 = f0 if f0 > 1e-3 else 1e-3
        f1 = f1 if f1 > 1e-3 else 1e-3
        f2 = f2 if f2 > 1e-3 else 1e-3
    else:
        f0 = f1 = f2 = 1e-3
    a0, a1, a2 = a_lim * f0, a_lim * f1, a_lim * f2
    g0 = abs(c0) * (1.0 + 1e-9) + 1e-12
    g1 = abs(c1) * (1.0 + 1e-9) + 1e-12
    g2 = abs(c2) * (1.0 + 1e-9) + 1e-12
    return (a0 if a0 > g0 else g0, a1 if a1 > g1 else g1, a2 if a2 > g2 else g2,
            j_lim * f0, j_lim * f1, j_lim * f2)
