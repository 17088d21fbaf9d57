"""Pydantic validation errors turned into located Problems with hints.

A pydantic error's ``loc`` mixes data keys with the names of union members
("str", "function-after[...]"); walking the loc against the data keeps only
the real keys, so the loc becomes the YAML key path the Source can locate.
Unknown keys get "did you mean" from the field names of the model that
refused them; literal choices get the nearest allowed value.
"""

from __future__ import annotations

import re
import types
import typing
from typing import Any

from pydantic import BaseModel, ValidationError

from softlab.errors import Problem, did_you_mean, nearest
from softlab.protocol.yamlsrc import Source

_UNION_WORDS = {
    "str": "a string",
    "int": "an integer",
    "float": "a number",
    "bool": "true or false",
    "dict": "a mapping",
    "list": "a list",
}


def data_path(data: Any, loc: tuple) -> tuple:
    """The part of a pydantic loc that names real keys/indices of `data`."""
    out: list = []
    cur = data
    for part in loc:
        if isinstance(cur, dict) and isinstance(part, str) and part in cur:
            out.append(part)
            cur = cur[part]
        elif isinstance(cur, list) and isinstance(part, int) and 0 <= part < len(cur):
            out.append(part)
            cur = cur[part]
        elif isinstance(cur, dict) and isinstance(part, (str, int)) and not _is_member_tag(part):
            # a missing or unknown key: keep it (the error is about that key)
            out.append(part)
            cur = None
        # else: a union member tag or a validator name, not a data key
    return tuple(out)


def _is_member_tag(part: Any) -> bool:
    if not isinstance(part, str):
        return False
    return (
        part in _UNION_WORDS
        or "[" in part
        or part[:1].isupper()  # a model class name inside a union ("Rig")
        or part.startswith("literal")
    )


