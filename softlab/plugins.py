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

Discovery is cached (softlab.plugin_cache): while the installed
distributions, the plugins' source files and these variables are unchanged,
a manager lists the registered classes from the cache and imports a
plugin's module only when one of its classes is used (``Registered.cls``)
or one of its hooks is called (``hookimpls``); ``hook`` and ``pm`` load every
plugin first. The register hooks run when the cache is (re)built.

A plugin that fails is recorded in ``failed`` (plugin -> why) and the rest go
on: one that cannot be imported, one that implements a hook softlab does not
have (a misspelt ``register_method``: the nearest hook is named), one whose
``register_*`` hook raises.
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass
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


class LazyRegistered(Registered):
    """A registered class known from the discovery cache: its module is imported when ``cls`` is first used."""

    def __init__(self, kind: str, name: str, plugin: str, origin: str, version: str | None, module: str,
                 qualname: str, summary: str, options: dict | None, on_stale=None):
        for k, v in (("kind", kind), ("name", name), ("plugin", plugin), ("origin", origin), ("version", version)):
            object.__setattr__(self, k, v)
        object.__setattr__(self, "_where", (module, qualname))
        object.__setattr__(self, "_summary", summary)
        object.__setattr__(self, "_options", options)
        object.__setattr__(self, "_on_stale", on_stale)

    @property
    def cls(self) -> type:  # type: ignore[override]
        got = self.__dict__.get("_cls")
        if got is None:
            import importlib

            module, qualname = self._where
            try:
                got = importlib.import_module(module)
                for part in qualname.split("."):
                    got = getattr(got, part)
            except Exception as exc:
                if self._on_stale is not None:
                    self._on_stale()
                raise PluginError(
                    f"plugin '{self.plugin}': {self.kind} '{self.name}' is no longer at {module}.{qualname} "
                    f"({type(exc).__name__}: {exc})",
                    hint="run the command again: softlab's plugin cache was out of date and is cleared",
                ) from None
            object.__setattr__(self, "_cls", got)
        return got

    @property
    def summary(self) -> str:
        return self._summary

    def options_schema(self) -> dict:
        if self._options is None:
            return super().options_schema()
        return self._options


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


