"""Plain CLI values without pydantic: typer builds a pydantic TypeAdapter for every parameter it coerces.

typer (0.2x, with its vendored click) coerces each command-line value with a
pydantic ``TypeAdapter``: importing ``typer._adapters`` pulls in pydantic and
its plugin scan, and building the adapters costs more than ``import typer``
itself, in every command, before it does anything
(``benchmarks/bench_commands.py``). The values softlab's commands take are
nearly all plain strings, integers, floats and paths; for those this module
gives typer a runtime parameter that converts them directly when the text is
plainly of its type, and hands anything else (a malformed number, a value
from an environment variable, a list, a choice, a constrained number) to
typer's own pydantic path, so errors keep typer's exact messages. Paths still
go through typer's ``coerce_cli_path`` (exists, dir_okay, ... checks).

``install()`` is idempotent and does nothing on a typer without these
internals (older or newer layouts): the CLI then works as typer ships it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

_INT = re.compile(r"[+-]?[0-9]+\Z")
_FLOAT = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?\Z")
_MISS = object()  # not plainly of its type: typer's own coercion decides (and words the error)


def _kind(descriptor: Any) -> str | None:
    """Which plain conversion a parameter takes, or None for typer's own."""
    info = descriptor.parameter_info
    if descriptor.file_annotation is not None or getattr(info, "parser", None) is not None:
        return None
    ann = descriptor.annotation
    if getattr(ann, "__origin__", None) is list and len(getattr(ann, "__args__", ())) == 1:
        inner = _leaf(ann.__args__[0], info)
        return None if inner is None else "list"
    return _leaf(ann, info)


def _leaf(ann: Any, info: Any) -> str | None:
    if ann is str or ann is bool:
        return ann.__name__
    if ann is int or ann is float:
        if info.min is not None or info.max is not None or info.clamp:
            return None
        return ann.__name__
    if isinstance(ann, type) and issubclass(ann, Enum):
        return "enum"
    if isinstance(ann, type) and issubclass(ann, Path) and getattr(info, "path_type", None) is None:
        return "path"
    return None


def _convert(kind: str, ann: Any, info: Any, value: Any, param: Any, ctx: Any, fns: dict) -> Any:
    """The value converted, or _MISS when it is not plainly of the parameter's type."""
    if kind == "str":
        return value if type(value) is str else _MISS
    if kind == "bool":
        return value if type(value) is bool else _MISS
    if kind == "int":
        if type(value) is int:
            return value
        return int(value) if type(value) is str and _INT.match(value) else _MISS
    if kind == "float":
        if type(value) is float:
            return value
        return float(value) if type(value) is str and _FLOAT.match(value) else _MISS
    if kind == "enum":
        try:
            return fns["choice"](value, choices=tuple(ann), case_sensitive=info.case_sensitive, ctx=ctx)
        except ValueError:
            return _MISS
    if kind == "path":
        if not isinstance(value, (str, Path)):
            return _MISS
        return fns["path"](value if isinstance(value, ann) else ann(value), info, path_type=ann, param=param, ctx=ctx)
    if kind == "list":
        inner = ann.__args__[0]
        ikind = _leaf(inner, info)
        items = value if isinstance(value, (list, tuple)) else [value]
        out = [_convert(ikind, inner, info, v, param, ctx, fns) for v in items]
        return _MISS if any(v is _MISS for v in out) else out
    return _MISS  # pragma: no cover


def install() -> bool:
    """Route plain parameters around typer's pydantic adapters; True when installed (or already)."""
    try:
        from typer import _coercion, _param_types, core
    except ImportError:
        return False
    build = getattr(core, "build_runtime_param", None)
    base = getattr(_coercion, "RuntimeParam", None)
    fns = {"path": getattr(_param_types, "coerce_cli_path", None),
           "choice": getattr(_param_types, "coerce_cli_choice", None)}
    if build is None or base is None or None in fns.values():
        return False
    if getattr(build, "softlab_plain", False):
        return True

    @dataclass(frozen=True)
    class PlainRuntimeParam(base):  # type: ignore[misc, valid-type]
        """A str/bool/int/float/Enum/Path (or list of one) parameter converted without pydantic when plain."""

        kind: str = "str"
        descriptor: Any = None

        def _typer(self):
            full = self.__dict__.get("_full")
            if full is None:
                full = build(self.descriptor)
                object.__setattr__(self, "_full", full)
            return full

        def _coerce_value(self, value: Any, param: Any, ctx: Any) -> Any:
            out = _convert(self.kind, self.annotation, self.parameter_info, value, param, ctx, fns)
            if out is _MISS:
                return self._typer()._coerce_value(value, param, ctx)
            return out

    def plain_build_runtime_param(descriptor: Any) -> Any:
        kind = _kind(descriptor)
        if kind is None:
            return build(descriptor)
        return PlainRuntimeParam(parameter_info=descriptor.parameter_info, annotation=descriptor.annotation,
                                 kind=kind, descriptor=descriptor)

    plain_build_runtime_param.softlab_plain = True  # type: ignore[attr-defined]
    core.build_runtime_param = plain_build_runtime_param
    return True
