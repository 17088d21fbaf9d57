"""Loading a protocol file: YAML with locations, the schema, the rig, the plugins' options and hooks.

:func:`load_protocol` collects every problem it can find before failing, in
this order: the YAML itself; the schema (pydantic, errors mapped to the
file's lines); the rig (inline, or a rig file whose problems point at the rig
file's lines); the plugins named by the protocol (unknown names get the
registry's nearest match, ``options`` are validated by each class's
``Options`` model); the design's cross-references (:mod:`softlab.protocol.checks`);
and last the plugins' ``validate_protocol`` hooks, which receive the
validated :class:`~softlab.protocol.schema.Protocol`.

Rig references resolve as: a path relative to the protocol file; else
``devices/rigs/<name>.yaml`` searched from the protocol's directory upwards,
then the current directory, then softlab's bundled ``devices/``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from softlab.errors import Location, PluginError, Problem, ProtocolError, did_you_mean
from softlab.protocol import yamlsrc
from softlab.protocol.problems import bool_number_problems, pydantic_problems
from softlab.protocol.schema import Protocol, Rig
from softlab.protocol.yamlsrc import Source


@dataclass
class LoadedProtocol:
    """A protocol file validated against the schema, its rig and its plugins."""

    path: Path | None
    text: str
    sha256: str
    protocol: Protocol
    rig: Rig
    rig_path: Path | None
    backend: str
    method_options: BaseModel
    world_options: BaseModel | None
    device_options: dict[str, BaseModel]
    criterion_options: BaseModel | None
    metric_options: list[BaseModel]
    participant_model: BaseModel | dict
    rig_text: str | None = None  # the rig file's text (stored with the run), None for an inline rig

    @property
    def name(self) -> str:
        return self.protocol.name


def _bundled_devices() -> Path:
    import softlab

    return Path(softlab.__file__).resolve().parents[1] / "devices"


def rig_search_dirs(base: Path | None) -> list[Path]:
    """Where rig names are looked up, in order (each a devices/rigs directory)."""
    dirs: list[Path] = []
    if base is not None:
        b = base.resolve()
        for d in [b, *b.parents]:
            dirs.append(d / "devices" / "rigs")
    dirs.append(Path.cwd() / "devices" / "rigs")
    dirs.append(_bundled_devices() / "rigs")
    seen: list[Path] = []
    for d in dirs:
        if d not in seen:
            seen.append(d)
    return seen


def resolve_rig(ref: str, base: Path | None) -> Path | None:
    """The rig file a reference names, or None (also for names no file system accepts)."""
    try:
        return _resolve_rig(ref, base)
    except (OSError, ValueError):  # a name too long, a NUL byte: it names no file
        return None


def _resolve_rig(ref: str, base: Path | None) -> Path | None:
    p = Path(ref)
    if p.is_absolute():
        return p if p.is_file() else None
    if base is not None and (base / p).is_file():
        return base / p
    name = p.name if p.suffix in (".yaml", ".yml") else p.name + ".yaml"
    if len(p.parts) == 1:
        for d in rig_search_dirs(base):
            if (d / name).is_file():
                return d / name
    return None


def _known_rigs(base: Path | None) -> list[str]:
    names: set[str] = set()
    for d in rig_search_dirs(base):
        if d.is_dir():
            names.update(f.stem for f in d.glob("*.yaml"))
    return sorted(names)


def _get_pm(pm):
    if pm is None:
        from softlab.plugins import get_plugin_manager

        pm = get_plugin_manager()
    return pm


def _failed_hint(pm, hint: str | None) -> str | None:
    failed = getattr(pm, "failed", {}) or {}
    if not failed:
        return hint
    extra = "; plugins that failed to load: " + ", ".join(f"{k} ({v[:60]})" for k, v in sorted(failed.items()))
    return (hint or "") + extra


def _registered(pm, kind: str, name: str) -> bool:
    try:
        return name in pm.registry(kind)
    except Exception:
        return False


class _Checker:
    """Collects problems across the protocol's Source and the rig's Source."""

    def __init__(self, pm):
        self.pm = pm
        self.problems: list[Problem] = []
        self._registries_ok: bool | None = None

    def registries_ok(self, src: Source) -> bool:
        if self._registries_ok is None:
            try:
                self.pm.registries
                self._registries_ok = True
            except Exception as exc:  # a duplicate name, a broken register hook
                msg = exc.message if isinstance(exc, PluginError) else f"{type(exc).__name__}: {exc}"
                self.problems.append(Problem(f"the plugins could not be loaded: {msg}", Location(src.file),
                                             getattr(exc, "hint", None)))
                self._registries_ok = False
        return self._registries_ok

    def options(self, src: Source, cls: type, options: Any, path: tuple, attr: str = "Options") -> BaseModel | None:
        model = getattr(cls, attr, None)
        if not isinstance(model, type) or not issubclass(model, BaseModel):
            if attr != "Options":
                return None
            # a class without an Options model takes no options
            from softlab.api import NoOptions

            if options:
                name = getattr(cls, "name", cls.__name__)
                self.problems.append(src.problem(path, f"plugin '{name}' takes no options", "remove options"))
                return None
            return NoOptions()
        slips = bool_number_problems(model, options, src, prefix=path)
        if slips:
            self.problems.extend(slips)
            return None
        try:
            return model.model_validate(options if options is not None else {})
        except ValidationError as exc:
            self.problems.extend(pydantic_problems(exc, options, src, model, prefix=path))
        except Exception as exc:  # a plugin's validator that raises something else
            self.problems.append(src.problem(path, f"{cls.__name__}.{attr} rejected the options: {exc}"))
        return None

    def plugin(self, src: Source, kind: str, ref: Any, path: tuple) -> tuple[type | None, BaseModel | None]:
        """Look up ref['plugin'] of `kind` and validate ref['options'] (path: where ref sits)."""
        if not isinstance(ref, dict) or not isinstance(ref.get("plugin"), str):
            return None, None  # the schema reports it
        if not self.registries_ok(src):
            return None, None
        name = ref["plugin"]
        try:
            item = self.pm.find_device(name) if kind == "device" else self.pm.get(kind, name)
        except PluginError as exc:
            self.problems.append(src.problem(path + ("plugin",), exc.message, _failed_hint(self.pm, exc.hint)))
            return None, None
        options = ref.get("options", {})
        if not isinstance(options, dict):
            return item.cls, None
        return item.cls, self.options(src, item.cls, options, path + ("options",))


def _parse(text: str, file: str | None, checker_problems: list[Problem]) -> Source | None:
    src, problems = yamlsrc.parse(text, file)
    checker_problems.extend(problems)
    if problems and src.data is None:
        return None
    if not isinstance(src.data, dict):
        what = type(src.data).__name__ if src.data is not None else "nothing"
        what = {"list": "a list", "str": "a single text value", "int": "a number", "float": "a number",
                "bool": "true/false"}.get(what, what)
        checker_problems.append(Problem(f"the document is {what}, not a mapping of keys",
                                        Location(file, 1, 1), "a protocol starts with 'format: 1'"))
        return None
    return src


def _rig_from_source(src: Source, data: Any, prefix: tuple, chk: _Checker, backend: str | None
                     ) -> tuple[Rig | None, dict[str, BaseModel]]:
    slips = bool_number_problems(Rig, data, src, prefix=prefix)
    chk.problems.extend(slips)
    try:
        rig = Rig.model_validate(data) if not slips else None
    except ValidationError as exc:
        chk.problems.extend(pydantic_problems(exc, data, src, Rig, prefix=prefix))
        rig = None
    device_options: dict[str, BaseModel] = {}
    devices = data.get("devices") if isinstance(data, dict) else None
    if isinstance(devices, dict):
        eff = backend or (data.get("backend") if isinstance(data.get("backend"), str) else "sim")
        for role, spec in devices.items():
            cls, opts = chk.plugin(src, "device", spec, prefix + ("devices", role))
            if opts is not None:
                device_options[role] = opts
            if cls is not None and isinstance(spec, dict):
                b = spec.get("backend") or eff
                offered = tuple(getattr(cls, "backends", ("sim",)) or ())
                if isinstance(b, str) and offered and b not in offered:
                    chk.problems.append(src.problem(
                        prefix + ("devices", role), f"device '{spec.get('plugin')}' has no '{b}' backend",
                        f"it offers: {', '.join(offered)}"))
                check = getattr(cls, "backend_problem", None)
                why = check(opts, b) if callable(check) and opts is not None and isinstance(b, str) else None
                if why:  # an option this backend needs (the plugin's one line and hint)
                    chk.problems.append(src.problem(prefix + ("devices", role), why[0], why[1]))
    return rig, device_options


def load_rig(ref: str | Path | Rig, *, base: Path | None = None, pm=None,
             backend: str | None = None) -> tuple[Rig, Path | None]:
    """A rig from a file name, path or Rig; problems point at the rig file's lines. Raises ProtocolError."""
    if isinstance(ref, Rig):
        return ref, None
    chk = _Checker(_get_pm(pm))
    rig, path, _, _ = _load_rig_file(str(ref), base, chk, None, backend)
    if chk.problems or rig is None:
        raise ProtocolError(chk.problems or [Problem(f"cannot load rig '{ref}'")])
    return rig, path


