"""The capture page's messages, checked at the boundary: every number from the browser is finite and in range.

Pure functions and one small state object, no I/O: the server
(``server.py``) hands each text frame to :func:`parse` and each batch to a
:class:`TrialLedger`, which refuses what must not reach the run.

Messages from the page (JSON objects, one per WebSocket text frame):

- ``{"type": "hello", "screen": {...}}``: the page's geometry (:data:`SCREEN_KEYS`):
  screen size and window size in CSS px, device pixel ratio, where the task
  canvas sits (``canvas_left``/``canvas_top``, CSS px), its size on screen
  and ``scale`` (canvas CSS px per figure px: 1 on a phone as tall as the
  figures' 844 px canvas, less on a smaller one).
- ``{"type": "sync", "n": k, "page_ms": ms}``: the answer to the server's
  k-th clock probe (the page's clock, as the samples' ``t_ms``).
- ``{"type": "batch", "trial": id, "seq": n, "samples": [[t_ms, x, y,
  pressure, width, height, pointer, phase], ...]}``: touch samples, in
  figure px (origin the canvas's top-left, y down), ``t_ms`` on the page's
  clock (``performance.timeOrigin`` + the event's ``timeStamp``, ms since
  1970: the same clock after a reload), ``phase`` 0 down, 1 move, 2 up;
  ``seq`` counts the trial's batches from 1.
- ``{"type": "done", "trial": id, "seq": n}``: the participant pressed
  "done" (``seq``: the last batch sent before it).

Refused (the message changes nothing, the run goes on): text that is not
JSON or longer than :data:`MAX_MESSAGE` bytes, an unknown type, a missing
or extra key, a number that is not finite or out of range, a batch of
another trial, a batch already taken (replayed: acknowledged again, not
recorded twice), one whose ``seq`` skips ahead (out of order), samples whose
time runs backwards or a move before its pointer's touch-down. There is no
message for the operator's actions: the page cannot pause, stop or advance
the run.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

#: the largest frame the server reads (bytes); the page sends at most MAX_SAMPLES per batch, well below
MAX_MESSAGE = 64 * 1024
#: samples in one batch at most
MAX_SAMPLES = 512
#: the page's clock: performance.timeOrigin + performance.now(), ms since 1970 (1e14: the year 5138)
MAX_PAGE_MS = 1e14
#: the geometry keys of "hello" and their allowed ranges (CSS px unless said)
SCREEN_KEYS: dict[str, tuple[float, float]] = {
    "screen_w": (1.0, 20000.0), "screen_h": (1.0, 20000.0),
    "inner_w": (1.0, 20000.0), "inner_h": (1.0, 20000.0),
    "dpr": (0.1, 20.0),  # device px per CSS px
    "canvas_left": (-20000.0, 20000.0), "canvas_top": (-20000.0, 20000.0),
    "canvas_w": (1.0, 20000.0), "canvas_h": (1.0, 20000.0),
    "scale": (0.05, 20.0),  # canvas CSS px per figure px
}
POINTER_TYPES = ("touch", "pen", "mouse", "")
SAMPLE_FIELDS = ("t_ms", "x", "y", "pressure", "width", "height", "pointer", "phase")
DOWN, MOVE, UP = 0, 1, 2


class Refused(ValueError):
    """A message the server does not act on; the text says why (sent back to the page, counted)."""


def _number(v: Any, what: str, lo: float, hi: float) -> float:
    # bool is an int in Python: a page sending true for a coordinate is wrong, not 1
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise Refused(f"{what} is not a number")
    try:
        f = float(v)
    except OverflowError:  # a JSON integer of hundreds of digits is a Python int no float holds
        raise Refused(f"{what} is not finite") from None
    if not math.isfinite(f):
        raise Refused(f"{what} is not finite")
    if not lo <= f <= hi:
        raise Refused(f"{what} = {f:g} is outside [{lo:g}, {hi:g}]")
    return f


def _int(v: Any, what: str, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise Refused(f"{what} is not an integer")
    if not lo <= v <= hi:
        raise Refused(f"{what} = {v} is outside [{lo}, {hi}]")
    return int(v)


def _keys(obj: dict, want: set[str], what: str, optional: set[str] = frozenset()) -> None:
    missing = want - obj.keys()
    extra = obj.keys() - want - optional
    if missing:
        raise Refused(f"{what}: missing {', '.join(sorted(missing))}")
    if extra:
        raise Refused(f"{what}: unknown key {', '.join(sorted(map(str, extra)))[:80]}")


def _reject_constant(name: str) -> float:
    raise Refused(f"{name} is not a number")  # json.loads would otherwise turn NaN/Infinity into floats


def parse(text: str | bytes) -> dict:
    """One frame from the page → a checked message dict (raises Refused)."""
    if isinstance(text, bytes):
        raise Refused("binary frames are not accepted")
    if len(text) > MAX_MESSAGE:
        raise Refused(f"message of {len(text)} characters is longer than {MAX_MESSAGE}")
    try:
        obj = json.loads(text, parse_constant=_reject_constant)
    except Refused:
        raise
    except (ValueError, RecursionError):
        raise Refused("not JSON") from None
    if not isinstance(obj, dict) or not isinstance(obj.get("type"), str):
        raise Refused("not an object with a 'type'")
    kind = obj["type"]
    if kind == "hello":
        _keys(obj, {"type", "screen"}, "hello", {"pointer_type"})
        if "pointer_type" in obj and obj["pointer_type"] not in POINTER_TYPES:
            raise Refused(f"hello: pointer_type is not one of {', '.join(map(repr, POINTER_TYPES))}")
        scr = obj["screen"]
        if not isinstance(scr, dict):
            raise Refused("hello: screen is not an object")
        _keys(scr, set(SCREEN_KEYS), "hello.screen")
        screen = {k: _number(scr[k], f"screen.{k}", *SCREEN_KEYS[k]) for k in SCREEN_KEYS}
        return {"type": "hello", "screen": screen}
    if kind == "sync":
        _keys(obj, {"type", "n", "page_ms"}, "sync")
        return {"type": "sync", "n": _int(obj["n"], "sync.n", 0, 1_000_000),
                "page_ms": _number(obj["page_ms"], "sync.page_ms", 0.0, MAX_PAGE_MS)}
    if kind == "done":
        _keys(obj, {"type", "trial", "seq"}, "done")
        return {"type": "done", "trial": _trial_id(obj["trial"]), "seq": _int(obj["seq"], "done.seq", 0, 10**9)}
    if kind == "batch":
        _keys(obj, {"type", "trial", "seq", "samples"}, "batch")
        rows = obj["samples"]
        if not isinstance(rows, list) or not rows:
            raise Refused("batch: samples is not a non-empty list")
        if len(rows) > MAX_SAMPLES:
            raise Refused(f"batch: {len(rows)} samples, at most {MAX_SAMPLES}")
        return {"type": "batch", "trial": _trial_id(obj["trial"]), "seq": _int(obj["seq"], "batch.seq", 1, 10**9),
                "samples": [_sample(r, i) for i, r in enumerate(rows)]}
    raise Refused(f"unknown message type '{kind[:40]}'")


def _trial_id(v: Any) -> str:
    if not isinstance(v, str) or not 1 <= len(v) <= 64:
        raise Refused("trial is not a trial id")
    return v


#: figure px a touch may lie beyond the page's window (a contact's centre at the very edge, rounding)
WINDOW_MARGIN_PX = 20.0


def coordinate_range(width_px: float, height_px: float,
                     screen: dict | None = None) -> tuple[tuple[float, float], tuple[float, float]]:
    """Coordinates (figure px) beyond which a touch is no touch on this page: one canvas' size around it, or
    the page's whole window (``screen``, a checked "hello") when that is larger.

    The canvas captures its pointer, so a finger that slides off it keeps streaming as far as the window's
    edge: on a landscape tablet that is more than one canvas' width beside the centred canvas.
    """
    (xlo, xhi), (ylo, yhi) = (-width_px, 2.0 * width_px), (-height_px, 2.0 * height_px)
    if screen:
        s, m = screen["scale"], WINDOW_MARGIN_PX
        xlo = min(xlo, -screen["canvas_left"] / s - m)
        xhi = max(xhi, (screen["inner_w"] - screen["canvas_left"]) / s + m)
        ylo = min(ylo, -screen["canvas_top"] / s - m)
        yhi = max(yhi, (screen["inner_h"] - screen["canvas_top"]) / s + m)
    return (xlo, xhi), (ylo, yhi)


def _sample(row: Any, i: int) -> tuple:
    if not isinstance(row, list) or len(row) != len(SAMPLE_FIELDS):
        raise Refused(f"sample {i}: not a list of {len(SAMPLE_FIELDS)} numbers ({', '.join(SAMPLE_FIELDS)})")
    t, x, y, p, w, h, ptr, ph = row
    return (_number(t, f"sample {i} t_ms", 0.0, MAX_PAGE_MS),
            _number(x, f"sample {i} x", -1e6, 1e6), _number(y, f"sample {i} y", -1e6, 1e6),
            _number(p, f"sample {i} pressure", 0.0, 1.0),
            _number(w, f"sample {i} width", 0.0, 5000.0), _number(h, f"sample {i} height", 0.0, 5000.0),
            _int(ptr, f"sample {i} pointer", 0, 2**31 - 1), _int(ph, f"sample {i} phase", DOWN, UP))


@dataclass
class TrialLedger:
    """One trial's accepted batches: sequence numbers, times, strokes; refuses what breaks them.

    ``accept`` returns the samples to record ({t_ms, x, y, stroke, pointer,
    pressure, width, height}), an empty list for a replayed batch (already
    recorded: acknowledged again), or raises Refused.
    """

    trial: str
    width_px: float
    height_px: float
    seq: int = 0  # last batch taken
    last_t: float = -math.inf
    stroke: int = -1
    down: dict = field(default_factory=dict)  # pointers touching now -> the stroke each began
    done: bool = False
    screen: dict | None = None  # the page's last "hello" (its window bounds the coordinates)

    def accept(self, msg: dict) -> list[dict]:
        if msg["trial"] != self.trial:
            raise Refused("batch of another trial")
        if msg["seq"] <= self.seq:
            return []  # replayed (a resend after a lost acknowledgement): taken once
        if msg["seq"] != self.seq + 1:
            raise Refused(f"batch {msg['seq']} out of order (expected {self.seq + 1})")
        if self.done:
            raise Refused("batch after done")
        (xlo, xhi), (ylo, yhi) = coordinate_range(self.width_px, self.height_px, self.screen)
        last_t, stroke, down = self.last_t, self.stroke, dict(self.down)
        out = []
        for i, (t, x, y, p, w, h, ptr, ph) in enumerate(msg["samples"]):
            if t < last_t:
                raise Refused(f"sample {i}: time runs backwards ({t:.3f} ms after {last_t:.3f} ms)")
            if not (xlo <= x <= xhi and ylo <= y <= yhi):
                raise Refused(f"sample {i}: ({x:g}, {y:g}) px is off the canvas")
            if ph == DOWN:
                stroke += 1
                down[ptr] = stroke
            elif ptr not in down:
                raise Refused(f"sample {i}: pointer {ptr} moves before touching down")
            # a sample belongs to its own pointer's stroke: a second finger down meanwhile starts its own
            own = down.pop(ptr) if ph == UP else down[ptr]
            last_t = t
            out.append({"t_ms": t, "x": x, "y": y, "stroke": own, "pointer": ptr, "pressure": p,
                        "width": w, "height": h})
        # all or nothing: a refused batch leaves the ledger as it was
        self.seq, self.last_t, self.stroke, self.down = msg["seq"], last_t, stroke, down
        return out

    def finish(self, msg: dict) -> bool:
        """A "done" message: True the first time it names this trial after all its batches."""
        if msg["trial"] != self.trial:
            raise Refused("done of another trial")
        if msg["seq"] != self.seq:
            raise Refused(f"done after batch {msg['seq']}, but batch {self.seq} is the last taken")
        if self.stroke < 0:
            raise Refused("done before any touch")
        first = not self.done
        self.done = True
        return first
