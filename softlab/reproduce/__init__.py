"""The thesis's numbers, as plugins ship them: data files of chapters, protocols and thesis results.

``softlab reproduce thesis`` (softlab.cli.reproduce) knows no chapter. Each
plugin that implements a part of a thesis returns the paths of its data files
from the ``thesis_results`` hook; one file per chapter says which protocols
the chapter runs and, row by row, which number the thesis prints (with its
section, table or figure), where softlab's number sits in the ``softlab show
--json`` document of the run, the band within which the two count as
agreeing, and the documentation section that explains a difference.

A file (YAML; every number finite, every key known, errors with file, line
and key)::

    format: 1
    chapter: 4
    title: Cooperative grasping (Extended Patch)
    docs: docs/ch4_cooperative_grasping.md      # the chapter's page; rows link into it
    protocols:
      characterization:                         # a short name the results use
        file: ch4_characterization.yaml         # looked up in the protocols folder
        seed: 0                                 # optional (default: the protocol's seed)
        quick: {phases.0.repetitions: 1}        # dotted overrides for --quick
    results:
      - quantity: "task x, SP: completion time t (s)"
        source: Fig. 4.7
        thesis: 16.34
        protocol: characterization
        value: {path: [method, characterization, {task: x, controller: sp}, t, mean]}
        band: {rel: 0.5}                        # or {abs: 2.0}; none: shown, not judged
        docs: "#7-results-beside-the-thesis"    # an anchor of the chapter's page, or page#anchor

``value.path`` walks the show document: a string is a key (with ``*``, a
pattern: ``"Table 3.2*"`` finds a table however its title ends), an integer a list
index, a mapping selects the list items whose fields equal its values (an
empty mapping selects all; a key ending in ``~`` matches a comma-separated
field such as a cell, ``{cell~: "alignment=cs"}``, whatever its other parts).
When the path selects several numbers, ``reduce: sum | mean`` combines them;
``over`` (a second path, summed) divides the result (their sum when no reduce
is given): a success rate over several cells is
``{path: [success, {}, successes], over: [success, {}, judged]}``.
"""

from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from softlab.errors import ProtocolError, SoftlabError

FORMAT = 1
PathItem = str | int | dict[str, Any]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Band(_Strict):
    """Within the band: |softlab − thesis| ≤ abs, or ≤ rel · |thesis| (both given: either suffices)."""

    abs: float | None = Field(None, ge=0, allow_inf_nan=False, description="absolute tolerance, the result's unit")
    rel: float | None = Field(None, ge=0, allow_inf_nan=False, description="relative tolerance (0.2 = 20 %)")

    def text(self) -> str:
        parts = []
        if self.abs is not None:
            parts.append(f"± {self.abs:g}")
        if self.rel is not None:
            parts.append(f"± {self.rel * 100:g} %")
        return " or ".join(parts) or "-"

    def holds(self, thesis: float, value: float) -> bool:
        d = abs(value - thesis)
        return ((self.abs is not None and d <= self.abs)
                or (self.rel is not None and d <= self.rel * abs(thesis)))


class Value(_Strict):
    """Where softlab's number is in the run's ``softlab show --json`` document."""

    path: list[PathItem] = Field(min_length=1)
    over: list[PathItem] | None = None
    reduce: Literal["sum", "mean"] | None = None


class ProtocolEntry(_Strict):
    file: str = Field(min_length=1, description="protocol file name, in the protocols folder")
    seed: int | None = Field(None, ge=0, lt=2**63)
    quick: dict[str, Any] = Field(default_factory=dict, description="dotted overrides applied by --quick")


class Result(_Strict):
    quantity: str = Field(min_length=1)
    source: str = Field(min_length=1, description="the thesis's section, table or figure")
    thesis: float = Field(allow_inf_nan=False)
    thesis_text: str | None = Field(None, description="how the thesis writes it (e.g. 97/110), when not a plain number")
    protocol: str
    value: Value
    band: Band | None = None
    docs: str = Field("", description="anchor of the chapter's page (#...) or page#anchor explaining differences")
    note: str = ""


class ChapterFile(_Strict):
    format: Literal[1]
    chapter: int = Field(ge=1, le=99)
    title: str = Field(min_length=1)
    docs: str = ""
    protocols: dict[str, ProtocolEntry] = Field(min_length=1)
    results: list[Result] = Field(default_factory=list)


@dataclass
class Chapter:
    """A loaded data file: its content, where it came from and which plugin gave it."""

    data: ChapterFile
    path: Path
    plugin: str = ""

    @property
    def number(self) -> int:
        return self.data.chapter


def load_chapter(path: str | Path, plugin: str = "") -> Chapter:
    """Read and check one data file; every problem names the file, line and key (ProtocolError)."""
    from softlab.protocol import yamlsrc

    path = Path(path)
    text = yamlsrc.read_text(path)
    src, problems = yamlsrc.parse(text, str(path))
    if problems:
        raise ProtocolError(problems)
    try:
        data = ChapterFile.model_validate(src.data)
    except ValidationError as exc:
        raise ProtocolError([src.problem(tuple(e["loc"]), e["msg"]) for e in exc.errors()]) from None
    bad = [src.problem(("results", i, "protocol"), f"'{r.protocol}' is not one of this file's protocols",
                       "known: " + ", ".join(data.protocols))
           for i, r in enumerate(data.results) if r.protocol not in data.protocols]
    for name, entry in data.protocols.items():
        for key, v in entry.quick.items():
            if isinstance(v, float) and not math.isfinite(v):
                bad.append(src.problem(("protocols", name, "quick", key), "a quick override must be finite"))
    if bad:
        raise ProtocolError(bad)
    return Chapter(data, path, plugin)