def _load_rig_file(ref: str, base: Path | None, chk: _Checker, where: Location | None, backend: str | None,
                   recorded: tuple[str, str] | None = None):
    if recorded is not None:  # a run's recorded rig file (path, text): the disk is not read
        path, text = Path(recorded[0]), recorded[1]
        src = _parse(text, str(path), chk.problems)
        if src is None:
            return None, path, {}, text
        rig, device_options = _rig_from_source(src, src.data, (), chk, backend)
        return rig, path, device_options, text
    path = resolve_rig(ref, base)
    if path is None:
        known = _known_rigs(base)
        chk.problems.append(Problem(f"rig '{ref}' not found (as a path or as devices/rigs/{Path(ref).stem}.yaml)",
                                    where or Location(), did_you_mean(Path(ref).stem, known)))
        return None, None, {}, None
    try:
        text = yamlsrc.read_text(path)
    except ProtocolError as exc:
        chk.problems.extend(exc.problems)
        return None, path, {}, None
    src = _parse(text, str(path), chk.problems)
    if src is None:
        return None, path, {}, text
    rig, device_options = _rig_from_source(src, src.data, (), chk, backend)
    return rig, path, device_options, text


def _hook_problems(pm, protocol: Protocol, src: Source) -> list[Problem]:
    out: list[Problem] = []
    try:
        # only the plugins that implement it are imported (softlab.plugins' discovery cache)
        impls = pm.hookimpls("validate_protocol") if hasattr(pm, "hookimpls") else \
            pm.hook.validate_protocol.get_hookimpls()
    except Exception:
        return out
    for impl in impls:
        kwargs = {"protocol": protocol}
        try:
            result = impl.function(**{k: v for k, v in kwargs.items() if k in impl.argnames})
        except Exception as exc:  # a plugin bug must not hide the user's own problems
            out.append(Problem(f"plugin '{impl.plugin_name}' failed while validating: {type(exc).__name__}: {exc}",
                               Location(src.file)))
            continue
        if isinstance(result, (Problem, str)):
            result = [result]
        try:
            items = list(result or [])
        except TypeError:
            items = [f"plugin '{impl.plugin_name}' returned {type(result).__name__} from validate_protocol"]
        for p in items:
            if isinstance(p, Problem):
                path = tuple(getattr(p.where, "path", ()) or ())
                out.append(Problem(str(p.message), src.locate(path), p.hint))
            else:
                out.append(Problem(str(p), Location(src.file)))
    return out


