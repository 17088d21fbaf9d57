"""Safe YAML reading that keeps the line and column of every key and value.

Protocol and rig files are composed to YAML nodes (never constructed into
objects by tags) and converted to plain dicts, lists and scalars here, so that
every key path of the result maps back to a place in the file. Limits keep
hostile input harmless: a size cap, a nesting-depth cap (checked while the
nodes are composed, before Python's recursion limit), and a cap on the number
of nodes after alias expansion (a "billion laughs" file stops at the cap, it
is never expanded).

Scalars follow the YAML 1.2 core schema rather than PyYAML's YAML 1.1
default: only ``true``/``false`` are booleans (so a level ``no`` or ``on``
stays a string), ``010`` is the integer 10, ``1:30`` is a string and dates are
strings. Keys are always the literal text written in the file. Allowed
explicit tags are the core ones (``!!str``, ``!!int``, ``!!float``, ``!!bool``,
``!!null``, ``!!map``, ``!!seq``); any other tag is an error.

Two loaders compose the same nodes: libyaml's C parser under PyYAML's Python
composer (the fast path, used when PyYAML was built with libyaml, as its
wheels are), and PyYAML's pure-Python parser, the reference, which also
parses again every text the fast one refuses so that each syntax error is
worded and placed as it always was (libyaml places a bad character in bytes,
not characters). tests/protocol/test_yaml_fast_path.py reads every YAML file
of the project and a set of hostile texts through both and compares data,
marks and problems.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from softlab.errors import Location, Problem, ProtocolError

MAX_BYTES = 8 * 1024 * 1024  # protocol files are a few kB; this only stops accidents
MAX_DEPTH = 64
MAX_NODES = 200_000

Path_ = tuple  # a key path: tuple of str (mapping keys) and int (sequence indices)

_T = "tag:yaml.org,2002:"
_BOOL = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")
_NULL = re.compile(r"^(?:~|null|Null|NULL|)$")
_INT = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
_FLOAT = re.compile(
    r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
)
_MERGE = re.compile(r"^<<$")


class _TooDeep(Exception):
    def __init__(self, mark):
        self.mark = mark


class _Resolver(yaml.resolver.BaseResolver):
    """The YAML 1.2 core schema's implicit scalars (both loaders resolve with it)."""

    yaml_implicit_resolvers: dict = {}


_Resolver.add_implicit_resolver(_T + "bool", _BOOL, list("tTfF"))
_Resolver.add_implicit_resolver(_T + "int", _INT, list("-+0123456789"))
_Resolver.add_implicit_resolver(_T + "float", _FLOAT, list("-+0123456789."))
_Resolver.add_implicit_resolver(_T + "null", _NULL, ["~", "n", "N", ""])
_Resolver.add_implicit_resolver(_T + "merge", _MERGE, ["<"])


