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


def _norm(v) -> float:
    return math.sqrt(sum(float(x) * float(x) for x in v))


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


class LimitGuard:
    """The checks for one device. Stateless except for the last command (acceleration) and the latch."""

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
        self._v_last = [0.0, 0.0, 0.0]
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
        import numpy as np

        self._check_latch()
        requested = np.asarray(twist, dtype=float).reshape(-1)
        if requested.shape[0] != 6:
            raise ValueError(f"a twist has 6 components [vx, vy, vz, wx, wy, wz], got {requested.shape[0]}")
        if not np.all(np.isfinite(requested)):
            raise DeviceFault(f"non-finite twist command {requested.tolist()}", device=self.role, kind="limit")
        tw = requested.copy()
        lim = self.limits
        v = tw[:3]
        if lim.max_linear_velocity is not None:
            n = _norm(v)
            if n > lim.max_linear_velocity:
                v *= lim.max_linear_velocity / n
                self._hit("max_linear_velocity", n, lim.max_linear_velocity)
        if lim.max_angular_velocity is not None:
            n = _norm(tw[3:])
            if n > lim.max_angular_velocity:
                tw[3:] *= lim.max_angular_velocity / n
                self._hit("max_angular_velocity", n, lim.max_angular_velocity)
        now = self.clock.now() if self.clock is not None else 0.0
        if lim.max_linear_acceleration is not None:
            dt = max(0.0, now - self._t_last)
            dv = v - np.asarray(self._v_last)
            n = _norm(dv)
            allowed = lim.max_linear_acceleration * dt
            if n > allowed + _EPS:
                v[:] = np.asarray(self._v_last) + (dv * (allowed / n) if n > 0 else 0.0)
                self._hit("max_linear_acceleration", n / dt if dt > 0 else math.inf, lim.max_linear_acceleration)
        if lim.workspace_min is not None:
            pose = np.asarray(self.device.pose(), dtype=float)
            p = pose[:3, 3]
            zeroed = []
            for i in range(3):
                if (p[i] <= lim.workspace_min[i] and v[i] < 0) or (p[i] >= lim.workspace_max[i] and v[i] > 0):
                    v[i] = 0.0
                    zeroed.append("xyz"[i])
            if zeroed:
                self._hit("workspace", {"position": p.tolist(), "axes": zeroed}, v.tolist())
        self._v_last = v.tolist()
        self._t_last = now
        self.device.command_twist(tw)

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
        lim = self.limits
        if lim.max_force is not None:
            f = _norm(list(wrench)[:3])
            if f > lim.max_force:
                self._hit("max_force", f, lim.max_force)
                raise DeviceFault(
                    f"force {f:.3g} N beyond the limit {lim.max_force:.3g} N", device=self.role, kind="limit"
                )
        if lim.max_torque is not None:
            m = _norm(list(wrench)[3:6])
            if m > lim.max_torque:
                self._hit("max_torque", m, lim.max_torque)
                raise DeviceFault(
                    f"torque {m:.3g} N·m beyond the limit {lim.max_torque:.3g} N·m", device=self.role, kind="limit"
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
        if name in _GUARDED:
            ns[name] = _method(lambda self, *a, _n=name, **k: getattr(self._guard, _n)(*a, **k), name)
        elif name == "read" and ft:
            ns[name] = _method(lambda self: self._guard.read(), name)
        elif name.startswith(("set_", "command_", "move")):
            ns[name] = _method(lambda self, *a, _n=name, **k: self._guard.forward_command(_n)(*a, **k), name)
        else:
            ns[name] = _method(lambda self, *a, _n=name, **k: getattr(self._guard.device, _n)(*a, **k), name)
    cls = type(f"Guarded{type(device).__name__}", (GuardedDevice,), ns)
    proxy = object.__new__(cls)
    object.__setattr__(proxy, "_guard", guard)
    return proxy


def _method(fn, name: str):
    fn.__name__ = name
    return fn
