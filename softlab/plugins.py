"""The plugin manager: loads built-in and third-party plugins the same way, and keeps the registries.

Plugins are modules (or objects) with pluggy hook implementations, found
through the entry-point group ``softlab``. The built-ins in ``softlab_plugins``
are listed in softlab's own pyproject under that group, so they load exactly as
a lab's own package does.

Environment:

- ``SOFTLAB_PLUGINS``: comma-separated allow-list of entry-point names; only
  these load (``SOFTLAB_PLUGINS=`` with nothing loads none).
- ``SOFTLAB_DISABLE_PLUGINS``: comma-separated block-list of entry-point names.
- ``SOFTLAB_EXTRA_PLUGINS``: comma-separated importable module names loaded as
  plugins without an installed distribution (origin "env"): handy for a lab's
  scripts and for tests that run ``softlab`` in a subprocess.
- ``SOFTLAB_TRACE_PLUGINS=1``: print on stderr what loads, from where, and
  what each plugin registers.

A plugin that fails is recorded in ``failed`` (plugin -> why) and the rest go
on: one that cannot be imported, one that implements a hook softlab does not
have (a misspelt ``register_method``: the nearest hook is named), one whose
``register_*`` hook raises.
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass
from importlib import metadata
from typing import Any, Iterable

import pluggy

from softlab import hookspecs
from softlab.errors import PluginError, did_you_mean

ENTRY_POINT_GROUP = "softlab"
COMMANDS_GROUP = "softlab.commands"

#: kind -> the hook that registers classes of that kind
KINDS: dict[str, str] = {
    "hand": "register_hands",
    "gripper": "register_grippers",
    "arm": "register_arms",
    "sensor": "register_sensors",
    "world": "register_worlds",
    "method": "register_methods",
    "criterion": "register_criteria",
    "metric": "register_metrics",
    "executor": "register_executors",
}
DEVICE_KINDS = ("hand", "gripper", "arm", "sensor")


@dataclass(frozen=True)
class Registered:
    """One registered class and where it came from."""

    kind: str
    name: str
    cls: type
    plugin: str  # the plugin (entry point or registered object) that provided it
    origin: str  # "builtin", a distribution name, or "local"
    version: str | None

    @property
    def summary(self) -> str:
        return getattr(self.cls, "summary", None) or (self.cls.__doc__ or "").strip().split("\n")[0]

    def options_schema(self) -> dict:
        options = getattr(self.cls, "Options", None)
        if options is None or not hasattr(options, "model_json_schema"):
            return {}
        return options.model_json_schema()

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "name": self.name,
            "summary": self.summary,
            "version": self.version,
            "origin": self.origin,
            "plugin": self.plugin,
            "options": self.options_schema(),
        }


def _trace(message: str) -> None:
    """With SOFTLAB_TRACE_PLUGINS set (to anything but 0 or empty): what loads, from where, what it registers."""
    if os.environ.get("SOFTLAB_TRACE_PLUGINS", "") not in ("", "0"):
        import sys

        sys.stderr.write(f"softlab plugins: {message}\n")


def _env_list(name: str) -> list[str] | None:
    raw = os.environ.get(name)
    if raw is None:
        return None
    return [x.strip() for x in raw.split(",") if x.strip()]


def _entry_points(group: str) -> list[metadata.EntryPoint]:
    return list(metadata.entry_points(group=group))


class Registry:
    """Classes of one kind by name. Refuses duplicates; unknown names get the nearest match."""

    def __init__(self, kind: str):
        self.kind = kind
        self._items: dict[str, Registered] = {}

    def add(self, item: Registered) -> None:
        if item.name in self._items:
            other = self._items[item.name]
            raise PluginError(
                f"{self.kind} '{item.name}' is registered twice: by plugin '{other.plugin}' "
                f"({other.cls.__module__}.{other.cls.__qualname__}) and by plugin '{item.plugin}' "
                f"({item.cls.__module__}.{item.cls.__qualname__})",
                hint=f"disable one with SOFTLAB_DISABLE_PLUGINS={item.plugin}",
            )
        self._items[item.name] = item

    def get(self, name: str) -> Registered:
        try:
            return self._items[name]
        except KeyError:
            raise PluginError(
                f"unknown {self.kind} '{name}'", hint=did_you_mean(name, self._items)
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def names(self) -> list[str]:
        return sorted(self._items)

    def items(self) -> list[Registered]:
        return [self._items[n] for n in self.names()]


class PluginManager:
    """Loads plugins and builds one Registry per kind."""

    def __init__(self, load_entry_points: bool = True, extra: Iterable[tuple[str, Any]] = ()):
        self.pm = pluggy.PluginManager(hookspecs.PROJECT)
        self.pm.add_hookspecs(hookspecs)
        self._origins: dict[str, tuple[str, str | None]] = {}
        self.failed: dict[str, str] = {}
        if load_entry_points:
            self._load_entry_points()
        for name, obj in extra:
            self.add(obj, name=name)
        self._registries: dict[str, Registry] | None = None
        self._check_unknown_hooks()

    def _check_unknown_hooks(self) -> None:
        """A plugin implementing a hook softlab does not have (``register_method`` for
        ``register_methods``) would be ignored without a word: it is reported as failed, naming the
        nearest hook, and unregistered."""
        from softlab.errors import nearest

        specs = [n for n, c in vars(self.pm.hook).items() if hasattr(c, "has_spec") and c.has_spec()]
        bad: dict[str, list[str]] = {}
        for name in list(vars(self.pm.hook)):
            caller = getattr(self.pm.hook, name, None)
            if caller is None or not hasattr(caller, "get_hookimpls") or caller.has_spec():
                continue
            for impl in caller.get_hookimpls():
                if not impl.optionalhook:
                    bad.setdefault(impl.plugin_name, []).append(name)
        for plugin_name, names in bad.items():
            parts = []
            for n in sorted(names):
                near = nearest(n, specs)
                parts.append(f"'{n}'" + (f" (did you mean '{near}'?)" if near else ""))
            self.failed[plugin_name] = f"implements {', '.join(parts)}, which softlab has no hook for"
            plugin = self.pm.get_plugin(plugin_name)
            if plugin is not None:
                self.pm.unregister(plugin, name=plugin_name)
            self._registries = None

    # -- loading -------------------------------------------------------------
    def _load_entry_points(self) -> None:
        allow = _env_list("SOFTLAB_PLUGINS")
        block = set(_env_list("SOFTLAB_DISABLE_PLUGINS") or [])
        for ep in _entry_points(ENTRY_POINT_GROUP):
            if allow is not None and ep.name not in allow:
                continue
            if ep.name in block:
                continue
            if self.pm.has_plugin(ep.name):
                continue
            try:
                obj = ep.load()
            except Exception as exc:  # a broken third-party plugin must not take softlab down
                self.failed[ep.name] = f"{type(exc).__name__}: {exc}"
                _trace(f"{ep.name}: failed to load {ep.value}: {type(exc).__name__}: {exc}")
                continue
            dist = getattr(ep, "dist", None)
            dist_name = dist.name if dist is not None else None
            origin = "builtin" if dist_name == "softlab" else (dist_name or "unknown")
            version = dist.version if dist is not None else None
            self.pm.register(obj, name=ep.name)
            self._origins[ep.name] = (origin, version)
            _trace(f"{ep.name}: loaded {ep.value} from {getattr(obj, '__file__', '?')} "
                   f"({origin}{' ' + version if version else ''})")
        for module_name in _env_list("SOFTLAB_EXTRA_PLUGINS") or []:
            if module_name in block or self.pm.has_plugin(module_name):
                continue
            try:
                import importlib

                obj = importlib.import_module(module_name)
            except Exception as exc:
                self.failed[module_name] = f"{type(exc).__name__}: {exc}"
                _trace(f"{module_name}: failed to import (SOFTLAB_EXTRA_PLUGINS): {type(exc).__name__}: {exc}")
                continue
            self.pm.register(obj, name=module_name)
            self._origins[module_name] = ("env", None)
            _trace(f"{module_name}: loaded from {getattr(obj, '__file__', '?')} (SOFTLAB_EXTRA_PLUGINS)")

    def add(self, obj: Any, name: str | None = None, origin: str = "local") -> str:
        """Register a plugin object in-process (tests, notebooks). Returns its plugin name."""
        name = name or getattr(obj, "__name__", None) or repr(obj)
        if self.pm.has_plugin(name):
            raise PluginError(f"a plugin named '{name}' is already registered")
        self.pm.register(obj, name=name)
        self._origins[name] = (origin, None)
        self._registries = None
        if hasattr(self, "_registries"):
            self._check_unknown_hooks()
        return name

    # -- registries ----------------------------------------------------------
    def _build(self) -> dict[str, Registry]:
        regs = {kind: Registry(kind) for kind in KINDS}
        for kind, hook_name in KINDS.items():
            hook = getattr(self.pm.hook, hook_name)
            for impl in hook.get_hookimpls():
                plugin_name = impl.plugin_name
                origin, version = self._origins.get(plugin_name, ("local", None))

                got: list[Registered] = []

                def register(cls: type, _kind=kind, _plugin=plugin_name, _o=origin, _v=version) -> None:
                    name = getattr(cls, "name", None)
                    if not name or not isinstance(name, str):
                        raise PluginError(
                            f"plugin '{_plugin}' registered a {_kind} class {cls!r} without a string `name`"
                        )
                    got.append(Registered(_kind, name, cls, _plugin, _o, _v))

                # each implementation on its own: one that raises is recorded against its plugin and
                # the others still register (a duplicate name or a nameless class stays an error)
                try:
                    impl.function(register=register)
                except PluginError:
                    raise
                except Exception as exc:
                    self.failed[plugin_name] = f"{hook_name} raised {type(exc).__name__}: {exc}"
                    _trace(f"{plugin_name}: {hook_name} raised {type(exc).__name__}: {exc}")
                    continue
                for item in got:
                    regs[kind].add(item)
                    _trace(f"{plugin_name}: registered {kind} '{item.name}' ({item.cls.__module__}.{item.cls.__qualname__})")
        return regs

    @property
    def registries(self) -> dict[str, Registry]:
        if self._registries is None:
            self._registries = self._build()
        return self._registries

    def registry(self, kind: str) -> Registry:
        if kind not in KINDS:
            raise PluginError(f"unknown plugin kind '{kind}'", hint=did_you_mean(kind, KINDS))
        return self.registries[kind]

    def get(self, kind: str, name: str) -> Registered:
        return self.registry(kind).get(name)

    def find_device(self, name: str) -> Registered:
        """A device class by name, whatever its kind (rig files name devices by plugin name only)."""
        for kind in DEVICE_KINDS:
            reg = self.registries[kind]
            if name in reg:
                return reg.get(name)
        names = [n for k in DEVICE_KINDS for n in self.registries[k].names()]
        raise PluginError(f"unknown device '{name}'", hint=did_you_mean(name, names))

    def all(self) -> list[Registered]:
        return [item for kind in KINDS for item in self.registries[kind].items()]

    @property
    def hook(self):
        return self.pm.hook


_default: PluginManager | None = None
_lock = threading.Lock()


def get_plugin_manager() -> PluginManager:
    """The process-wide plugin manager, loaded on first use."""
    global _default
    with _lock:
        if _default is None:
            _default = PluginManager()
        return _default


def set_plugin_manager(pm: PluginManager | None) -> None:
    """Replace the process-wide manager (tests use this to install fakes)."""
    global _default
    with _lock:
        _default = pm


def command_groups() -> dict[str, metadata.EntryPoint]:
    """Plugin command groups declared in entry-point metadata (nothing is imported)."""
    block = set(_env_list("SOFTLAB_DISABLE_PLUGINS") or [])
    return {ep.name: ep for ep in _entry_points(COMMANDS_GROUP) if ep.name not in block}
