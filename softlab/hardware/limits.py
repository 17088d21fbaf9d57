"""Safety limits enforced in the core: guard proxies that stand between methods and devices.

A method never holds a raw device: the rig hands it a guard proxy that has
the same methods (so the device Protocols still match) and checks every
command against the merged limits before it reaches the device:

- ``command_twist``: the linear and angular parts are clamped on their norm
  (direction kept) to ``max_linear_velocity`` / ``max_angular_velocity``; the
  change of the linear part is clamped on its norm to
  ``max_linear_acceleration × Δt`` (Δt from the run's clock since the last
  command, so a step from rest becomes a ramp); finally, at or beyond a face of
  the workspace box, the velocity components that would leave it are zeroed
  (the workspace wins over the acceleration limit: stopping an axis at a
  face is always allowed).
- ``set_current`` / ``set_pressure``: every element is clipped to the
  magnitude ``max_current`` (A) / ``max_pressure`` (Pa), sign kept.
- ``read`` of a force/torque sensor: a force (torque) norm beyond
  ``max_force`` (``max_torque``) raises ``DeviceFault(kind="limit")``.

Every hit is counted and reported through ``on_limit(role, limit, requested,
applied)``, which the engine turns into an event of kind "limit". After an
emergency stop the guards are latched: any command raises EmergencyStop and
reaches no device until the next trial.
"""

from __future__ import annotations

import math
import threading
from collections import Counter
from typing import Any, Callable

from softlab.errors import DeviceFault, Location, ProtocolError, Problem

LIMIT_FIELDS = (
    "max_linear_velocity",
    "max_angular_velocity",
    "max_linear_acceleration",
    "max_force",
    "max_torque",
    "max_current",
    "max_pressure",
)
OnLimit = Callable[[str, str, Any, Any], None]
_EPS = 1e-12


def merge_limits(*sources, where: Location | None = None):
    """Merge limits; the tighter wins (smaller maxima, intersection of workspace boxes)."""
    from softlab.protocol.schema import Limits

    out: dict[str, Any] = {}
    lo: list[float] | None = None
    hi: list[float] | None = None
    for lim in sources:
        if lim is None:
            continue
        for f in LIMIT_FIELDS:
            v = getattr(lim, f)
            if v is not None:
                out[f] = v if out.get(f) is None else min(out[f], v)
        if lim.workspace_min is not None:
            lo = list(lim.workspace_min) if lo is None else [max(a, b) for a, b in zip(lo, lim.workspace_min)]
            hi = list(lim.workspace_max) if hi is None else [min(a, b) for a, b in zip(hi, lim.workspace_max)]
    if lo is not None and hi is not None:
        if any(a >= b for a, b in zip(lo, hi)):
            raise ProtocolError([
                Problem(
                    f"the workspace boxes of the protocol's safety and the device's limits do not overlap "
                    f"(intersection min {lo}, max {hi})",
                    where or Location(),
                    "make the device's workspace_min/workspace_max lie inside the protocol's safety box",
                )
            ])
        out["workspace_min"], out["workspace_max"] = lo, hi
    return Limits(**out)


def _clip_magnitude(value, bound: float):
    """Clip a scalar or each element of an array to |x| <= bound, keeping the sign."""
    import numpy as np

    if not np.all(np.isfinite(np.asarray(value, dtype=float))):
        raise DeviceFault(f"non-finite command {value!r}", kind="limit")

    if np.ndim(value) == 0:
        x = float(value)
        return max(-bound, min(bound, x)), abs(x) > bound
    a = np.asarray(value, dtype=float)
    clipped = np.clip(a, -bound, bound)
    return clipped, bool(np.any(np.abs(a) > bound))


# numpy, imported by the first guard rather than with this module (the CLI imports it at start-up);
# held here because an import statement in the per-cycle path costs more than the check it serves
_np: Any = None
_F8: Any = None


def _numpy():
    global _np, _F8
    if _np is None:
        import numpy

        _np, _F8 = numpy, numpy.dtype(numpy.float64)
    return _np


def _floats(value: Any) -> list[float]:
    """A command or reading as a flat list of Python floats.

    A 1-D float64 array's ``tolist()`` is one call; a list or tuple of numbers
    is converted element by element; anything else goes through numpy (nested
    sequences are flattened, as ``np.asarray(value, float).reshape(-1)`` does).
    """
    np = _np or _numpy()
    t = type(value)
    if t is np.ndarray:
        if value.ndim == 1 and value.dtype is _F8:
            return value.tolist()
    elif t is list or t is tuple:
        try:
            return [float(x) for x in value]
        except TypeError:  # nested: flatten like numpy
            pass
    return np.asarray(value, dtype=float).reshape(-1).tolist()


