"""Errors that reach users: each names where (file:line:col and key path), what, and a hint.

Every error raised for bad input is a SoftlabError; the CLI turns it into a
message and exit code 2, never a traceback.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from typing import Iterable


@dataclass(frozen=True)
class Location:
    """Where a problem is: file, 1-based line and column, and the key path inside the document."""

    file: str | None = None
    line: int | None = None
    column: int | None = None
    path: tuple[str | int, ...] = ()

    @property
    def key_path(self) -> str:
        out = ""
        for part in self.path:
            if isinstance(part, int):
                out += f"[{part}]"
            else:
                out += ("." if out else "") + str(part)
        return out

    def __str__(self) -> str:
        head = self.file or "<input>"
        if self.line is not None:
            head += f":{self.line}"
            if self.column is not None:
                head += f":{self.column}"
        if self.path:
            head += f" ({self.key_path})"
        return head


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an input: location, message (what was expected), optional hint."""

    message: str
    where: Location = field(default_factory=Location)
    hint: str | None = None

    def __str__(self) -> str:
        w = self.where
        located = w.file is not None or w.line is not None or w.path
        text = f"{w}: {self.message}" if located else self.message
        if self.hint:
            text += f" (hint: {self.hint})"
        return text

    def to_dict(self) -> dict:
        return {
            "file": self.where.file,
            "line": self.where.line,
            "column": self.where.column,
            "key": self.where.key_path,
            "message": self.message,
            "hint": self.hint,
        }


class SoftlabError(Exception):
    """Base of every error meant for a user. `exit_code` is what the CLI returns (2: bad input)."""

    exit_code = 2

    def __init__(self, message: str, where: Location | None = None, hint: str | None = None):
        self.message = message
        self.where = where or Location()
        self.hint = hint
        super().__init__(str(self))

    @property
    def problems(self) -> list[Problem]:
        return [Problem(self.message, self.where, self.hint)]

    def __str__(self) -> str:
        return "\n".join(str(p) for p in self.problems)


class ProblemsError(SoftlabError):
    """Several problems found at once (validation collects them all before failing)."""

    def __init__(self, problems: Iterable[Problem]):
        self._problems = list(problems)
        first = self._problems[0] if self._problems else Problem("invalid input")
        super().__init__(first.message, first.where, first.hint)

    @property
    def problems(self) -> list[Problem]:
        return self._problems


class ProtocolError(ProblemsError):
    """A protocol or rig file is malformed or refers to something that does not exist."""


class PluginError(SoftlabError):
    """A plugin is unknown, duplicated or broken."""


class DeviceFault(Exception):
    """A device misbehaved at run time (stale data, lost connection, limit hit).

    Not a user-input error: the engine catches it, puts the rig in its safe
    state and applies the protocol's fault policy.
    """

    def __init__(self, message: str, device: str | None = None, kind: str = "fault"):
        self.device = device
        self.kind = kind
        super().__init__(message)


class RunFailed(SoftlabError):
    """A run ended without finishing its schedule (stopped, aborted or failed): exit code 1."""

    exit_code = 1


def nearest(name: str, candidates: Iterable[str]) -> str | None:
    """The closest candidate to `name`, for "did you mean ...?" hints, or None."""
    matches = difflib.get_close_matches(str(name), [str(c) for c in candidates], n=1, cutoff=0.5)
    return matches[0] if matches else None


def did_you_mean(name: str, candidates: Iterable[str]) -> str | None:
    """A hint string naming the nearest candidate and what is available."""
    cands = sorted({str(c) for c in candidates})
    near = nearest(name, cands)
    listing = ", ".join(cands) if cands else "(none)"
    if near:
        return f"did you mean '{near}'? available: {listing}"
    return f"available: {listing}"
