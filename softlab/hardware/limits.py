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

A compiled caller (a sim's batch of control cycles) may run N commands or
readings through a guard's numbers (:meth:`LimitGuard.numbers`): holding its
``lock``, reading the e-stop flag (``estop_address``, set by ``latch`` before
it waits for the lock) before each command, passing on only what the guard
would pass unchanged (its float operations), and handing the guard any command
it would change or refuse, so limit events are recorded as without the batch.

The proxy is deny-by-default. The core knows the interface methods of
``softlab.hardware.interfaces`` (:data:`STANDARD_COMMANDS`,
:data:`STANDARD_QUERIES`); a device class declares any other method in its
``COMMANDS`` (name -> limit kind) or ``QUERIES`` (read-only names) class
attributes. A declared command is refused after the latch and gets its kind's
check; an undeclared public method raises ``DeviceFault(kind="undeclared")``
when called, so a command-like method cannot slip past the latch by its name.

NaN is an input, not a value: a non-finite number in any command argument,
in a pose used for the workspace check, or in a force/torque, pose, closure or
opening reading is a ``DeviceFault`` (the engine puts the rig in its safe
state and marks the trial), whether or not a limit is set. A twist must be a
flat sequence of six numbers; a 2x3 array is refused, not flattened.
"""

from __future__ import annotations

import math
import threading
from array import array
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
        except TypeError:  # nested: refused below by its shape
            pass
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"expected a flat sequence of numbers, got {type(value).__name__}: {exc}") from None
    if a.ndim != 1:
        # a 2x3 array flattened into a twist would mix up linear and angular parts
        raise ValueError(f"expected a flat sequence of numbers, got an array of shape {a.shape}")
    return a.tolist()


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
        # the e-stop flag a compiled caller reads (estop_address): latch() sets it before it waits for the lock
        self._estop = array("i", [0])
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
        self._estop[0] = 1  # first: a command (or a compiled batch of them) holding the lock sees it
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
        self._estop[0] = 0

    @property
    def estop_address(self) -> int:
        """The address of the e-stop flag, a C ``int``: non-zero from the moment :meth:`latch` is called."""
        return self._estop.buffer_info()[0]

    def numbers(self) -> tuple:
        """``(vmax, wmax, amax, box, fmax, mmax, v_last, t_last)``: the limits as floats or None, the box as
        (lo, hi) or None, the last linear command and its time (held under :attr:`lock` until committed)."""
        return (self._vmax, self._wmax, self._amax, self._box, self._fmax, self._mmax, self._v_last,
                self._t_last)

    def commit_command(self, v_last: tuple, t_last: float) -> None:
        """The last command a caller passed through :meth:`numbers` unchanged (its linear part, its time)."""
        self._v_last = (float(v_last[0]), float(v_last[1]), float(v_last[2]))
        self._t_last = float(t_last)

    def _hit(self, limit: str, requested: Any, applied: Any) -> None:
        self.counts[limit] += 1
        if self.on_limit is not None:
            self.on_limit(self.role, limit, requested, applied)

    def _check_latch(self) -> None:
        if self.latched or self._estop[0]:
            from softlab.api import EmergencyStop

            raise EmergencyStop(f"emergency stop: command to '{self.role}' refused")

    # -- commands ------------------------------------------------------------
    def command_twist(self, *a, **k) -> None:
        with self.lock:
            return self._command_twist(*a, **k)

    def _command_twist(self, twist: Any) -> None:
        np = _np or _numpy()
        if self.latched or self._estop[0]:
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
            t = p[0] + p[1] + p[2]
            if t - t != 0.0:  # a NaN position compares false with both faces: the box would not hold
                raise DeviceFault(f"non-finite arm position {p}: the workspace cannot be checked",
                                  device=self.role, kind="reading")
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
        _require_finite(current, self.role, "current command")
        if self.limits.max_current is not None:
            applied, hit = _clip_range(current, -self.limits.max_current, self.limits.max_current)
            if hit:
                self._hit("max_current", _tolist(current), _tolist(applied))
            current = applied
        self.device.set_current(current)

    def set_pressure(self, *a, **k) -> None:
        with self.lock:
            return self._set_pressure(*a, **k)

    def _set_pressure(self, pressure: Any) -> None:
        self._check_latch()
        _require_finite(pressure, self.role, "pressure command")
        if self.limits.max_pressure is not None:
            applied, hit = _clip_range(pressure, -self.limits.max_pressure, self.limits.max_pressure)
            if hit:
                self._hit("max_pressure", _tolist(pressure), _tolist(applied))
            pressure = applied
        self.device.set_pressure(pressure)

    def read(self):
        out = self.device.read()
        wrench, stamp = out
        w = _floats(wrench)
        t = 0.0
        for x in w:
            t += x
        # a sum of finite numbers minus itself is 0; NaN or inf anywhere makes it NaN
        if t - t != 0.0 or stamp - stamp != 0.0:
            raise DeviceFault(f"non-finite force/torque reading {w} at t={stamp!r}", device=self.role,
                              kind="reading")
        fmax, mmax = self._fmax, self._mmax
        if fmax is None and mmax is None:
            return out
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

    def command(self, name: str, kind: str | None):
        """A declared command of ``kind`` (see :data:`LIMIT_KINDS`): refused while latched, every number
        in its arguments checked finite, a unit input clipped to [0, 1], a non-negative one at 0."""
        fn = getattr(self.device, name)
        role = self.role

        def call(*a, **k):
            with self.lock:
                self._check_latch()
                for x in (*a, *k.values()):
                    _require_finite(x, role, f"argument of {name}")
                if kind in ("unit", "nonnegative") and a:
                    lo, hi = (0.0, 1.0) if kind == "unit" else (0.0, math.inf)
                    applied, hit = _clip_range(a[0], lo, hi)
                    if hit:
                        self._hit(f"{name}_range", _tolist(a[0]), _tolist(applied))
                    a = (applied, *a[1:])
                return fn(*a, **k)

        return call

    def query(self, name: str):
        """A standard reading (pose, closure, opening): its numbers must be finite."""
        fn = getattr(self.device, name)
        role = self.role

        def call(*a, **k):
            out = fn(*a, **k)
            _require_finite(out, role, f"{name}() reading", kind="reading")
            return out

        return call


def _tolist(x):
    return x.tolist() if hasattr(x, "tolist") else x


def _non_finite(x: Any, depth: int = 0) -> bool:
    """True when a number anywhere in ``x`` (scalar, array, nested list/tuple/dict) is NaN or infinite."""
    if isinstance(x, bool) or x is None or isinstance(x, (str, bytes)):
        return False
    if isinstance(x, (int, float)):
        return x - x != 0  # ints are finite; for floats NaN/inf give NaN
    np = _np or _numpy()
    if isinstance(x, (np.ndarray, np.generic)):
        return x.dtype.kind in "fc" and not bool(np.isfinite(x).all())
    if depth < 4:
        if isinstance(x, (list, tuple)):
            return any(_non_finite(v, depth + 1) for v in x)
        if isinstance(x, dict):
            return any(_non_finite(v, depth + 1) for v in x.values())
    return False


def _require_finite(x: Any, role: str, what: str, kind: str = "limit") -> None:
    if _non_finite(x):
        raise DeviceFault(f"non-finite {what} {_tolist(x)!r} on '{role}'", device=role, kind=kind)


def _clip_range(value: Any, lo: float, hi: float):
    """Clip a scalar or each element of an array into [lo, hi] (values already checked finite);
    returns (applied, whether anything moved): a scalar as a float, an array as float64."""
    np = _np or _numpy()
    if np.ndim(value) == 0:
        x = float(value)
        return min(hi, max(lo, x)), not lo <= x <= hi
    a = np.asarray(value, dtype=float)
    c = np.clip(a, lo, hi)
    return c, bool(np.any(c != a))


class GuardedDevice:
    """Base of the generated proxies: data attributes read through to the device; no method does.

    Every public method of the device was given its checked form when the
    proxy was made (see :func:`guard_device`); a callable reached through
    ``__getattr__`` (private, or added after the proxy was made) is refused,
    and nothing is set on the device through the proxy.
    """

    _guard: LimitGuard

    def __getattr__(self, name: str):
        guard = object.__getattribute__(self, "_guard")
        if name.startswith("_"):
            raise AttributeError(f"'{guard.role}' has no public attribute {name!r} (private names are not "
                                 "reachable through the guard)")
        value = getattr(guard.device, name)
        if callable(value):
            raise DeviceFault(_undeclared_message(guard, name), device=guard.role, kind="undeclared")
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"the guarded device '{self._guard.role}' is read-only; command it through its methods")

    def __repr__(self) -> str:
        return f"<guarded {self._guard.role}: {self._guard.device!r}>"


_GUARDED = ("command_twist", "set_current", "set_pressure")

# The interface methods the core knows (softlab.hardware.interfaces) and the check each command gets.
STANDARD_COMMANDS: dict[str, str | None] = {
    "command_twist": "twist",       # norms, acceleration, workspace (LimitGuard.command_twist)
    "set_current": "current",       # |I| <= max_current
    "set_pressure": "pressure",     # |p| <= max_pressure
    "set_closure": "unit",          # the Hand's inputs live in [0, 1]
    "set_opening": "nonnegative",   # a jaw opening (m)
    "tare": None,                   # a command without numbers: still refused after the latch
}
STANDARD_QUERIES = frozenset({"pose", "read", "closure", "opening", "poll"})
# the way to the safe state is never refused, latched or not
ALWAYS_ALLOWED = frozenset({"safe_state", "close"})
LIMIT_KINDS = frozenset({"twist", "current", "pressure", "unit", "nonnegative", None})
_CHECKED_READINGS = frozenset({"pose", "closure", "opening"})


def _undeclared_message(guard: LimitGuard, name: str) -> str:
    cls = type(guard.device).__name__
    return (f"'{name}' of device '{guard.role}' ({cls}) is neither a command nor a query the device declares; "
            f"the guard refuses it (plugin authors: add it to {cls}.COMMANDS with its limit kind, "
            f"or to {cls}.QUERIES if it only reads)")


def declared_methods(device: Any) -> tuple[dict[str, str | None], frozenset[str]]:
    """(commands -> limit kind, queries) of a device: the interface's plus what its class declares.

    Raises PluginError for a declaration the guard cannot honour (an unknown
    limit kind, a name both command and query).
    """
    from softlab.errors import PluginError

    cls = type(device)
    extra_cmd = dict(getattr(cls, "COMMANDS", None) or {})
    extra_q = frozenset(getattr(cls, "QUERIES", None) or ())
    bad = [f"{n}: {k!r}" for n, k in extra_cmd.items() if k not in LIMIT_KINDS]
    if bad:
        raise PluginError(f"{cls.__name__}.COMMANDS has unknown limit kinds ({', '.join(bad)})",
                          hint=f"use one of {sorted(k for k in LIMIT_KINDS if k)} or None")
    both = sorted(set(extra_cmd) & extra_q)
    if both:
        raise PluginError(f"{cls.__name__} declares {', '.join(both)} as both a command and a query")
    commands = {**STANDARD_COMMANDS, **extra_cmd}
    return commands, (STANDARD_QUERIES | extra_q) - set(commands)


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
    commands, queries = declared_methods(device)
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
        if name in ALWAYS_ALLOWED:
            ns[name] = _passing(guard, name)
        elif name in _GUARDED and commands.get(name) == STANDARD_COMMANDS[name]:
            ns[name] = _calling(getattr(guard, "_" + name), name, guard.lock)
        elif name in commands:
            ns[name] = _calling(guard.command(name, commands[name]), name)
        elif name == "read" and ft:
            ns[name] = _calling(guard.read, name)
        elif name in _CHECKED_READINGS and name in queries:
            ns[name] = _calling(guard.query(name), name)
        elif name in queries:
            ns[name] = _passing(guard, name)
        else:
            ns[name] = _refusing(guard, name)
    cls = type(f"Guarded{type(device).__name__}", (GuardedDevice,), ns)
    proxy = object.__new__(cls)
    object.__setattr__(proxy, "_guard", guard)
    return proxy


def plain_guard(proxy: Any, is_device: Callable[[Any], bool]) -> tuple[bool, LimitGuard | None]:
    """(True, guard or None) when ``proxy`` is a device with ``is_device(device)``, itself or behind exactly
    one plain guard (:func:`guard_device`; no fault injector or other wrapper), else (False, None)."""
    if isinstance(proxy, GuardedDevice):
        guard = object.__getattribute__(proxy, "_guard")
        if type(guard) is not LimitGuard or type(proxy).__bases__ != (GuardedDevice,):
            return False, None
        return (True, guard) if is_device(guard.device) else (False, None)
    return (True, None) if is_device(proxy) else (False, None)


def _refusing(guard: LimitGuard, name: str):
    """A method named ``name`` that refuses every call: the device did not declare it."""

    def call(self, *a, **k):
        raise DeviceFault(_undeclared_message(guard, name), device=guard.role, kind="undeclared")

    call.__name__ = name
    return call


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