def collect_chapters(pm: Any) -> list[Chapter]:
    """Every plugin's ``thesis_results()`` data files, loaded, by chapter number.

    Two files claiming one chapter, a hook that raises, a path that is not a
    file: a SoftlabError naming the plugin.
    """
    impls = pm.hookimpls("thesis_results") if hasattr(pm, "hookimpls") else \
        pm.hook.thesis_results.get_hookimpls()
    chapters: dict[int, Chapter] = {}
    for impl in reversed(impls):  # registration order
        try:
            paths = list(impl.function() or [])
        except Exception as exc:
            raise SoftlabError(f"plugin '{impl.plugin_name}': its thesis_results hook raised "
                               f"{type(exc).__name__}: {exc}") from None
        for p in paths:
            if not Path(p).is_file():
                raise SoftlabError(f"plugin '{impl.plugin_name}': thesis data file {p} does not exist")
            ch = load_chapter(p, impl.plugin_name)
            if ch.number in chapters:
                other = chapters[ch.number]
                raise SoftlabError(f"chapter {ch.number} is given twice: by {other.path} (plugin '{other.plugin}') "
                                   f"and {ch.path} (plugin '{ch.plugin}')", hint="keep one data file per chapter")
            chapters[ch.number] = ch
    return [chapters[k] for k in sorted(chapters)]


def parse_chapters(text: str | None, available: list[int]) -> list[int]:
    """``--chapters 1,2,5`` as numbers; every one must be a chapter some plugin gives (SoftlabError)."""
    have = ", ".join(map(str, available)) or "none"
    if text is None:
        return list(available)
    parts = [p.strip() for p in str(text).split(",")]
    for part in parts:  # every word a number before any is looked up
        if not part.isdigit() or not part.isascii() or len(part) > 3:
            raise SoftlabError(f"--chapters {text!r}: '{part}' is not a chapter number",
                               hint=f"a comma-separated list of chapter numbers, e.g. --chapters 1,2 (have: {have})")
    out: list[int] = []
    for n in map(int, parts):
        if n not in available:
            raise SoftlabError(f"--chapters {text!r}: no installed plugin gives chapter {n}",
                               hint=f"chapters available: {have}")
        if n not in out:
            out.append(n)
    return sorted(out)


class PathMissing(LookupError):
    """The show document has nothing at a value's path (the message says which step failed)."""


def _matches(item: dict, key: str, want: Any) -> bool:
    """``key: v``: the field equals v; ``key~: "a=1,b=2"``: the field's comma-separated parts include both."""
    if key.endswith("~"):
        have = set(str(item.get(key[:-1])).split(","))
        return set(str(want).split(",")) <= have
    return str(item.get(key)) == str(want)


def _walk(node: Any, path: list[PathItem]) -> list[Any]:
    """Every node the path reaches (a selector may reach several)."""
    nodes = [node]
    for i, step in enumerate(path):
        nxt: list[Any] = []
        for n in nodes:
            if isinstance(step, dict):
                if not isinstance(n, list):
                    raise PathMissing(f"step {i + 1} selects list items, but finds {type(n).__name__}")
                nxt += [x for x in n if isinstance(x, dict) and all(_matches(x, k, v) for k, v in step.items())]
            elif isinstance(step, int) and not isinstance(step, bool):
                if not isinstance(n, list) or not -len(n) <= step < len(n):
                    raise PathMissing(f"step {i + 1}: no item {step}")
                nxt.append(n[step])
            elif isinstance(n, dict) and "*" in str(step) and str(step) not in n:  # a table whose title grows
                nxt += [v for k, v in n.items() if fnmatch.fnmatchcase(str(k), str(step))]
            else:
                if not isinstance(n, dict) or str(step) not in n:
                    raise PathMissing(f"step {i + 1}: no key '{step}'")
                nxt.append(n[str(step)])
        if not nxt:
            raise PathMissing(f"step {i + 1}: no item matches {step}")
        nodes = nxt
    return nodes


def _number(x: Any, what: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise PathMissing(f"{what} is {x!r}, not a finite number")
    return float(x)


def extract(show: dict, value: Value) -> float:
    """softlab's number: the value's path in a show document (PathMissing when absent or not a number)."""
    nums = [_number(x, "the value") for x in _walk(show, value.path)]
    if len(nums) > 1 and value.reduce is None and value.over is None:
        raise PathMissing(f"the path selects {len(nums)} numbers; give reduce: sum or mean")
    out = sum(nums) / len(nums) if value.reduce == "mean" else sum(nums)
    if value.over is not None:
        den = sum(_number(x, "the divisor") for x in _walk(show, value.over))
        if den == 0:
            raise PathMissing("the divisor is 0")
        out /= den
    return out


def path_text(path: list[PathItem]) -> str:
    """A value's path as one line: method.characterization[task=x,controller=sp].t.mean."""
    out = ""
    for step in path:
        if isinstance(step, dict):
            out += "[" + ",".join(f"{k}={v}" for k, v in step.items()) + "]"
        elif isinstance(step, int):
            out += f"[{step}]"
        else:
            out += ("." if out else "") + str(step)
    return out


__all__ = ["Band", "Chapter", "ChapterFile", "PathMissing", "Result", "Value", "collect_chapters", "extract",
           "load_chapter", "parse_chapters", "path_text"]