class _DepthCap:
    """Composer hook: refuse nesting deeper than MAX_DEPTH while composing, before Python's recursion limit."""

    _depth = 0

    def compose_node(self, parent, index):  # noqa: D102 - PyYAML hook
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _TooDeep(self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _Loader(_DepthCap, yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser, yaml.composer.Composer,
              _Resolver):
    """PyYAML's pure-Python reader, scanner and parser; the reference, and the one that words every error."""

    def __init__(self, stream):
        yaml.reader.Reader.__init__(self, stream)
        yaml.scanner.Scanner.__init__(self)
        yaml.parser.Parser.__init__(self)
        yaml.composer.Composer.__init__(self)
        _Resolver.__init__(self)


try:
    from yaml.cyaml import CParser as _CParser  # PyYAML's binding of libyaml; absent from a build without it
except ImportError:
    _CParser = None
_CLoader = None
if _CParser is not None:
    class _CLoader(_DepthCap, yaml.composer.Composer, _CParser, _Resolver):  # type: ignore[no-redef]
        """libyaml's scanner and parser (C) with PyYAML's composer (Python) on top.

        The events come from C, about ten times faster than the pure-Python
        parser; composing stays in Python, so the depth cap and the marks
        are the same code as the reference loader's. Only a sound document
        is taken from it: on any YAML error the text is parsed again by
        ``_Loader``, so every syntax error is worded (and placed) as before.
        """

        def __init__(self, stream):
            _CParser.__init__(self, stream)
            yaml.composer.Composer.__init__(self)
            _Resolver.__init__(self)


def _compose(text: str):
    """The document's root node (None when empty); the fast loader first, the reference one for any error."""
    if _CLoader is not None:
        loader = _CLoader(text)
        try:
            return loader.get_single_node()
        except yaml.YAMLError:
            pass  # worded by the reference parser below (libyaml counts a reader error's place in bytes)
        finally:
            loader.dispose()
    loader = _Loader(text)
    try:
        return loader.get_single_node()
    finally:
        loader.dispose()


@dataclass
class Source:
    """A parsed document: plain data plus where each key path sits in the file (1-based)."""

    file: str | None
    data: Any = None
    values: dict[Path_, tuple[int, int]] = field(default_factory=dict)
    keys: dict[Path_, tuple[int, int]] = field(default_factory=dict)
    # values the reader refused (reported there), so the schema does not report them again
    rejected: set[Path_] = field(default_factory=set)

    def locate(self, path: Path_, *, key: bool = False) -> Location:
        """Location of `path`: the key's place (key=True) or the value's; falls back to the nearest parent."""
        path = tuple(path)
        if key and path in self.keys:
            line, col = self.keys[path]
            return Location(self.file, line, col, path)
        p = path
        while p not in self.values and p:
            p = p[:-1]
        if p in self.values:
            line, col = self.values[p]
            return Location(self.file, line, col, path)
        return Location(self.file, None, None, path)

    def problem(self, path: Path_, message: str, hint: str | None = None, *, key: bool = False) -> Problem:
        return Problem(message, self.locate(path, key=key), hint)


def _mark(m) -> tuple[int, int]:
    return (m.line + 1, m.column + 1)


def _line_col(text: str, pos: int) -> tuple[int, int]:
    pos = max(0, min(pos, len(text)))
    line = text.count("\n", 0, pos) + 1
    col = pos - (text.rfind("\n", 0, pos) + 1) + 1
    return line, col


def decode(raw: bytes, file: str | None) -> str:
    """UTF-8 text of a file's bytes (a BOM is dropped); ProtocolError naming the bad byte otherwise."""
    if len(raw) > MAX_BYTES:
        raise ProtocolError([Problem(
            f"file is {len(raw)} bytes; protocol files are limited to {MAX_BYTES} bytes",
            Location(file), "is this really a protocol file?")])
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = _line_col(raw[: exc.start].decode("utf-8", "replace"), exc.start)
        raise ProtocolError([Problem(
            f"not UTF-8 text: byte 0x{raw[exc.start]:02x} cannot be decoded",
            Location(file, line, col), "save the file as UTF-8")]) from None
    return text[1:] if text.startswith("\ufeff") else text


def read_text(path: Path, file: str | None = None) -> str:
    """A file's text with every failure (missing, a directory, unreadable, not UTF-8) as ProtocolError."""
    file = file or str(path)
    try:
        if path.is_dir():
            raise ProtocolError([Problem("is a directory, not a protocol file", Location(file),
                                         "give the path of a .yaml file")])
        if not path.exists():
            raise ProtocolError([Problem("no such file", Location(file), "check the path")])
        if not path.is_file():
            # a FIFO or a device would block the read (or never end): only regular files are read
            raise ProtocolError([Problem("is not a regular file (a pipe, a device or a socket)", Location(file),
                                         "give the path of a .yaml file")])
        with open(path, "rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except ProtocolError:
        raise
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        what = getattr(exc, "strerror", None) or str(exc)
        raise ProtocolError([Problem(f"cannot read the file: {what}", Location(file))]) from None
    return decode(raw, file)


class _Convert:
    """Node tree -> plain data, recording marks; collects problems instead of raising."""

    def __init__(self, src: Source):
        self.src = src
        self.problems: list[Problem] = []
        self.count = 0
        self.depth = 0
        self.open_maps: set[int] = set()  # mappings being converted: a merge of one of them is a cycle

    def fail(self, mark, message: str, hint: str | None, path: Path_) -> None:
        line, col = _mark(mark)
        self.src.rejected.add(tuple(path))
        self.problems.append(Problem(message, Location(self.src.file, line, col, tuple(path)), hint))

    def node(self, node, path: Path_) -> Any:
        self.count += 1
        if self.count > MAX_NODES:
            raise _Budget(node.start_mark)
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise _TooDeep(node.start_mark)
        try:
            self.src.values.setdefault(path, _mark(node.start_mark))
            if isinstance(node, yaml.MappingNode):
                return self.mapping(node, path)
            if isinstance(node, yaml.SequenceNode):
                if node.tag != _T + "seq":
                    self.fail(node.start_mark, f"tag {node.tag!r} is not allowed", "remove the tag", path)
                return [self.node(child, path + (i,)) for i, child in enumerate(node.value)]
            return self.scalar(node, path)
        finally:
            self.depth -= 1

    def scalar(self, node, path: Path_) -> Any:
        tag, v = node.tag, node.value
        try:
            if tag == _T + "str":
                return v
            if tag == _T + "null":
                return None
            if tag == _T + "bool":
                if not _BOOL.match(v):
                    raise ValueError
                return v.lower() == "true"
            if tag == _T + "int":
                s = v.replace("_", "")
                if s.startswith("0o"):
                    return int(s[2:], 8)
                if s.startswith("0x"):
                    return int(s[2:], 16)
                return int(s, 10)
            if tag == _T + "float":
                s = v.lower().replace("_", "")
                x = float(s.replace(".inf", "inf").replace(".nan", "nan"))
                if not math.isfinite(x):
                    # the boundary rule: no number from a file is NaN or infinite (a NaN limit
                    # compares false with everything and would switch its check off)
                    what = "NaN" if x != x else "infinite" if "inf" in s else f"out of range ({v[:40]} overflows to infinity)"
                    self.fail(node.start_mark, f"{v[:40]!r} is {what}: every number in a softlab file must be finite",
                              "to set no limit, leave the key out; otherwise write a finite number", path)
                    return None
                return x
        except ValueError:
            self.fail(node.start_mark, f"{v[:40]!r} is not a valid {tag.rsplit(':', 1)[-1]}", None, path)
            return None
        self.fail(node.start_mark, f"tag {tag!r} is not allowed", "protocol files use plain YAML values", path)
        return None

    def mapping(self, node, path: Path_) -> dict:
        self.open_maps.add(id(node))
        try:
            return self._mapping(node, path)
        finally:
            self.open_maps.discard(id(node))

    def _mapping(self, node, path: Path_) -> dict:
        if node.tag != _T + "map":
            self.fail(node.start_mark, f"tag {node.tag!r} is not allowed", "remove the tag", path)
        out: dict[str, Any] = {}
        merged: list = []
        for knode, vnode in node.value:
            if not isinstance(knode, yaml.ScalarNode):
                self.fail(knode.start_mark, "keys must be plain words, not lists or mappings", None, path)
                continue
            if knode.tag == _T + "merge":
                merged.append(vnode)
                continue
            key = knode.value
            if key in out:
                self.fail(knode.start_mark, f"duplicate key '{key}'",
                          "each key may appear once in a mapping; remove one", path + (key,))
                continue
            self.src.keys[path + (key,)] = _mark(knode.start_mark)
            out[key] = self.node(vnode, path + (key,))
        # YAML merge keys ("<<: *defaults"): explicit keys win over merged ones
        for vnode in merged:
            sources = vnode.value if isinstance(vnode, yaml.SequenceNode) else [vnode]
            for s in sources:
                if not isinstance(s, yaml.MappingNode):
                    self.fail(s.start_mark, "'<<' merges mappings only", None, path)
                    continue
                if id(s) in self.open_maps:  # `m: &m {<<: *m}` would recurse for ever
                    self.fail(s.start_mark, "'<<' merges a mapping into itself (the anchor is the mapping "
                              "being defined)", "merge an anchor defined before this mapping", path)
                    continue
                sub = self.node(s, path)
                for k, v in sub.items():
                    out.setdefault(k, v)
        return out


class _Budget(Exception):
    def __init__(self, mark):
        self.mark = mark


def parse(text: str, file: str | None = None) -> tuple[Source, list[Problem]]:
    """Parse one YAML document. Returns the Source and the problems (empty when the YAML is sound)."""
    src = Source(file)
    if len(text) > MAX_BYTES:
        return src, [Problem(f"text is {len(text)} characters; the limit is {MAX_BYTES}", Location(file))]
    try:
        root = _compose(text)
    except _TooDeep as exc:
        line, col = _mark(exc.mark)
        return src, [Problem(f"nesting deeper than {MAX_DEPTH} levels", Location(file, line, col),
                             "protocol files are shallow; is this the right file?")]
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = _mark(mark) if mark is not None else (None, None)
        what = " ".join(x for x in (exc.context, exc.problem) if x) or "invalid YAML"
        return src, [Problem(f"YAML syntax error: {what}", Location(file, line, col),
                             "check indentation, colons and quotes around this place")]
    except yaml.YAMLError as exc:  # ReaderError: control characters, binary data
        pos = getattr(exc, "position", 0) or 0
        line, col = _line_col(text, pos)
        char = getattr(exc, "character", None)
        if isinstance(char, int):
            char = chr(char)
        what = f"character {char!r} is not allowed in YAML" if char is not None else str(exc)
        return src, [Problem(what, Location(file, line, col), "is this a text file?")]
    except (RecursionError, MemoryError):
        return src, [Problem("the document is too large or too deeply nested", Location(file))]
    if root is None:
        return src, [Problem("the file is empty", Location(file, 1, 1),
                             "a protocol starts with 'format: 1'; see `softlab schema`")]
    conv = _Convert(src)
    try:
        src.data = conv.node(root, ())
    except _Budget as exc:
        line, col = _mark(exc.mark)
        return src, [Problem(f"more than {MAX_NODES} values after expanding aliases",
                             Location(file, line, col), "an alias bomb? use fewer nested aliases")]
    except _TooDeep as exc:
        line, col = _mark(exc.mark)
        return src, [Problem(f"nesting deeper than {MAX_DEPTH} levels (through aliases)",
                             Location(file, line, col), "an alias refers to itself?")]
    return src, conv.problems
