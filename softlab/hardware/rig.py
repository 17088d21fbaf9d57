"""Building a rig from a loaded protocol: device plugins built for the backend, checked, guarded.

``build_rig`` looks up each device's plugin class (``pm.find_device``),
builds it for the effective backend (``--backend`` > protocol > rig file; a
device's own ``backend`` key overrides for that device), checks it against the
Protocol its role asks for in the method's ``roles`` (e.g. ``{"arm": "Arm",
"ft": "ForceTorqueSensor"}``) and wraps it in a limit guard
(softlab.hardware.limits) with the protocol's ``safety`` merged with the
device's ``limits`` (tighter wins). A device with injected faults (its rig
``faults`` and the protocol's ``faults.inject`` for its role) is wrapped in a
fault injector (softlab.hardware.faults) below the guard, so the guard sees
what the faults make of it. ``Rig.safe_state()`` puts every device in its
safe state and never raises.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from softlab.errors import Location, Problem, ProtocolError, SoftlabError, did_you_mean
from softlab.hardware import interfaces
from softlab.hardware.limits import LimitGuard, guard_device, merge_limits

#: the Protocols a method's ``roles`` may name
DEVICE_PROTOCOLS: dict[str, type] = {
    "Device": interfaces.Device,
    "Arm": interfaces.Arm,
    "ForceTorqueSensor": interfaces.ForceTorqueSensor,
    "Hand": interfaces.Hand,
    "Gripper": interfaces.Gripper,
    "Electromagnet": interfaces.Electromagnet,
    "PointSource": interfaces.PointSource,
}


def _norm_name(name: str) -> str:
    return name.replace("_", "").replace("-", "").lower()


def device_protocol(name: str, where: Location | None = None) -> type:
    """The Protocol class a role names ("Arm", "arm", "force_torque_sensor" ...)."""
    table = {_norm_name(k): v for k, v in DEVICE_PROTOCOLS.items()}
    proto = table.get(_norm_name(name))
    if proto is None:
        raise ProtocolError([Problem(f"unknown device interface '{name}'", where or Location(),
                                     did_you_mean(name, DEVICE_PROTOCOLS))])
    return proto


@dataclass
class Rig:
    """The devices of a run, behind their guards. ``devices`` is what methods get (role -> proxy)."""

    name: str
    backend: str
    devices: dict[str, Any]
    raw: dict[str, Any]
    guards: dict[str, LimitGuard]
    backends: dict[str, str] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)
    injectors: dict[str, Any] = field(default_factory=dict)  # role -> FaultInjector, devices with faults only

    def begin_trial(self, index: int, seed: int, retry: int = 0, t0: float | None = None) -> None:
        """Arm the injected faults for a trial (their draws come from the trial's seed)."""
        for inj in self.injectors.values():
            inj.begin_trial(index, seed, retry, t0)

    def end_trial(self) -> None:
        for inj in self.injectors.values():
            inj.end_trial()

    def safe_state(self) -> list[str]:
        """Every device to its safe state; returns the errors (never raises)."""
        errs = []
        for role, dev in self.raw.items():
            try:
                dev.safe_state()
            except Exception as exc:  # a failing device must not stop the others from going safe
                errs.append(f"{role}: {type(exc).__name__}: {exc}")
        self.errors.extend(errs)
        return errs

    def latch(self) -> None:
        """Refuse every further command until reset (emergency stop)."""
        for g in self.guards.values():
            g.latch()

    def reset_guards(self) -> None:
        for g in self.guards.values():
            g.reset()

    @property
    def limit_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for role, g in self.guards.items():
            for k, v in g.counts.items():
                out[f"{role}.{k}"] = v
        return out

    def close(self) -> list[str]:
        """Safe state, then close every device. Never raises."""
        errs = self.safe_state()
        for role, dev in self.raw.items():
            try:
                dev.close()
            except Exception as exc:
                errs.append(f"{role}: close: {type(exc).__name__}: {exc}")
        return errs


def build_rig(
    loaded: Any,
    *,
    pm: Any,
    roles: dict[str, str] | None = None,
    world: Any = None,
    clock: Any = None,
    on_limit: Callable[[str, str, Any, Any], None] | None = None,
    on_inject: Callable[..., None] | None = None,
) -> Rig:
    """Build, check and guard every device of ``loaded.rig`` (raises ProtocolError listing all problems)."""
    spec = loaded.rig
    protocol = loaded.protocol
    file = str(loaded.rig_path or loaded.path or "") or None
    base_path: tuple = () if loaded.rig_path else ("rig",)
    problems: list[Problem] = []
    roles = dict(roles or {})
    for role, proto_name in roles.items():
        if role not in spec.devices:
            problems.append(Problem(
                f"the method '{protocol.method.plugin}' needs a device for role '{role}' ({proto_name}), "
                f"the rig '{spec.name}' has none",
                Location(file, path=base_path + ("devices",)),
                did_you_mean(role, spec.devices) if spec.devices else f"add devices.{role} to the rig",
            ))
    built: dict[str, Any] = {}
    backends: dict[str, str] = {}
    classes: dict[str, Any] = {}
    for role, dev in spec.devices.items():
        where = Location(file, path=base_path + ("devices", role))
        try:
            reg = pm.find_device(dev.plugin)
        except SoftlabError as exc:
            problems.append(Problem(exc.message, Location(file, path=where.path + ("plugin",)), exc.hint))
            continue
        backend = dev.backend or loaded.backend
        offered = tuple(getattr(reg.cls, "backends", ("sim",)))
        if backend not in offered:
            problems.append(Problem(
                f"device '{dev.plugin}' has no '{backend}' backend (it offers: {', '.join(offered)})",
                where, "choose another --backend or set this device's backend",
            ))
            continue
        classes[role] = (reg, backend)
    if problems:
        raise ProtocolError(problems)
    options = getattr(loaded, "device_options", None) or {}
    try:
        for role, (reg, backend) in classes.items():
            dev_spec = spec.devices[role]
            opts = options.get(role)
            if opts is None:
                opts = _validate_options(reg.cls, dev_spec.options, Location(file, path=base_path + ("devices", role, "options")))
            try:
                device = reg.cls.build(opts, backend, world if backend == "sim" else None, role)
            except SoftlabError as exc:
                if exc.where == Location():  # a plugin's configuration error: located at its device
                    exc.where = Location(file, path=base_path + ("devices", role))
                raise
            except Exception as exc:
                raise SoftlabError(
                    f"device '{role}' ({dev_spec.plugin}, {backend}) failed to start: {type(exc).__name__}: {exc}",
                    Location(file, path=base_path + ("devices", role)),
                    "check the device's connection options" if backend == "real" else None,
                ) from exc
            built[role] = device
            backends[role] = backend
        for role, proto_name in roles.items():
            proto = device_protocol(proto_name)
            if not isinstance(built[role], proto):
                missing = [m for m in _protocol_methods(proto) if not callable(getattr(built[role], m, None))]
                problems.append(Problem(
                    f"device '{spec.devices[role].plugin}' in role '{role}' is not a {proto.__name__} "
                    f"(missing: {', '.join(missing)})",
                    Location(file, path=base_path + ("devices", role, "plugin")),
                    f"the method '{protocol.method.plugin}' needs a {proto.__name__} here",
                ))
        if problems:
            raise ProtocolError(problems)
    except BaseException:
        for dev in built.values():
            try:
                dev.safe_state()
                dev.close()
            except Exception:
                pass
        raise
    try:
        injectors = _inject_faults(built, loaded, clock, on_inject, file, base_path, backends)
    except BaseException:
        for dev in built.values():
            try:
                dev.safe_state()
                dev.close()
            except Exception:
                pass
        raise
    guards: dict[str, LimitGuard] = {}
    proxies: dict[str, Any] = {}
    for role, device in built.items():
        limits = merge_limits(protocol.safety, spec.devices[role].limits,
                              where=Location(file, path=base_path + ("devices", role, "limits")))
        proxy = guard_device(device, role, limits, clock, on_limit)
        guards[role] = proxy._guard
        proxies[role] = proxy
    return Rig(spec.name, loaded.backend, proxies, built, guards, backends, injectors=injectors)


def _inject_faults(built: dict[str, Any], loaded: Any, clock: Any, on_inject: Any, file: str | None,
                   base_path: tuple, backends: dict[str, str]) -> dict[str, Any]:
    """Wrap each device that has faults (rig's, then the protocol's for its role); replaces entries of ``built``.

    A fault naming a method the device does not have is a located problem.
    """
    from softlab.hardware.faults import (
        NEVER_FAULTED, REAL_INJECTION_HINT, declared_faults, fault_device, public_methods, real_injection_problem,
    )

    spec, protocol = loaded.rig, loaded.protocol
    pfile = str(loaded.path) if getattr(loaded, "path", None) else None
    inject = getattr(getattr(protocol, "faults", None), "inject", None) or {}
    problems: list[Problem] = []
    for role in inject:
        if role not in built:
            problems.append(Problem(f"faults.inject names the role '{role}', which the rig '{spec.name}' lacks",
                                    Location(pfile, path=("faults", "inject", role)), did_you_mean(role, built)))
    injectors: dict[str, Any] = {}
    declared = declared_faults(spec, protocol)
    for role, device in list(built.items()):
        located = [(f, Location(file, path=base_path + path) if where == "rig" else Location(pfile, path=path))
                   for f, where, path in declared.get(role, [])]
        if not located:
            continue
        why = real_injection_problem(role, backends.get(role, loaded.backend), protocol)
        if why:
            problems.append(Problem(why, located[0][1], REAL_INJECTION_HINT))
            continue
        available = public_methods(device)
        for f, where in located:
            for m in f.methods or ():
                if m in NEVER_FAULTED or m not in available:
                    why = "is never faulted (the way to the safe state is what is tested)" if m in NEVER_FAULTED \
                        else f"is not a method of {type(device).__name__}"
                    problems.append(Problem(f"the fault's method '{m}' {why}",
                                            Location(where.file, path=where.path + ("methods",)),
                                            did_you_mean(m, [a for a in available if a not in NEVER_FAULTED])))
        proxy = fault_device(device, role, [f for f, _ in located], clock, on_inject)
        injectors[role] = proxy._injector
        built[role] = proxy
    if problems:
        raise ProtocolError(problems)
    return injectors


def _protocol_methods(proto: type) -> list[str]:
    names = set()
    for klass in proto.__mro__:
        if klass in (object,) or klass.__name__ in ("Protocol", "Generic"):
            continue
        names |= {n for n, v in vars(klass).items() if callable(v) and not n.startswith("_")}
    return sorted(names)


def _validate_options(cls: Any, raw: dict, where: Location):
    model = getattr(cls, "Options", None)
    if model is None:
        return raw
    from pydantic import ValidationError

    try:
        return model(**(raw or {}))
    except ValidationError as exc:
        problems = []
        for err in exc.errors():
            loc = tuple(err.get("loc", ()))
            problems.append(Problem(err.get("msg", "invalid"), Location(where.file, path=where.path + loc)))
        raise ProtocolError(problems) from None
