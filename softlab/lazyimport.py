"""A module imported when first used: for plugin modules whose classes a light command needs, but not numpy.

``softlab validate`` checks a protocol's device, world and method options:
it imports the plugin modules that define those classes, and each of them
imports numpy (about 0.1 s, most of the command's budget) only to use it in
methods the command never calls. In such a module,

    from softlab.lazyimport import module
    np = module("numpy")

binds a stand-in that imports numpy at its first attribute access, then
takes numpy's namespace and becomes a plain module object (its class is
switched to ``types.ModuleType``), so later ``np.array`` lookups cost what
they cost on numpy itself. While it is a stand-in, its class's
``__getattr__`` makes every lookup several times slower (CPython's slot
for a class-level ``__getattr__``), which a 1 kHz path would pay for ever.
A name numpy makes on demand (its own module ``__getattr__``, PEP 562:
``np.fft`` before ``numpy.fft`` is imported) is fetched from numpy by the
plain module's ``__getattr__`` and kept when it is a submodule. ``type(x) is
np.ndarray`` and the like see numpy's own objects.

Why not importlib.util.LazyLoader (or the lazy_loader package built on
it): it puts a half-made module into ``sys.modules`` and, on Python 3.11,
switches it to a plain module *before* running it, so a second thread
touching numpy during the first one's import finds it half empty
(CPython gh-114763, fixed in 3.12.3). Here ``sys.modules`` only ever holds
the real module, and the import goes through the import system's own
per-module lock: two threads that first touch the stand-in at once both
get the whole module.
"""

from __future__ import annotations

import importlib
import sys
import types


class _Deferred(types.ModuleType):
    """Stands for a module until its first attribute is asked for; then holds its namespace, as a plain module."""

    def __getattr__(self, attr: str):  # only called for names not (yet) in this object's own namespace
        if attr.startswith("__") and attr.endswith("__") and attr not in ("__version__", "__file__", "__path__"):
            raise AttributeError(attr)  # copy/pickle/inspect probes: no import for them
        real = importlib.import_module(self.__name__)
        own = self.__dict__
        for key, value in real.__dict__.items():
            # not the module's own __getattr__ (PEP 562): the one below fetches from the real module and keeps
            # a submodule, where numpy's would hand it out again at every lookup
            if key not in ("__name__", "__spec__", "__loader__", "__getattr__"):
                own.setdefault(key, value)
        own["__getattr__"] = _fallback(real, own)
        # the namespace is whole: from now on a plain module (another thread that got here too just does it again)
        self.__class__ = types.ModuleType
        return _fetch(real, own, attr)

    def __repr__(self) -> str:
        state = "imported" if self.__name__ in sys.modules else "not imported yet"
        return f"<module {self.__name__!r} imported on first use ({state})>"


def _fetch(real: types.ModuleType, own: dict, attr: str):
    value = getattr(real, attr)  # names the module makes on demand (its own __getattr__) included
    if isinstance(value, types.ModuleType):
        own.setdefault(attr, value)  # a submodule handed out on demand (np.random): the next lookup is plain
    return value


def _fallback(real: types.ModuleType, own: dict):
    """The plain module's ``__getattr__`` (PEP 562): a name the real module has made since, or makes on demand."""
    def __getattr__(attr: str):
        return _fetch(real, own, attr)

    return __getattr__


def module(name: str) -> types.ModuleType:
    """``name``'s module when it is imported already, else a stand-in that imports it at first use."""
    got = sys.modules.get(name)
    return got if got is not None else _Deferred(name)