class LimitGuard:
    """The checks for one device. Stateless except for the last command (acceleration) and the latch.

    The checks run on plain floats: a 6-vector costs less in Python scalars
    than in numpy's per-call overhead, and the guard stands in every 1 kHz
    cycle of a control loop. The limits are read once into floats when they
    are set (``guard.limits = ...`` re-reads them).
    """

    def __init__(self, device: Any, role: str, limits, clock: Any, on_limit: OnLimit | None = None):
        self.device = device
        self.role = role
        self.limits = limits
        self.clock = clock
        self.on_limit = on_limit
        self.counts: Counter = Counter()
        self.latched = False
        # held while a command is checked and sent, so that once latch() returns no command
        # that passed the check can still be on its way to the device
        self.lock = threading.RLock()
        self.reset()

    @property
    def limits(self):
        return self._limits

    @limits.setter
    def limits(self, lim) -> None:
        self._limits = lim

        def num(name: str) -> float | None:
            v = getattr(lim, name, None)
            return None if v is None else float(v)

        self._vmax, self._wmax, self._amax = num("max_linear_velocity"), num("max_angular_velocity"), num(
            "max_linear_acceleration")
        self._fmax, self._mmax = num("max_force"), num("max_torque")
        lo, hi = getattr(lim, "workspace_min", None), getattr(lim, "workspace_max", None)
        self._box = None if lo is None else (tuple(float(x) for x in lo), tuple(float(x) for x in hi))

    def latch(self, timeout: float = 0.05) -> None:
        """Refuse every further command. Waits briefly for a command in flight; never blocks for long
        (a device stuck in a write must not delay the safe state)."""
        got = self.lock.acquire(timeout=timeout)
        try:
            self.latched = True
        finally:
            if got:
                self.lock.release()

    def reset(self) -> None:
        """A new trial: the arm is at rest now (safe state), the latch is released."""
        self._v_last = (0.0, 0.0, 0.0)
        self._t_last = self.clock.now() if self.clock is not None else 0.0
        self.latched = False

    def _hit(self, limit: str, requested: Any, applied: Any) -> None:
        self.counts[limit] += 1
        if self.on_limit is not None:
            self.on_limit(self.role, limit, requested, applied)

    def _check_latch(self) -> None:
        if self.latched:
            from softlab.engine.api import EmergencyStop

            raise EmergencyStop(f"emergency stop: command to '{self.role}' refused")

    # -- commands ------------------------------------------------------------
    def command_twist(self, *a, **k) -> None:
        with self.lock:
            return self._command_twist(*a, **k)

    def _command_twist(self, twist: Any) -> None:
        np = _np or _numpy()
        if self.latched:
            self._check_latch()
        tw = _floats(twist)
        if len(tw) != 6:
            raise ValueError(f"a twist has 6 components [vx, vy, vz, wx, wy, wz], got {len(tw)}")
        v0, v1, v2, w0, w1, w2 = tw
        # x * 0 is 0 for every finite x and nan for inf and nan: one test for all six
        if v0 * 0.0 + v1 * 0.0 + v2 * 0.0 + w0 * 0.0 + w1 * 0.0 + w2 * 0.0 != 0.0:
            raise DeviceFault(f"non-finite twist command {tw}", device=self.role, kind="limit")
        vmax = self._vmax
        if vmax is not None:
            n = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            if n > vmax:
                k = vmax / n
                v0, v1, v2 = v0 * k, v1 * k, v2 * k
                self._hit("max_linear_velocity", n, self._limits.max_linear_velocity)
        wmax = self._wmax
        if wmax is not None:
            n = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
            if n > wmax:
                k = wmax / n
                w0, w1, w2 = w0 * k, w1 * k, w2 * k
                self._hit("max_angular_velocity", n, self._limits.max_angular_velocity)
        now = self.clock.now() if self.clock is not None else 0.0
        amax = self._amax
        if amax is not None:
            dt = now - self._t_last
            if dt < 0.0:
                dt = 0.0
            l0, l1, l2 = self._v_last
            d0, d1, d2 = v0 - l0, v1 - l1, v2 - l2
            n = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            allowed = amax * dt
            if n > allowed + _EPS:
                k = allowed / n
                v0, v1, v2 = l0 + d0 * k, l1 + d1 * k, l2 + d2 * k
                self._hit("max_linear_acceleration", n / dt if dt > 0 else math.inf, self._limits.max_linear_acceleration)
        box = self._box
        if box is not None:
            pose = self.device.pose()
            P = pose.tolist() if type(pose) is np.ndarray else np.asarray(pose, dtype=float).tolist()
            p = [float(P[0][3]), float(P[1][3]), float(P[2][3])]
            lo, hi = box
            v = [v0, v1, v2]
            zeroed = []
            for i in range(3):
                if (p[i] <= lo[i] and v[i] < 0) or (p[i] >= hi[i] and v[i] > 0):
                    v[i] = 0.0
                    zeroed.append("xyz"[i])
            if zeroed:
                v0, v1, v2 = v
                self._hit("workspace", {"position": p, "axes": zeroed}, v)
        self._v_last = (v0, v1, v2)
        self._t_last = now
        self.device.command_twist(np.array((v0, v1, v2, w0, w1, w2)))

    def set_current(self, *a, **k) -> None:
        with self.lock:
            return self._set_current(*a, **k)

    def _set_current(self, current: Any) -> None:
        self._check_latch()
        if self.limits.max_current is not None:
            applied, hit = _clip_magnitude(current, self.limits.max_current)
            if hit:
                self._hit("max_current", _tolist(current), _tolist(applied))
            current = applied
        self.device.set_current(current)

    def set_pressure(self, *a, **k) -> None:
        with self.lock:
            return self._set_pressure(*a, **k)

    def _set_pressure(self, pressure: Any) -> None:
        self._check_latch()
        if self.limits.max_pressure is not None:
            applied, hit = _clip_magnitude(pressure, self.limits.max_pressure)
            if hit:
                self._hit("max_pressure", _tolist(pressure), _tolist(applied))
            pressure = applied
        self.device.set_pressure(pressure)

    def read(self):
        out = self.device.read()
        wrench, _ = out
        fmax, mmax = self._fmax, self._mmax
        if fmax is None and mmax is None:
            return out
        w = _floats(wrench)
        if len(w) < 6:
            w = w + [0.0] * (6 - len(w))  # a short reading: the missing components add nothing to a norm
        if fmax is not None:
            f0, f1, f2 = w[0], w[1], w[2]
            f = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
            if f > fmax:
                self._hit("max_force", f, self._limits.max_force)
                raise DeviceFault(
                    f"force {f:.3g} N beyond the limit {fmax:.3g} N", device=self.role, kind="limit"
                )
        if mmax is not None:
            m0, m1, m2 = w[3], w[4], w[5]
            m = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
            if m > mmax:
                self._hit("max_torque", m, self._limits.max_torque)
                raise DeviceFault(
                    f"torque {m:.3g} N·m beyond the limit {mmax:.3g} N·m", device=self.role, kind="limit"
                )
        return out

    def forward_command(self, name: str):
        """Other command-like methods (set_*, command_*) are refused while latched, otherwise passed on."""
        fn = getattr(self.device, name)

        def call(*a, **k):
            with self.lock:
                self._check_latch()
                return fn(*a, **k)

        return call