# Top-level sections whose errors would make the design checks misleading: with
# these broken, cross-references would be checked against defaults.
_DESIGN_CORE = {"variables", "phases", "participants"}
_DUMMIES: dict[str, Any] = {"format": 1, "name": "unnamed", "method": {"plugin": "unknown"}}


def _design_view(data: dict, exc: ValidationError) -> Protocol | None:
    """A Protocol for the design checks with the broken top-level sections reset, or None.

    So a typo in `safety` does not hide a wrong variable name in a phase; but
    when variables, phases or participants are themselves broken, the design
    checks are skipped rather than run against defaults.
    """
    broken = {e["loc"][0] for e in exc.errors() if e.get("loc")}
    if not broken or broken & _DESIGN_CORE or any(not isinstance(k, str) for k in broken):
        return None
    view = {k: v for k, v in data.items() if k not in broken}
    for k in broken:
        if k in _DUMMIES:
            view[k] = _DUMMIES[k]
    try:
        return Protocol.model_validate(view)
    except ValidationError:
        return None


def sort_problems(problems: list[Problem]) -> list[Problem]:
    """Problems in file order (file, line, column); unlocated ones first, stable otherwise."""
    def key(p: Problem):
        w = p.where
        return (w.file or "", w.line or 0, w.column or 0)

    return sorted(problems, key=key)


