"""Headless progress: one line per finished trial (and per fault, pause, run end) on stderr.

A trial's line names its condition (``controller=ep task=x``), as the
operator's monitor does: levels by name, a blinded variable's code in brackets.
"""

from __future__ import annotations

import sys
from typing import Any, TextIO


class ProgressPrinter:
    """A bus subscriber that prints progress lines. ``handle`` (optional) lets it stop a run that
    paused on a fault when no operator can resume it."""

    def __init__(self, stream: TextIO | None = None, total: int | None = None, handle: Any = None):
        self.stream = stream or sys.stderr
        self.total = total
        self.handle = handle
        self.finished = 0
        self.said: set[str] = set()  # messages already printed (an error is said once, not again at the end)
        self.specs: dict[int, dict] = {}  # trial index -> its TrialSpec dict, from trial-start (the latest)
        self.schedule: Any = ()  # the run-start document's schedule: a lazy sequence, looked up, never copied

    def condition(self, index: int) -> str:
        """The trial's levels as ``var=level`` words; blinded variables with their code."""
        spec = self.specs.get(index)
        if spec is None and 0 <= index < len(self.schedule):
            spec = self.schedule[index]
            spec = spec if isinstance(spec, dict) and int(spec.get("index", index)) == index else None
        spec = spec or {}
        codes = spec.get("codes") or {}
        return " ".join(f"{k}={v}" + (f" [{codes[k]}]" if k in codes else "")
                        for k, v in sorted((spec.get("levels") or {}).items()))

    def _line(self, text: str) -> None:
        try:
            self.stream.write(text + "\n")
            self.stream.flush()
        except Exception:
            pass

    def __call__(self, d: dict) -> None:
        t = d["type"]
        if t == "run-start":
            self.schedule = d.get("schedule") or ()
            self.total = len(self.schedule)
            self.specs = {}
            word = "resuming" if d.get("resumed") else "run"
            self._line(f"{word} {d['run']}: {d['protocol_name']}, {self.total} trials, backend {d['backend']}, "
                       f"seed {d['seed']}")
        elif t == "trial-start" and isinstance(d.get("spec"), dict):
            self.specs = {int(d["index"]): dict(d["spec"])}  # the trial in progress only: memory stays flat
        elif t == "trial-stop":
            if d.get("final"):
                self.finished += 1
            succ = d.get("success")
            mark = {True: "success", False: "failure", None: "-"}[succ if succ in (True, False) else None]
            width = len(str(self.total or 0))
            metrics = " ".join(f"{k}={v:.4g}" for k, v in list((d.get("metrics") or {}).items())[:4]
                               if isinstance(v, (int, float)))
            cond = self.condition(int(d["index"]))
            self._line(f"[{d['index'] + 1:>{width}}/{self.total}] {d['status']:<8} {mark:<8} "
                       + (f"{cond}  " if cond else "")
                       + f"attempt {d['attempt']} {d.get('outcome') or ''} {metrics}".rstrip())
        elif t == "event" and d["kind"] in ("fault", "estop", "error", "stop", "watchdog"):
            if d["kind"] == "error":  # the run's failure: not repeated by the end lines
                self.said.add(str(d.get("message", "")))
            self._line(f"  {d['kind']}: {d.get('message', '')}")
        elif t == "event" and d["kind"] == "pause":
            self._line(f"  paused: {d.get('message', '')}")
            if self.handle is not None and d.get("data", {}).get("reason") in ("fault", "estop"):
                self._line("  no operator in headless mode: stopping the run (continue it with softlab resume)")
                self.handle.stop(f"stopped because it paused ({d['data']['reason']}) with no operator to resume it "
                                 "(headless)")
        elif t == "run-stop":
            reason = d.get("reason")
            if reason and any(reason in m or m in reason for m in self.said if m):
                reason = None  # printed as the error line above
            self._line(f"run {d['run']} {d['status']}" + (f": {reason}" if reason else ""))