def _tolist(x):
    return x.tolist() if hasattr(x, "tolist") else x


class GuardedDevice:
    """Base of the generated proxies: attribute access falls through to the device."""

    _guard: LimitGuard

    def __getattr__(self, name: str):
        return getattr(object.__getattribute__(self, "_guard").device, name)

    def __repr__(self) -> str:
        return f"<guarded {self._guard.role}: {self._guard.device!r}>"


_GUARDED = ("command_twist", "set_current", "set_pressure")


def _is_force_torque(device: Any) -> bool:
    from softlab.hardware.interfaces import ForceTorqueSensor

    return isinstance(device, ForceTorqueSensor)


def guard_device(device: Any, role: str, limits, clock: Any, on_limit: OnLimit | None = None) -> GuardedDevice:
    """A proxy of ``device`` with the same public methods, every command checked by a LimitGuard.

    The methods are defined on a generated class (not only through
    ``__getattr__``) so runtime-checkable Protocols match the proxy as they
    match the device, whatever the Python version's isinstance rules.
    """
    guard = LimitGuard(device, role, limits, clock, on_limit)
    ft = _is_force_torque(device)
    ns: dict[str, Any] = {}
    for name in dir(device):
        if name.startswith("_"):
            continue
        try:
            attr = getattr(type(device), name, None)
            if isinstance(attr, property):
                continue
            value = getattr(device, name)
        except Exception:
            continue
        if not callable(value) or isinstance(value, type):
            continue
        # each proxy has its own class, so its methods can hold the guard's bound methods
        # directly (no attribute lookups per call: they run in every control cycle)
        if name in _GUARDED:
            ns[name] = _calling(getattr(guard, "_" + name), name, guard.lock)
        elif name == "read" and ft:
            ns[name] = _calling(guard.read, name)
        elif name.startswith(("set_", "command_", "move")):
            ns[name] = _method(lambda self, *a, _n=name, **k: self._guard.forward_command(_n)(*a, **k), name)
        else:
            ns[name] = _passing(guard, name)
    cls = type(f"Guarded{type(device).__name__}", (GuardedDevice,), ns)
    proxy = object.__new__(cls)
    object.__setattr__(proxy, "_guard", guard)
    return proxy


def _passing(guard: LimitGuard, name: str):
    """A method named ``name`` that calls the guarded device's method of that name (looked up per call)."""

    def call(self, *a, **k):
        return getattr(guard.device, name)(*a, **k)

    call.__name__ = name
    return call


def _calling(target: Callable, name: str, lock: Any = None):
    """A method named ``name`` that calls ``target`` (a bound method of the guard), holding ``lock`` if given."""
    if lock is None:
        def call(self, *a, **k):
            return target(*a, **k)
    else:
        def call(self, *a, **k):
            with lock:
                return target(*a, **k)

    call.__name__ = name
    return call


def _method(fn, name: str):
    fn.__name__ = name
    return fn