def _entry_points(group: str) -> list:
    """The group's entry points (``importlib.metadata`` ones, or the cache's while nothing was installed since)."""
    from softlab import plugin_cache

    return plugin_cache.entry_points(group)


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
        self._pm = pluggy.PluginManager(hookspecs.PROJECT)
        self._pm.add_hookspecs(hookspecs)
        self._origins: dict[str, tuple[str, str | None]] = {}
        self.failed: dict[str, str] = {}
        self._lazy: dict | None = None  # the cache's registry section while the plugins are not all imported
        self._cache_key: str | None = None  # set when this manager's registries may be written to the cache
        self._eps: dict[str, Any] = {}
        extra = list(extra)
        if load_entry_points:
            self._discover(cacheable=not extra)
        for name, obj in extra:
            self.add(obj, name=name)
        self._registries: dict[str, Registry] | None = None
        self._check_unknown_hooks()

    # -- the discovery cache ---------------------------------------------------
    def _discover(self, cacheable: bool) -> None:
        """Entry points, and the registries from the cache when it matches (else import every plugin)."""
        from softlab import plugin_cache

        if not cacheable or not plugin_cache.enabled() or os.environ.get("SOFTLAB_EXTRA_PLUGINS") is not None:
            self._load_entry_points()
            return
        eps = _entry_points(ENTRY_POINT_GROUP)
        self._eps = {ep.name: ep for ep in eps}
        described = [[ep.name, ep.value, *((ep.dist.name, ep.dist.version) if getattr(ep, "dist", None) else
                                         (None, None))] for ep in eps]
        key = plugin_cache._digest([described, os.environ.get("SOFTLAB_PLUGINS"),
                                    os.environ.get("SOFTLAB_DISABLE_PLUGINS"),
                                    plugin_cache.sources_key([ep.value.split(":")[0] for ep in eps])])
        section = plugin_cache.read().get("registry")
        if isinstance(section, dict) and section.get("key") == key:
            self._lazy = section
            self.failed = dict(section.get("failed", {}))
            self._origins = {k: (v[0], v[1]) for k, v in section.get("origins", {}).items()}
            _trace(f"registries from the cache {plugin_cache.cache_file()}")
            return
        self._load_entry_points(eps)
        self._cache_key = key

    def _forget_cache(self) -> None:
        from softlab import plugin_cache

        plugin_cache.update(registry=None)

    def _save_cache(self, regs: dict[str, Registry]) -> None:
        from softlab import plugin_cache

        classes = []
        for kind in KINDS:
            for item in regs[kind].items():
                try:
                    options: dict | None = item.options_schema()
                except Exception:  # a schema pydantic cannot write: computed on use, as without a cache
                    options = None
                classes.append({"kind": kind, "name": item.name, "plugin": item.plugin, "origin": item.origin,
                                "version": item.version, "module": item.cls.__module__,
                                "qualname": item.cls.__qualname__, "summary": item.summary, "options": options})
        register_hooks = set(KINDS.values())
        hooks = {}
        for name, caller in vars(self._pm.hook).items():
            if name in register_hooks or not (hasattr(caller, "has_spec") and caller.has_spec()):
                continue
            impls = [impl.plugin_name for impl in caller.get_hookimpls()]
            if impls:
                hooks[name] = impls
        plugin_cache.update(registry={"key": self._cache_key, "classes": classes, "failed": self.failed,
                                      "origins": {k: list(v) for k, v in self._origins.items()}, "hooks": hooks})

    def _lazy_registries(self) -> dict[str, Registry]:
        regs = {kind: Registry(kind) for kind in KINDS}
        for c in self._lazy.get("classes", []):
            regs[c["kind"]].add(LazyRegistered(c["kind"], c["name"], c["plugin"], c["origin"], c["version"],
                                               c["module"], c["qualname"], c["summary"], c["options"],
                                               on_stale=self._forget_cache))
        return regs

    def _load_plugin(self, name: str) -> None:
        """Import and register one entry-point plugin (a hook of it is about to be called)."""
        if self._pm.has_plugin(name) or name not in self._eps or name in self.failed:
            return
        try:
            obj = self._eps[name].load()
        except Exception as exc:
            self.failed[name] = f"{type(exc).__name__}: {exc}"
            return
        self._pm.register(obj, name=name)

    def _ensure_loaded(self) -> None:
        """Import every plugin (the cache answered until now): hooks of any plugin may be called next."""
        if self._lazy is None:
            return
        self._lazy = None
        self.failed = {}
        self._load_entry_points(list(self._eps.values()))
        self._registries = None
        self._check_unknown_hooks()

    @property
    def pm(self) -> pluggy.PluginManager:
        """The pluggy manager, with every plugin loaded."""
        self._ensure_loaded()
        return self._pm

    def hookimpls(self, hook_name: str) -> list:
        """The implementations of one hook, importing only the plugins that implement it (per the cache)."""
        if self._lazy is not None:
            for plugin in self._lazy.get("hooks", {}).get(hook_name, []):
                self._load_plugin(plugin)
            return getattr(self._pm.hook, hook_name).get_hookimpls()
        return getattr(self._pm.hook, hook_name).get_hookimpls()


    def _check_unknown_hooks(self) -> None:
        """A plugin implementing a hook softlab does not have (``register_method`` for
        ``register_methods``) would be ignored without a word: it is reported as failed, naming the
        nearest hook, and unregistered."""
        from softlab.errors import nearest

        specs = [n for n, c in vars(self._pm.hook).items() if hasattr(c, "has_spec") and c.has_spec()]
        bad: dict[str, list[str]] = {}
        for name in list(vars(self._pm.hook)):
            caller = getattr(self._pm.hook, name, None)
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
            plugin = self._pm.get_plugin(plugin_name)
            if plugin is not None:
                self._pm.unregister(plugin, name=plugin_name)
            self._registries = None

    # -- loading -------------------------------------------------------------
    def _load_entry_points(self, eps: list | None = None) -> None:
        allow = _env_list("SOFTLAB_PLUGINS")
        block = set(_env_list("SOFTLAB_DISABLE_PLUGINS") or [])
        for ep in (_entry_points(ENTRY_POINT_GROUP) if eps is None else eps):
            if allow is not None and ep.name not in allow:
                continue
            if ep.name in block:
                continue
            if self._pm.has_plugin(ep.name):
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
            self._pm.register(obj, name=ep.name)
            self._origins[ep.name] = (origin, version)
            _trace(f"{ep.name}: loaded {ep.value} from {getattr(obj, '__file__', '?')} "
                   f"({origin}{' ' + version if version else ''})")
        for module_name in _env_list("SOFTLAB_EXTRA_PLUGINS") or []:
            if module_name in block or self._pm.has_plugin(module_name):
                continue
            try:
                import importlib

                obj = importlib.import_module(module_name)
            except Exception as exc:
                self.failed[module_name] = f"{type(exc).__name__}: {exc}"
                _trace(f"{module_name}: failed to import (SOFTLAB_EXTRA_PLUGINS): {type(exc).__name__}: {exc}")
                continue
            self._pm.register(obj, name=module_name)
            self._origins[module_name] = ("env", None)
            _trace(f"{module_name}: loaded from {getattr(obj, '__file__', '?')} (SOFTLAB_EXTRA_PLUGINS)")

    def add(self, obj: Any, name: str | None = None, origin: str = "local") -> str:
        """Register a plugin object in-process (tests, notebooks). Returns its plugin name."""
        self._ensure_loaded()  # a local plugin joins every installed one
        self._cache_key = None  # registries with a local plugin are not the installation's
        name = name or getattr(obj, "__name__", None) or repr(obj)
        if self._pm.has_plugin(name):
            raise PluginError(f"a plugin named '{name}' is already registered")
        self._pm.register(obj, name=name)
        self._origins[name] = (origin, None)
        self._registries = None
        if hasattr(self, "_registries"):
            self._check_unknown_hooks()
        return name

    # -- registries ----------------------------------------------------------
    def _build(self) -> dict[str, Registry]:
        regs = {kind: Registry(kind) for kind in KINDS}
        for kind, hook_name in KINDS.items():
            hook = getattr(self._pm.hook, hook_name)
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
            if self._lazy is not None:
                self._registries = self._lazy_registries()
            else:
                self._registries = self._build()
                if self._cache_key is not None:
                    self._save_cache(self._registries)
                    self._cache_key = None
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
        """Every plugin's hooks (loads every plugin; ``hookimpls`` loads only a hook's own)."""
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


def command_groups() -> dict:
    """Plugin command groups declared in entry-point metadata (nothing is imported)."""
    block = set(_env_list("SOFTLAB_DISABLE_PLUGINS") or [])
    return {ep.name: ep for ep in _entry_points(COMMANDS_GROUP) if ep.name not in block}