def _unwrap(annotation: Any) -> list:
    """Candidate types of an annotation (Optional/Union members, Annotated stripped)."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        out = []
        for a in typing.get_args(annotation):
            out.extend(_unwrap(a))
        return out
    return [annotation]


def model_at(root: type[BaseModel], path: tuple) -> type[BaseModel] | None:
    """The pydantic model that validates the mapping at `path` (None for plain dicts)."""
    current: list = [root]
    for part in path:
        nxt: list = []
        for t in current:
            origin = typing.get_origin(t)
            if isinstance(t, type) and issubclass(t, BaseModel):
                if isinstance(part, str) and part in t.model_fields:
                    nxt.extend(_unwrap(t.model_fields[part].annotation))
            elif origin in (list, tuple) and isinstance(part, int):
                args = typing.get_args(t)
                if args:
                    nxt.extend(_unwrap(args[0]))
            elif origin is dict:
                args = typing.get_args(t)
                if len(args) == 2:
                    nxt.extend(_unwrap(args[1]))
        current = nxt
        if not current:
            return None
    for t in current:
        if isinstance(t, type) and issubclass(t, BaseModel):
            return t
    return None


def _field_names(model: type[BaseModel] | None) -> list[str]:
    return list(model.model_fields) if model is not None else []


def _describe_input(value: Any) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "nothing (null)"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def pydantic_problems(
    exc: ValidationError, data: Any, src: Source, root: type[BaseModel], prefix: tuple = ()
) -> list[Problem]:
    """Every error of `exc` as a Problem located in `src`; `prefix` is where `data` sits in the file."""
    # Union members fail together: group by data path so one key gets one message.
    groups: dict[tuple, list[dict]] = {}
    for err in exc.errors(include_url=False):
        path = data_path(data, tuple(err.get("loc", ())))
        groups.setdefault(path, []).append(err)
    # A misspelt required key shows up twice (unknown 'plugn', missing 'plugin'):
    # report it once, as the unknown key whose nearest field is the missing one.
    missing_by_parent: dict[tuple, set] = {}
    for path, errs in groups.items():
        if path and any(e["type"] == "missing" for e in errs):
            missing_by_parent.setdefault(path[:-1], set()).add(path[-1])
    absorbed: set[tuple] = set()
    for path, errs in groups.items():
        if path and any(e["type"] == "extra_forbidden" for e in errs):
            near = nearest(str(path[-1]), [str(m) for m in missing_by_parent.get(path[:-1], ())])
            if near is not None:
                absorbed.add(path[:-1] + (near,))
    out: list[Problem] = []
    for path, errs in groups.items():
        full = prefix + path
        if full in src.rejected:
            continue  # the YAML reader already reported this value (a NaN, a bad scalar)
        types_ = {e["type"] for e in errs}
        first = errs[0]
        if "extra_forbidden" in types_:
            key = path[-1] if path else "?"
            fields = _field_names(model_at(root, path[:-1]))
            hint = did_you_mean(str(key), fields)
            if path[:-1] + (nearest(str(key), fields),) in absorbed:
                hint = f"did you mean '{nearest(str(key), fields)}'? (a required key)"
            out.append(src.problem(full, f"unknown key '{key}'", hint, key=True))
            continue
        if "missing" in types_:
            if path in absorbed:
                continue
            key = path[-1] if path else "?"
            parent = full[:-1]
            model = model_at(root, path[:-1])
            desc = ""
            if model is not None and isinstance(key, str) and key in model.model_fields:
                d = model.model_fields[key].description
                desc = f" ({d})" if d else ""
            out.append(Problem(f"missing required key '{key}'{desc}", _relocated(src, parent, full)))
            continue
        value = first.get("input")
        if len(errs) > 1 and all(e["type"].endswith("_type") or e["type"] in ("literal_error",) for e in errs):
            wanted = []
            for e in errs:
                w = _expected(e)
                if w and w not in wanted:
                    wanted.append(w)
            msg = f"expected {' or '.join(wanted)}, got {_describe_input(value)}"
            out.append(src.problem(full, msg))
            continue
        for e in errs:
            if e["type"] == "model_type":
                model = model_at(root, path)
                keys = ", ".join(_field_names(model))
                out.append(src.problem(full, f"expected a mapping ({keys}), got {_describe_input(value)}",
                                       _shape_hint(model, path, value)))
                continue
            out.append(src.problem(full, _message(e), _hint(e)))
    return out


def _shape_hint(model: type[BaseModel] | None, path: tuple, value: Any) -> str | None:
    """An example of the mapping a scalar or list should have been, for the common slips."""
    name = str(path[-1]) if path else "key"
    fields = _field_names(model)
    if isinstance(value, list) and "levels" in fields:
        return f"write {name}: {{levels: [{', '.join(str(v) for v in value[:4])}]}}"
    if isinstance(value, int) and not isinstance(value, bool) and "count" in fields:
        return f"write {name}: {{count: {value}}}"
    if isinstance(value, str) and "plugin" in fields:
        return f"write {name}: {{plugin: {value}}}"
    if isinstance(value, str) and "until" in fields:
        return f"write {name}: {{until: {value}, max_trials: N}}"
    return None


def _relocated(src: Source, parent: tuple, full: tuple):
    loc = src.locate(parent)
    return type(loc)(loc.file, loc.line, loc.column, full)


def _expected(err: dict) -> str:
    t = err["type"]
    base = t[: -len("_type")] if t.endswith("_type") else t
    if t == "literal_error":
        return "one of " + err.get("ctx", {}).get("expected", "")
    if base in _UNION_WORDS:
        return _UNION_WORDS[base]
    if base == "model":
        return "a mapping"
    return err.get("msg", t).replace("Input should be ", "")


def _message(err: dict) -> str:
    t = err["type"]
    msg = err.get("msg", "invalid value")
    value = err.get("input")
    if t == "value_error":
        msg = msg.removeprefix("Value error, ")
        return msg
    if t == "assertion_error":
        return msg.removeprefix("Assertion failed, ")
    return f"{msg[:1].lower()}{msg[1:]}, got {_describe_input(value)}"


def _hint(err: dict) -> str | None:
    if err["type"] == "literal_error":
        choices = re.findall(r"'([^']*)'", err.get("ctx", {}).get("expected", ""))
        value = err.get("input")
        if choices and isinstance(value, str):
            near = nearest(value, choices)
            if near:
                return f"did you mean '{near}'?"
        return None
    if err["type"] == "string_pattern_mismatch":
        return "start with a letter; use letters, digits, '_', '-' (and '.' in names)"
    return None


def _numeric_only(members: list) -> bool:
    """True when every non-None member of a field's type is int or float (so a bool can only be a slip)."""
    real = [t for t in members if t is not type(None)]
    return bool(real) and all(t in (int, float) for t in real)


def bool_number_problems(model: type[BaseModel], data: Any, src: Source, prefix: tuple = ()) -> list[Problem]:
    """Booleans given where only a number is meant (``rate_hz: true``).

    pydantic's lax mode reads true/false as 1/0 for int and float fields; in a
    protocol that is always a slip (``rate_hz: true`` ran at 1 Hz), so the
    mapping is walked against the model's field types and each one reported.
    """
    out: list[Problem] = []

    def walk(types_: list, value: Any, path: tuple) -> None:
        if isinstance(value, bool):
            if _numeric_only(types_):
                out.append(src.problem(prefix + path, f"{str(value).lower()} is a boolean where a number is meant",
                                       "write the number itself (1, 0.5, ...)"))
            return
        for t in types_:
            origin = typing.get_origin(t)
            if isinstance(t, type) and issubclass(t, BaseModel) and isinstance(value, dict):
                for key, v in value.items():
                    f = t.model_fields.get(key) if isinstance(key, str) else None
                    if f is not None:
                        walk(_unwrap(f.annotation), v, path + (key,))
                return
            if origin in (list, tuple) and isinstance(value, list):
                args = typing.get_args(t)
                positional = origin is tuple and not (len(args) == 2 and args[1] is Ellipsis)
                for i, v in enumerate(value):
                    if positional:  # tuple[float, str]: each place its own type
                        if i < len(args):
                            walk(_unwrap(args[i]), v, path + (i,))
                    elif args:
                        walk(_unwrap(args[0]), v, path + (i,))
                return
            if origin is dict and isinstance(value, dict):
                args = typing.get_args(t)
                if len(args) == 2:
                    for key, v in value.items():
                        walk(_unwrap(args[1]), v, path + (key,))
                return

    walk([model], data, ())
    return out