def check_text(text: str, *, path: Path | None = None, pm=None, backend: str | None = None,
               file: str | None = None, rig_file: tuple[str, str] | None = None
               ) -> tuple[LoadedProtocol | None, list[Problem]]:
    """Validate protocol text; returns (LoadedProtocol or None, every problem found).

    ``rig_file`` (path, text) stands for the rig file the protocol names
    (resume passes the one recorded with the run); None reads it from disk.
    """
    file = file or (str(path) if path is not None else None)
    pm = _get_pm(pm)
    chk = _Checker(pm)
    src = _parse(text, file, chk.problems)
    if src is None:
        return None, chk.problems
    data: dict = src.data
    base = path.parent if path is not None else Path.cwd()

    # The rig is checked on its own (a union would report it twice).
    rig_data = data.get("rig")
    rig: Rig | None = None
    rig_path: Path | None = None
    rig_text: str | None = None
    device_options: dict[str, BaseModel] = {}
    eff_cli = backend if backend is not None else (data.get("backend") if isinstance(data.get("backend"), str)
                                                   else None)
    if isinstance(rig_data, dict):
        rig, device_options = _rig_from_source(src, rig_data, ("rig",), chk, eff_cli)
    elif isinstance(rig_data, str):
        rig, rig_path, device_options, rig_text = _load_rig_file(rig_data, base, chk, src.locate(("rig",)), eff_cli,
                                                                 recorded=rig_file)
    elif "rig" in data:
        chk.problems.append(src.problem(("rig",), "expected a rig name, a path or an inline rig mapping",
                                        "rig: NAME (devices/rigs/NAME.yaml), a path to a rig file, or a mapping with devices"))
    schema_data = dict(data)
    if "rig" in data:
        schema_data["rig"] = rig if rig is not None else Rig(devices={})
    protocol: Protocol | None = None
    design_view: Protocol | None = None
    slips = bool_number_problems(Protocol, schema_data, src)
    chk.problems.extend(slips)
    try:
        protocol = Protocol.model_validate(schema_data)
        design_view = protocol
    except ValidationError as exc:
        slipped = {p.where.path for p in slips}  # a strict field refuses the boolean again: report it once
        chk.problems.extend(p for p in pydantic_problems(exc, schema_data, src, Protocol)
                            if p.where.path not in slipped)
        design_view = _design_view(schema_data, exc)

    method_cls, method_options = chk.plugin(src, "method", data.get("method"), ("method",))
    world_options = None
    if data.get("world") is not None:
        _, world_options = chk.plugin(src, "world", data.get("world"), ("world",))
    criterion_options = None
    criterion_cls = None
    success = data.get("success")
    if isinstance(success, dict):
        # "operator" needs no plugin: accepted even when no criterion plugin registers it
        if success.get("plugin") != "operator" or _registered(pm, "criterion", "operator"):
            criterion_cls, criterion_options = chk.plugin(src, "criterion", success, ("success",))
    metric_options: list[BaseModel] = []
    metric_pairs: list[tuple[type | None, BaseModel | None]] = []
    if isinstance(data.get("metrics"), list):
        for i, ref in enumerate(data["metrics"]):
            mcls, opts = chk.plugin(src, "metric", ref, ("metrics", i))
            metric_pairs.append((mcls, opts))
            if opts is not None:
                metric_options.append(opts)
    if criterion_cls is not None and criterion_options is not None and method_cls is not None \
            and method_options is not None:
        chk.problems.extend(_criterion_metric_problems(src, success, criterion_cls, criterion_options,
                                                       (method_cls, method_options), metric_pairs))
    participants = data.get("participants")
    raw_model = participants.get("model", {}) if isinstance(participants, dict) else {}
    participant_model: BaseModel | dict = raw_model if isinstance(raw_model, dict) else {}
    if method_cls is not None and getattr(method_cls, "ParticipantModel", None) is not None \
            and isinstance(raw_model, dict):
        pmodel = chk.options(src, method_cls, raw_model, ("participants", "model"), attr="ParticipantModel")
        if pmodel is not None:
            participant_model = pmodel
    if method_cls is not None and rig is not None:
        roles = getattr(method_cls, "roles", {}) or {}
        missing = [r for r in roles if r not in rig.devices]
        if missing:
            chk.problems.append(src.problem(
                ("rig",), f"method '{data['method']['plugin']}' needs rig role(s) {missing}, which the rig lacks",
                f"the rig has: {', '.join(rig.devices) or '(no devices)'}; needed: "
                + ", ".join(f"{r} ({k})" for r, k in roles.items())))

    if protocol is not None and rig is not None:
        for role in protocol.faults.inject:  # faults injected into a device the rig does not have
            if role not in rig.devices:
                chk.problems.append(src.problem(("faults", "inject", role),
                                                f"faults.inject names the role '{role}', which the rig lacks",
                                                did_you_mean(role, rig.devices)))
        chk.problems.extend(_real_injection_problems(protocol, rig, backend, src, rig_data, rig_path))

    if design_view is not None:
        from softlab.protocol.checks import design_problems

        for p in design_problems(design_view):
            chk.problems.append(Problem(p.message, src.locate(p.where.path), p.hint))
    if protocol is not None and not chk.problems:
        chk.problems.extend(_hook_problems(pm, protocol, src))
    if chk.problems or protocol is None or rig is None or method_options is None:
        if not chk.problems:
            chk.problems.append(Problem("the protocol could not be loaded", Location(file)))
        return None, sort_problems(chk.problems)
    eff_backend = backend or protocol.backend or rig.backend
    loaded = LoadedProtocol(
        path=path, text=text, sha256=hashlib.sha256(text.encode("utf-8")).hexdigest(), protocol=protocol,
        rig=rig, rig_path=rig_path, backend=eff_backend, method_options=method_options,
        world_options=world_options, device_options=device_options, criterion_options=criterion_options,
        metric_options=metric_options, participant_model=participant_model, rig_text=rig_text,
    )
    return loaded, []


