"""Fault injection: a wrapper between a built device and its limit guard that makes the device misbehave on cue.

Declared per device in the rig (``devices.ROLE.faults``) or per role in the
protocol (``faults.inject.ROLE``), each an :class:`~softlab.protocol.schema.InjectedFault`:

- ``latency`` / ``jitter``: every affected call takes ``delay_s`` (plus up to
  ``jitter_s``, uniform) longer, spent on the run's clock (the virtual clock
  in simulation, so the world moves on meanwhile; nothing sleeps on the wall
  clock there). A control loop sees its cycles overrun: deadline misses, and
  the watchdog after ``miss_limit`` in a row.
- ``freeze``: from its start the affected readings return the value (and
  timestamp) they had at the first frozen call, as a stuck driver would; the
  consumer's stale detection must catch it (for the ch. 4 F/T sensor the
  controller's ``stale_cycles`` on a timestamp that does not advance).
- ``noise_burst``: Gaussian noise of rms ``amplitude`` is added to the
  affected readings (to the value of a ``(value, stamp)`` pair).
- ``raise``: every affected call raises ``error`` (a DeviceFault of kind
  "injected", or an arbitrary exception) instead of reaching the device.

Each starts at ``at_s`` after the trial's start or at the ``at_call``-th call
of its methods, lasts ``for_s`` (default: the rest of the trial), hits the
trials listed in ``trials`` (default: all) with probability ``p``. Every draw
comes from a generator seeded by (trial seed, retry, role, fault's position):
the same trial gets the same faults on a resumed run. Between trials no
fault is armed. ``safe_state`` and ``close`` are never faulted: the way to
the safe state is what is under test. When a fault first takes effect in a
trial, ``on_inject(role, fault, number, t, call)`` is told (the engine
records an event of kind "fault-injected").
"""

from __future__ import annotations

import copy
import zlib
from typing import Any, Callable

from softlab.errors import DeviceFault

#: the methods a freeze or noise burst affects when the fault names none
READINGS = ("read", "pose", "closure", "opening", "poll")
NEVER_FAULTED = frozenset({"safe_state", "close"})
_ERRORS = {"RuntimeError": RuntimeError, "OSError": OSError, "TimeoutError": TimeoutError, "ValueError": ValueError}

OnInject = Callable[[str, Any, int, float, int], None]


def declared_faults(rig: Any, protocol: Any) -> dict[str, list[tuple[Any, str, tuple]]]:
    """role -> [(fault, where, key path)]: the rig's ``devices.ROLE.faults`` (where "rig"), then the
    protocol's ``faults.inject.ROLE`` (where "protocol"), for the roles the rig has."""
    inject = getattr(getattr(protocol, "faults", None), "inject", None) or {}
    out: dict[str, list[tuple[Any, str, tuple]]] = {}
    for role, dev in rig.devices.items():
        items = [(f, "rig", ("devices", role, "faults", i)) for i, f in enumerate(getattr(dev, "faults", None) or [])]
        items += [(f, "protocol", ("faults", "inject", role, i)) for i, f in enumerate(inject.get(role, []))]
        if items:
            out[role] = items
    return out


def real_injection_problem(role: str, device_backend: str, protocol: Any) -> str | None:
    """Why faults may not be injected into ``role`` on ``device_backend`` (None: they may)."""
    if device_backend != "real" or getattr(getattr(protocol, "faults", None), "allow_real", False):
        return None
    return (f"faults are injected into '{role}', a device on the real backend: a faked reading or a delayed "
            "command moves a real robot")


REAL_INJECTION_HINT = ("run on the sim backend, or set `faults: {allow_real: true}` for a rehearsal against the "
                       "rehearsal servers (softlab sim ...) with no one near a robot")


def public_methods(device: Any) -> list[str]:
    """The public callables of a device (what the guard will proxy)."""
    out = []
    for name in dir(device):
        if name.startswith("_"):
            continue
        try:
            if isinstance(getattr(type(device), name, None), property):
                continue
            value = getattr(device, name)
        except Exception:
            continue
        if callable(value) and not isinstance(value, type):
            out.append(name)
    return out


def affected_methods(fault: Any, available: list[str]) -> list[str]:
    """The methods of ``available`` that ``fault`` affects (its ``methods``, or the kind's default)."""
    if fault.methods is not None:
        return [m for m in fault.methods if m in available]
    if fault.kind in ("freeze", "noise_burst"):
        return [m for m in READINGS if m in available]
    return [m for m in available if m not in NEVER_FAULTED]


class _Armed:
    """One fault in one trial: whether it hits, its generator, its call count and its frozen value."""

    __slots__ = ("fault", "number", "methods", "rng", "hits", "calls", "started", "start_t", "frozen", "told")

    def __init__(self, fault: Any, number: int, methods: frozenset, rng: Any, hits: bool):
        self.fault, self.number, self.methods, self.rng, self.hits = fault, number, methods, rng, hits
        self.calls = 0
        self.started = False
        self.start_t: float | None = None
        self.frozen: dict[str, Any] = {}
        self.told = False


