"""The plugin discovery cache: entry points and registered classes, reused while the installation is unchanged.

Every ``softlab`` command used to scan every installed distribution's
metadata for entry points (``importlib.metadata``) and import every plugin
to learn what it registers, before doing its own work. Both answers depend
only on what is installed, so they are kept in one JSON file and reused while
its key still matches:

- the entry points (groups ``softlab`` and ``softlab.commands``) are keyed on
  the installed distributions: the name and modification time of every
  ``*.dist-info`` / ``*.egg-info`` / ``*.pth`` entry on ``sys.path``
  (installing, upgrading or removing a package rewrites its dist-info folder);
- the registered classes (kind, name, plugin, origin, version, where the class
  lives, its summary and options schema), the plugins that failed and which
  plugin implements which other hook are keyed, besides, on the entry points
  themselves, on ``SOFTLAB_PLUGINS`` / ``SOFTLAB_DISABLE_PLUGINS`` and on the
  source files of every plugin's top-level package (path, size and
  modification time of each ``.py``: an editable install changes no metadata
  when its code changes) and of softlab's own hook specifications.

A stale or unreadable file is a miss, never an error: the plugins load as
before and the file is rewritten. The file lives in ``$SOFTLAB_CACHE_DIR``,
else ``$XDG_CACHE_HOME/softlab``, else ``~/.cache/softlab``, one per
interpreter and ``sys.path``; ``SOFTLAB_NO_CACHE=1`` turns it off (and
``SOFTLAB_EXTRA_PLUGINS`` bypasses it: those modules are not installed
distributions). Writing is atomic (a temporary file renamed), and a cache
directory that cannot be written just means no cache.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any

FORMAT = 1
GROUPS = ("softlab", "softlab.commands")  # the entry-point groups softlab reads (softlab.plugins)
_SUFFIXES = (".dist-info", ".egg-info", ".pth", ".egg-link")


def enabled() -> bool:
    return os.environ.get("SOFTLAB_NO_CACHE", "") in ("", "0")


def cache_dir() -> Path:
    explicit = os.environ.get("SOFTLAB_CACHE_DIR")
    if explicit:
        return Path(explicit)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "softlab"


def cache_file() -> Path:
    who = hashlib.sha256(json.dumps([sys.executable, sys.path]).encode()).hexdigest()[:16]
    return cache_dir() / f"plugins-{who}.json"


def _digest(parts: Any) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()


def distributions_key() -> str:
    """What is installed: every distribution's metadata entry on sys.path, by name and modification time."""
    parts = []
    for entry in sys.path:
        if not entry:
            continue
        try:
            with os.scandir(entry) as it:
                for e in it:
                    if e.name.endswith(_SUFFIXES):
                        try:
                            parts.append((entry, e.name, e.stat().st_mtime_ns))
                        except OSError:
                            parts.append((entry, e.name, None))
        except OSError:  # not a directory (a zip, a missing path)
            continue
    parts.sort()
    return _digest([FORMAT, parts])


def sources_key(modules: list[str]) -> str:
    """The source files of these modules' top-level packages, and softlab's hook specifications."""
    import importlib.util

    parts: list[Any] = []
    here = Path(__file__).resolve().parent
    for f in (here / "hookspecs.py", here / "plugins.py", here / "plugin_cache.py"):
        try:
            st = f.stat()
            parts.append((str(f), st.st_size, st.st_mtime_ns))
        except OSError:
            parts.append((str(f), None, None))
    for top in sorted({m.split(".")[0] for m in modules}):
        try:
            spec = importlib.util.find_spec(top)  # a top-level lookup imports nothing
        except (ImportError, ValueError):
            spec = None
        if spec is None:
            parts.append((top, None))
            continue
        roots = list(spec.submodule_search_locations or []) or ([spec.origin] if spec.origin else [])
        for root in roots:
            if os.path.isfile(root):
                st = os.stat(root)
                parts.append((root, st.st_size, st.st_mtime_ns))
                continue
            for dirpath, dirnames, filenames in os.walk(root):
                dirnames[:] = sorted(d for d in dirnames if d != "__pycache__" and not d.startswith("."))
                for name in sorted(filenames):
                    if name.endswith(".py"):
                        p = os.path.join(dirpath, name)
                        try:
                            st = os.stat(p)
                            parts.append((p, st.st_size, st.st_mtime_ns))
                        except OSError:
                            parts.append((p, None, None))
    return _digest([FORMAT, parts])


def read() -> dict:
    if not enabled():
        return {}
    try:
        data = json.loads(cache_file().read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) and data.get("format") == FORMAT else {}


def write(data: dict) -> None:
    if not enabled():
        return
    path = cache_file()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps({**data, "format": FORMAT}, default=str), encoding="utf-8")
        os.replace(tmp, path)
    except OSError:  # a read-only home: no cache, nothing else changes
        pass


def update(**sections: Any) -> None:
    """Replace some sections of the cache file, keeping the others."""
    data = read()
    data.update(sections)
    write(data)


class CachedEntryPoint:
    """An entry point read from the cache: name, value, group, dist (name, version) and ``load()``.

    Loading imports the module and walks the attribute path as
    ``importlib.metadata.EntryPoint.load`` does, without importing
    ``importlib.metadata`` (a scan of every installed distribution).
    """

    __slots__ = ("name", "value", "group", "dist")

    class _Dist:
        __slots__ = ("name", "version")

        def __init__(self, name: str, version: str | None):
            self.name, self.version = name, version

    def __init__(self, name: str, value: str, group: str, dist_name: str | None, version: str | None):
        self.name, self.value, self.group = name, value, group
        self.dist = self._Dist(dist_name, version) if dist_name is not None else None

    @property
    def module(self) -> str:
        return self.value.split(":")[0].strip()

    def load(self) -> Any:
        import importlib

        module, _, attr = self.value.partition(":")
        obj = importlib.import_module(module.strip())
        for part in filter(None, attr.strip().split(".")):
            obj = getattr(obj, part)
        return obj

    def __repr__(self) -> str:
        return f"CachedEntryPoint(name={self.name!r}, value={self.value!r}, group={self.group!r})"


def entry_points(group: str) -> list:
    """The group's entry points: from the cache while the installed distributions are unchanged."""
    if not enabled() or group not in GROUPS:
        from importlib import metadata

        return list(metadata.entry_points(group=group))
    key = distributions_key()
    data = read()
    section = data.get("entry_points")
    if not (isinstance(section, dict) and section.get("key") == key):
        from importlib import metadata

        groups: dict[str, list] = {}
        for g in GROUPS:
            for ep in metadata.entry_points(group=g):
                dist = getattr(ep, "dist", None)
                groups.setdefault(g, []).append(
                    [ep.name, ep.value, dist.name if dist is not None else None,
                     dist.version if dist is not None else None])
        section = {"key": key, "groups": groups}
        data["entry_points"] = section
        data.pop("registry", None)  # keyed on these entry points: rebuilt at the next full load
        write(data)
    return [CachedEntryPoint(name, value, group, dist_name, version)
            for name, value, dist_name, version in section["groups"].get(group, [])]