def _real_injection_problems(protocol: Protocol, rig: Rig, backend: str | None, src: Source, rig_data: Any,
                             rig_path: Path | None) -> list[Problem]:
    """Injected faults on a device of the real backend, without ``faults.allow_real``: located problems."""
    from softlab.hardware.faults import REAL_INJECTION_HINT, declared_faults, real_injection_problem

    out = []
    eff = backend or protocol.backend or rig.backend
    for role, items in declared_faults(rig, protocol).items():
        why = real_injection_problem(role, rig.devices[role].backend or eff, protocol)
        if not why:
            continue
        _, where, path = items[0]
        if where == "protocol" or isinstance(rig_data, dict):
            loc = src.locate(path if where == "protocol" else ("rig",) + path)
        else:  # the rig's own file: its lines are not this Source's
            loc = Location(str(rig_path) if rig_path else None, path=path)
        out.append(Problem(why, loc, REAL_INJECTION_HINT))
    return out


def _criterion_metric_problems(src: Source, success: dict, criterion_cls: type, criterion_options: Any,
                               method: tuple, metrics: list[tuple]) -> list[Problem]:
    """A criterion that reads a metric no plugin of the protocol produces (a typo failed every trial).

    Checked only when the method and every metric plugin declare their
    metric names (``metric_names``); an undeclared producer leaves it unknown.
    """
    used_fn = getattr(criterion_cls, "metrics_used", None)
    used = [str(m) for m in (used_fn(criterion_options) if callable(used_fn) else ())]
    if not used:
        return []
    produced: set[str] = set()
    for cls, opts in [method, *metrics]:
        names_fn = getattr(cls, "metric_names", None) if cls is not None else None
        names = names_fn(opts) if callable(names_fn) and opts is not None else None
        if names is None:
            return []
        produced |= {str(n) for n in names}
    opts = success.get("options")
    path = ("success", "options", "metric") if isinstance(opts, dict) and "metric" in opts else ("success",)
    out = []
    for m in used:
        if m not in produced:
            hint = did_you_mean(m, sorted(produced)) or f"the protocol's plugins produce: {', '.join(sorted(produced))}"
            out.append(src.problem(path, f"criterion '{success.get('plugin')}' reads metric '{m}', which neither "
                                         f"the method nor a metric plugin of this protocol produces", hint))
    return out