class FaultInjector:
    """The faults of one device and their state in the current trial."""

    def __init__(self, device: Any, role: str, faults: list, clock: Any, on_inject: OnInject | None = None):
        self.device = device
        self.role = role
        self.faults = list(faults)
        self.clock = clock
        self.on_inject = on_inject
        available = public_methods(device)
        self._methods = [frozenset(affected_methods(f, available)) for f in self.faults]
        self._armed: list[_Armed] = []
        self._t0 = 0.0
        self.injected: list[dict] = []   # every fault that took effect: role, kind, trial, t, call
        self.safe_states: list[float] = []  # run-clock times of safe_state calls

    def _now(self) -> float:
        return self.clock.now() if self.clock is not None else 0.0

    def begin_trial(self, index: int, seed: int, retry: int = 0, t0: float | None = None) -> None:
        """Arm the faults for one trial (draws from the trial's seed, the retry, the role and each fault's place)."""
        import numpy as np

        self._t0 = self._now() if t0 is None else float(t0)
        self._index = index
        self._armed = []
        role_key = zlib.crc32(self.role.encode("utf-8"))
        for i, (fault, methods) in enumerate(zip(self.faults, self._methods)):
            rng = np.random.default_rng([int(seed) & 0xFFFFFFFFFFFFFFFF, int(retry), role_key, i, 0x46415554])
            selected = fault.trials is None or index in fault.trials
            hits = selected and (fault.p >= 1.0 or rng.random() < fault.p)
            self._armed.append(_Armed(fault, i, methods, rng, hits))

    def end_trial(self) -> None:
        """Disarm: between trials the device behaves."""
        self._armed = []

    # -- the per-call path -------------------------------------------------------
    def _active(self, name: str) -> list[_Armed]:
        out = []
        t = None
        for a in self._armed:
            if not a.hits or name not in a.methods:
                continue
            a.calls += 1
            f = a.fault
            if not a.started:
                if f.at_call is not None:
                    if a.calls < f.at_call:
                        continue
                else:
                    t = self._now() - self._t0 if t is None else t
                    if t < f.at_s - 1e-12:
                        continue
                a.started = True
                a.start_t = self._now()
            if f.for_s is not None and self._now() - a.start_t >= f.for_s - 1e-12:
                a.frozen.clear()
                continue
            if not a.told:
                a.told = True
                self._tell(a)
            out.append(a)
        return out

    def _tell(self, a: _Armed) -> None:
        rec = {"device": self.role, "fault_kind": a.fault.kind, "fault": a.number, "trial": self._index,
               "t": a.start_t, "trial_t": a.start_t - self._t0, "call": a.calls}
        self.injected.append(rec)
        if self.on_inject is not None:
            self.on_inject(self.role, a.fault, a.number, a.start_t, a.calls)

    def call(self, name: str, fn: Callable, a: tuple, k: dict) -> Any:
        active = self._active(name) if self._armed else ()
        if not active:
            return fn(*a, **k)
        for x in active:
            f = x.fault
            if f.kind in ("latency", "jitter"):
                d = float(f.delay_s or 0.0)
                if f.jitter_s:
                    d += float(x.rng.uniform(0.0, f.jitter_s))
                if d > 0 and self.clock is not None:
                    self.clock.sleep(d)
            elif f.kind == "raise":
                msg = f.message or f"injected fault in {self.role}.{name}"
                if f.error == "DeviceFault":
                    raise DeviceFault(msg, device=self.role, kind="injected")
                raise _ERRORS[f.error](msg)
        frozen = next((x for x in active if x.fault.kind == "freeze"), None)
        if frozen is not None:
            if name not in frozen.frozen:
                frozen.frozen[name] = fn(*a, **k)
            out = copy.deepcopy(frozen.frozen[name])  # the caller may change what it gets
        else:
            out = fn(*a, **k)
        for x in active:
            if x.fault.kind == "noise_burst":
                out = _add_noise(out, x.fault.amplitude, x.rng)
        return out

    def safe_state(self) -> None:
        self.safe_states.append(self._now())
        self.device.safe_state()


def _add_noise(out: Any, amplitude: float, rng: Any) -> Any:
    """``out`` plus Gaussian noise: the value of a (value, stamp) pair, or a number / array itself."""
    import numpy as np

    if isinstance(out, tuple) and len(out) == 2 and not isinstance(out[0], (int, float)):
        return (_add_noise(out[0], amplitude, rng), out[1])
    if isinstance(out, (int, float)) and not isinstance(out, bool):
        return float(out) + float(rng.normal(0.0, amplitude))
    a = np.asarray(out, dtype=float)
    return a + rng.normal(0.0, amplitude, a.shape)


class FaultyDevice:
    """Base of the generated wrappers: data attributes read through to the device."""

    _injector: FaultInjector

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(object.__getattribute__(self, "_injector").device, name)

    def __repr__(self) -> str:
        return f"<faulty {self._injector.role}: {self._injector.device!r}>"


def fault_device(device: Any, role: str, faults: list, clock: Any, on_inject: OnInject | None = None) -> FaultyDevice:
    """A wrapper of ``device`` with the same public methods and declarations, each call through a FaultInjector.

    The methods are defined on a generated class, and the device class's
    ``COMMANDS`` / ``QUERIES`` declarations are copied to it, so the limit
    guard built on top sees the same device (Protocols, declared commands).
    """
    inj = FaultInjector(device, role, faults, clock, on_inject)
    cls_dev = type(device)
    ns: dict[str, Any] = {}
    for attr in ("COMMANDS", "QUERIES"):
        if getattr(cls_dev, attr, None) is not None:
            ns[attr] = getattr(cls_dev, attr)
    for name in public_methods(device):
        if name == "safe_state":
            ns[name] = lambda self: inj.safe_state()
        elif name == "close":
            ns[name] = _through(device, name)
        else:
            ns[name] = _faulted(inj, device, name)
    cls = type(f"Faulty{cls_dev.__name__}", (FaultyDevice,), ns)
    proxy = object.__new__(cls)
    object.__setattr__(proxy, "_injector", inj)
    return proxy


def _through(device: Any, name: str):
    def call(self, *a, **k):
        return getattr(device, name)(*a, **k)

    call.__name__ = name
    return call


def _faulted(inj: FaultInjector, device: Any, name: str):
    def call(self, *a, **k):
        return inj.call(name, getattr(device, name), a, k)

    call.__name__ = name
    return call