def load_protocol(path: str | Path, *, pm=None, backend: str | None = None, text: str | None = None,
                  rig_file: tuple[str, str] | None = None) -> LoadedProtocol:
    """Load and fully validate a protocol file (or `text`, reported as `path`). Raises ProtocolError.

    ``rig_file`` (path, text): the rig file to use instead of reading the one the protocol names.
    """
    p = Path(path) if path is not None else None
    if backend is not None and backend not in ("sim", "real"):
        raise ProtocolError([Problem(f"unknown backend '{backend}'", Location(), "use sim or real")])
    if text is None:
        if p is None:
            raise ProtocolError([Problem("no protocol file given")])
        text = yamlsrc.read_text(p)
    loaded, problems = check_text(text, path=p, pm=pm, backend=backend, rig_file=rig_file)
    if problems or loaded is None:
        raise ProtocolError(problems)
    return loaded


def is_rig_document(text: str) -> bool:
    """Whether text reads as a rig file (devices, no method or phases) rather than a protocol."""
    src, problems = yamlsrc.parse(text)
    data = src.data
    return isinstance(data, dict) and "devices" in data and "method" not in data and "phases" not in data


def check_rig_text(text: str, *, path: Path | None = None, pm=None, backend: str | None = None,
                   file: str | None = None) -> tuple[Rig | None, list[Problem]]:
    """Validate a rig file's text (schema and device plugins' options); returns (Rig or None, problems)."""
    file = file or (str(path) if path is not None else None)
    chk = _Checker(_get_pm(pm))
    src = _parse(text, file, chk.problems)
    if src is None:
        return None, chk.problems
    rig, _ = _rig_from_source(src, src.data, (), chk, backend)
    if chk.problems:
        return None, sort_problems(chk.problems)
    return rig, []
