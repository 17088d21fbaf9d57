"""What the monitor knows about a run, built from documents alone (no textual here).

The live app and ``softlab monitor`` feed the same :class:`RunModel`: the live
app with the documents of the bus, the monitor with documents rebuilt from the
store. Widgets render from the model, so what a screen shows is a pure
function of the documents it has seen, which is what the tests check.

Times shown with events are the run clock's (the documents' ``t``, seconds);
on a simulated rig that is virtual time, which may run much faster (or slower)
than the wall clock. The ETA is what the operator waits for, so it comes from
the measured pace of the run in *wall* time: the pace is finished trials per
wall minute since the first trial started, and the ETA is the trials left at
that pace. A document's wall
time is its ``wall`` field (epoch seconds; the store source sets it from the
store's timestamps) or, for live documents, the moment the model applies it.
The wall clock is injectable (``RunModel(wall=...)``) so tests need no sleeps.

Blinding: :meth:`RunModel.scrub` removes the level names of blinded variables
from free text shown to participants, and the participant-facing cell labels
use the participant-facing codes only.
"""

from __future__ import annotations

import math
import re
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping, Sequence

from softlab.states import FINAL_STATES, FINAL_TRIAL  # the one definition of how runs and trials end

REDACTED = "▒▒▒"


@dataclass
class EventLine:
    """One line of the event log."""

    t: float
    index: int | None
    kind: str
    message: str

    def text(self) -> str:
        where = f"#{self.index}" if self.index is not None else "run"
        return f"{self.t:9.2f}s {where:>5} {self.kind:<14} {self.message}"


@dataclass
class Request:
    """Something the operator (or participant) must answer: a prompt, a questionnaire, a verdict."""

    kind: str  # "prompt", "questionnaire", "verdict-needed"
    id: str  # prompt/questionnaire id, or "verdict:<index>"
    data: dict = field(default_factory=dict)

    @property
    def index(self) -> int | None:
        idx = self.data.get("index")
        return int(idx) if idx is not None else None


@dataclass
class TrialRecord:
    """The latest attempt of one scheduled trial."""

    index: int
    phase: str
    cell: tuple  # sorted (variable, level) pairs
    codes: tuple  # sorted (variable, code) pairs
    status: str = "running"
    success: bool | None = None
    outcome: str = ""
    attempt: int = 0


@dataclass
class CellRow:
    """One row of the success table."""

    phase: str
    label: str
    successes: int
    judged: int
    trials: int
    planned: int
    current: bool = False  # the trial in progress belongs to this cell

    @property
    def rate(self) -> float | None:
        return self.successes / self.judged if self.judged else None


def _levels_key(levels: Mapping[str, Any]) -> tuple:
    return tuple(sorted((str(k), str(v)) for k, v in (levels or {}).items()))


def _fmt_duration(seconds: float | None) -> str:
    if seconds is None:
        return "--"
    s = int(round(max(0.0, seconds)))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    if h:
        return f"{h}h{m:02d}m"
    if m:
        return f"{m}m{s:02d}s"
    return f"{s}s"


class RunModel:
    """The state of one run as seen through its documents."""

    def __init__(self, run_id: str = "", log_size: int = 500, wall: Callable[[], float] | None = None):
        self.run_id = run_id
        self.wall = wall or time.time  # epoch seconds: comparable with the store's timestamps
        self.wall_first: float | None = None  # wall time the first trial started
        self.wall_last: float | None = None  # wall time of the latest document
        self._doc_wall = 0.0  # wall time of the document being applied
        self.protocol_name = ""
        self.backend = ""
        self.status = "idle"
        self.reason = ""
        self.schedule: Sequence[dict] = []  # a lazy view for a run: index it, never copy it
        self._cell_plan: list[dict] = []  # per (phase, cell): levels, codes, trials, optional
        self.phases: dict[str, dict] = {}  # phase name -> {"instructions": ..., "gate": ...}
        self.blinded: set[str] = set()
        self.blinded_levels: set[str] = set()
        self.streams_declared: list[str] = []
        self.stream_descriptions: dict[str, str] = {}  # stream -> the protocol's description (with units)
        self.stream_units: dict[str, dict[str, str]] = {}  # stream -> column -> unit, as the protocol declares
        self.index: int | None = None
        self.attempt = 0
        self.phase = ""
        self.participant = ""
        self.codes: dict[str, str] = {}
        self.levels: dict[str, Any] = {}
        self.method_state = ""
        self.t_now = 0.0
        self.t_first: float | None = None
        self.trials: dict[int, TrialRecord] = {}
        self.events: deque[EventLine] = deque(maxlen=log_size)
        self.events_total = 0  # lines ever logged (the deque forgets the oldest)
        self.requests: deque[Request] = deque()
        self._answered: set[str] = set()
        self._gates_done: set[tuple[str, str]] = set()  # (participant, phase) readied or opened
        self.version = 0  # bumped on every change; widgets redraw when it moves
        self._scrub_re: re.Pattern | None = None

    # -- set-up ---------------------------------------------------------------
    def set_protocol(self, protocol: Any) -> None:
        """Take names, phases, blinding and streams from a Protocol model or its plain dict."""
        if protocol is None:
            return
        if hasattr(protocol, "model_dump"):
            protocol = protocol.model_dump()
        if not isinstance(protocol, Mapping):
            return
        self.protocol_name = str(protocol.get("name") or self.protocol_name)
        for ph in protocol.get("phases") or []:
            if isinstance(ph, Mapping) and ph.get("name"):
                self.phases[str(ph["name"])] = {
                    "instructions": str(ph.get("instructions") or ""),
                    "gate": ph.get("gate"),
                }
        blinding = protocol.get("blinding") or {}
        variables = protocol.get("variables") or {}
        self.blinded = {str(v) for v in (blinding.get("variables") or [])}
        self.blinded_levels = set()
        for name in self.blinded:
            var = variables.get(name) or {}
            self.blinded_levels.update(str(x) for x in (var.get("levels") or []))
        codes = blinding.get("codes")
        if isinstance(codes, Mapping):
            self.blinded_levels.update(str(k) for k in codes)
        streams = protocol.get("streams") or {}
        self.streams_declared = [str(s) for s in streams]
        self.stream_descriptions = {str(k): str((v or {}).get("description") or "") if isinstance(v, Mapping) else ""
                                    for k, v in streams.items()}
        self.stream_units = {str(k): {str(c): str(u) for c, u in ((v or {}).get("units") or {}).items()}
                             for k, v in streams.items()
                             if isinstance(v, Mapping) and isinstance(v.get("units"), Mapping)}
        self._scrub_re = None
        self.version += 1

    def set_protocol_text(self, text: str | None) -> None:
        """Parse a stored protocol's YAML for its phases and blinding (best effort)."""
        if not text:
            return
        try:
            import yaml

            data = yaml.safe_load(text)
        except Exception:  # a monitor must still show the run when the text does not parse
            return
        self.set_protocol(data)

    def set_schedule(self, schedule: Iterable[Any]) -> None:
        """Keep the schedule as given (a run's is a lazy Sequence of dicts: indexed, never copied) and
        what the monitor needs of all of it, once: planned trials per cell (``cell_summary``)."""
        from softlab.protocol.trials import TrialSequence, summarise

        if isinstance(schedule, TrialSequence):
            schedule = schedule.dicts()
        if hasattr(schedule, "cell_summary"):
            self._cell_plan = schedule.cell_summary()
        else:  # a plain list (of dicts or TrialSpecs)
            schedule = [s.to_dict() if hasattr(s, "to_dict") else dict(s) for s in schedule or []]
            self._cell_plan = summarise(schedule)
        self.schedule = schedule
        for spec in self._cell_plan:
            # codes are only ever given for blinded variables
            for var in (spec.get("codes") or {}):
                if var not in self.blinded:
                    self.blinded.add(str(var))
                    self._scrub_re = None
            for var in self.blinded:
                if var in (spec.get("levels") or {}):
                    self.blinded_levels.add(str(spec["levels"][var]))
                    self._scrub_re = None
        self.version += 1

    # -- documents ------------------------------------------------------------
    def apply(self, doc: Mapping[str, Any]) -> None:
        kind = doc.get("type")
        t = doc.get("t")
        if t is not None:
            self.t_now = max(self.t_now, float(t))
        w = doc.get("wall")
        w = float(w) if isinstance(w, (int, float)) and math.isfinite(w) else self.wall()
        self._doc_wall = w
        self.wall_last = w if self.wall_last is None else max(self.wall_last, w)
        handler = getattr(self, "_on_" + str(kind).replace("-", "_"), None)
        if handler is not None:
            handler(doc)
            self.version += 1

    def apply_all(self, docs: Iterable[Mapping[str, Any]]) -> None:
        for d in docs:
            self.apply(d)

    def _on_run_start(self, doc: Mapping[str, Any]) -> None:
        self.run_id = str(doc.get("run") or self.run_id)
        self.set_protocol_text(doc.get("protocol_text"))
        self.protocol_name = str(doc.get("protocol_name") or self.protocol_name)
        self.backend = str(doc.get("backend") or "")
        if doc.get("schedule") is not None:
            self.set_schedule(doc["schedule"])
        if self.status in ("idle", ""):
            self.status = "running"

    def _on_trial_start(self, doc: Mapping[str, Any]) -> None:
        spec = dict(doc.get("spec") or {})
        index = int(doc.get("index", spec.get("index", 0)))
        if not spec and 0 <= index < len(self.schedule):
            spec = self.schedule[index]
        self.index = index
        self.attempt = int(doc.get("attempt") or 0)
        self.phase = str(spec.get("phase", ""))
        self.participant = str(spec.get("participant", ""))
        self.levels = dict(spec.get("levels") or {})
        self.codes = {str(k): str(v) for k, v in (spec.get("codes") or {}).items()}
        self.method_state = ""
        if self.t_first is None:
            self.t_first = float(doc.get("t", 0.0))
        if self.wall_first is None:
            self.wall_first = self._doc_wall
        self.trials[index] = TrialRecord(
            index, self.phase, _levels_key(self.levels), _levels_key(self.codes), "running", None, "", self.attempt
        )
        if self.status in ("idle", ""):
            self.status = "running"

    def _on_state(self, doc: Mapping[str, Any]) -> None:
        self.method_state = str(doc.get("state", ""))

    def _on_trial_stop(self, doc: Mapping[str, Any]) -> None:
        index = int(doc.get("index", -1))
        rec = self.trials.get(index)
        if rec is None:
            spec = self.schedule[index] if 0 <= index < len(self.schedule) else {}
            rec = TrialRecord(
                index,
                str(spec.get("phase", "")),
                _levels_key(spec.get("levels") or {}),
                _levels_key(spec.get("codes") or {}),
            )
            self.trials[index] = rec
        rec.status = str(doc.get("status", "done"))
        rec.success = doc.get("success")
        rec.outcome = str(doc.get("outcome") or "")
        rec.attempt = int(doc.get("attempt") or 0)
        if doc.get("final") is False and rec.status != "cutoff":
            # an attempt the engine will try again (fault policy "retry"): the trial is not over
            self._log(EventLine(float(doc.get("t", self.t_now)), index, "trial-stop",
                                f"attempt {rec.attempt} {rec.status}: trying again"))
            rec.status = "retry"
            return
        if rec.status in FINAL_TRIAL and rec.status != "skipped":
            label = {True: "success", False: "failure", None: "no verdict"}[rec.success]
            msg = f"{rec.status}: {label}" + (f" ({rec.outcome})" if rec.outcome else "")
            self._log(EventLine(float(doc.get("t", self.t_now)), index, "trial-stop", msg))
        elif rec.status == "cutoff":
            self._log(EventLine(float(doc.get("t", self.t_now)), index, "trial-stop", "cut off"))

    def _on_event(self, doc: Mapping[str, Any]) -> None:
        kind = str(doc.get("kind", ""))
        data = dict(doc.get("data") or {})
        index = doc.get("index")
        self._log(EventLine(float(doc.get("t", self.t_now)), index, kind, str(doc.get("message") or "")))
        if kind in ("prompt", "questionnaire"):
            self._request(Request(kind, str(data.get("id", "")), data))
        elif kind == "verdict-needed":
            idx = data.get("index", index)
            self._request(Request(kind, f"verdict:{idx}", {**data, "index": idx}))
        elif kind == "answer":
            self.mark_answered(str(data.get("id", "")))
        elif kind == "questionnaire-answer":  # the engine's id for it is "questionnaire-<key>"
            self.mark_answered(f"questionnaire-{data.get('key', '')}")
        elif kind == "verdict":
            idx = data.get("index", index)
            self.mark_answered(f"verdict:{idx}")
            if idx is not None and int(idx) in self.trials and "success" in data:
                self.trials[int(idx)].success = data["success"]
        elif kind == "pause":
            self.status = "paused"
        elif kind == "resume":
            self.status = "running"
        elif kind == "estop":
            self.status = "emergency stop"
        elif kind in ("gate", "ready"):
            self._gates_done.add((str(data.get("participant", self.participant)), str(data.get("phase", self.phase))))

    def _on_run_stop(self, doc: Mapping[str, Any]) -> None:
        self.status = str(doc.get("status", "done"))
        self.reason = str(doc.get("reason") or "")
        self.method_state = ""
        self.requests.clear()
        self._log(EventLine(float(doc.get("t", self.t_now)), None, "run-stop", self.status))

    def _log(self, line: EventLine) -> None:
        self.events.append(line)
        self.events_total += 1

    # -- requests ---------------------------------------------------------------
    def _request(self, req: Request) -> None:
        if req.id and req.id not in self._answered and all(r.id != req.id for r in self.requests):
            self.requests.append(req)

    @property
    def gate_waiting(self) -> bool:
        """The current phase ends when the operator says ready (``until: operator_ready``) and they have not yet."""
        gate = (self.phases.get(self.phase) or {}).get("gate") or {}
        until = gate.get("until") if isinstance(gate, Mapping) else getattr(gate, "until", None)
        return until == "operator_ready" and (self.participant, self.phase) not in self._gates_done and not self.run_over

    def mark_ready(self) -> None:
        self._gates_done.add((self.participant, self.phase))
        self.version += 1

    def mark_answered(self, request_id: str) -> None:
        self._answered.add(request_id)
        self.requests = deque(r for r in self.requests if r.id != request_id)
        self.version += 1

    def next_request(self) -> Request | None:
        return self.requests[0] if self.requests else None

    # -- derived ------------------------------------------------------------------
    @property
    def total(self) -> int:
        return len(self.schedule) or (max(self.trials) + 1 if self.trials else 0)

    @property
    def finished(self) -> int:
        return sum(1 for r in self.trials.values() if r.status in FINAL_TRIAL)

    @property
    def current_number(self) -> int:
        """1-based number of the trial in progress (or the last one, when the run is over)."""
        n = self.finished
        if self.index is not None and self.trials.get(self.index) and self.trials[self.index].status not in FINAL_TRIAL:
            n += 1
        return max(1, min(n, self.total)) if self.total else 0

    @property
    def run_over(self) -> bool:
        return self.status in FINAL_STATES

    def pace(self) -> float | None:
        """Finished trials per wall minute since the first trial started (up to the latest document);
        None until a trial has finished a measurable time after the first one started."""
        done = self.finished
        if self.wall_first is None or self.wall_last is None or done == 0:
            return None
        span = self.wall_last - self.wall_first
        if not (span > 0 and math.isfinite(span)):
            return None
        return 60.0 * done / span

    def pace_text(self) -> str:
        pace = self.pace()
        if pace is None:
            return "--"
        return f"{pace:.1f}/min" if pace < 100 else f"{pace:.0f}/min"

    def eta(self) -> float | None:
        """Wall seconds left: the trials left at the run's measured pace (:meth:`pace`). None until
        there is a pace; 0 once the run is over."""
        if self.run_over:
            return 0.0
        pace = self.pace()
        if pace is None:
            return None
        return 60.0 * max(0, self.total - self.finished) / pace

    def eta_text(self) -> str:
        return _fmt_duration(self.eta())

    def wall_elapsed_text(self) -> str:
        """Wall time since the first trial started, up to the latest document."""
        if self.wall_first is None or self.wall_last is None:
            return "--"
        return _fmt_duration(self.wall_last - self.wall_first)

    def elapsed_text(self) -> str:
        """Run-clock time since the first trial started (virtual time on a simulated rig)."""
        if self.t_first is None:
            return "--"
        return _fmt_duration(self.t_now - self.t_first)

    def cell_rows(self, participant_view: bool = False) -> list[CellRow]:
        """Success counts per (phase, cell), in schedule order; blinded variables by code only."""
        rows: dict[tuple, CellRow] = {}

        def label_of(levels: tuple, codes: tuple) -> str:
            code_map = dict(codes)
            parts = []
            for var, level in levels:
                if var in self.blinded or var in code_map:
                    if participant_view:
                        parts.append(f"{var}={code_map.get(var, '?')}")
                    else:
                        parts.append(f"{var}={level} [{code_map.get(var, '?')}]")
                else:
                    parts.append(f"{var}={level}")
            return ",".join(parts) or "(all)"

        # variables with one level across the whole schedule say nothing about the cell
        seen: dict[str, set] = {}
        for spec in self._cell_plan:
            for var, level in (spec.get("levels") or {}).items():
                seen.setdefault(str(var), set()).add(str(level))
        constant = {v for v, levels in seen.items() if len(levels) == 1 and len(seen) > 1}

        def label_of(levels: tuple, codes: tuple, _inner=label_of) -> str:
            shown = tuple(p for p in levels if p[0] not in constant)
            text = _inner(shown, codes)
            if len(shown) == 1:  # one variable: its name is the column's meaning
                text = text.split("=", 1)[1]
            return text

        for spec in self._cell_plan:
            key = (str(spec.get("phase", "")), _levels_key(spec.get("levels") or {}))
            if key not in rows:
                rows[key] = CellRow(key[0], label_of(key[1], _levels_key(spec.get("codes") or {})), 0, 0, 0, 0)
            rows[key].planned += spec["trials"] - spec["optional"]
        cur = self.trials.get(self.index) if self.index is not None else None
        if cur is not None and cur.status not in FINAL_TRIAL:
            key = (cur.phase, cur.cell)
            if key in rows:
                rows[key].current = True
        for rec in sorted(self.trials.values(), key=lambda r: r.index):
            key = (rec.phase, rec.cell)
            if key not in rows:
                rows[key] = CellRow(rec.phase, label_of(rec.cell, rec.codes), 0, 0, 0, 0)
            if rec.status in FINAL_TRIAL and rec.status != "skipped":
                rows[key].trials += 1
                if rec.success is not None:
                    rows[key].judged += 1
                    rows[key].successes += int(bool(rec.success))
        return list(rows.values())

    # -- blinding -------------------------------------------------------------------
    def scrub(self, text: str) -> str:
        """Text safe for participants: every blinded level name replaced by a redaction mark."""
        if not self.blinded_levels or not text:
            return text
        if self._scrub_re is None:
            names = sorted((n for n in self.blinded_levels if n), key=len, reverse=True)
            self._scrub_re = re.compile(
                r"(?<![A-Za-z0-9_])(" + "|".join(re.escape(n) for n in names) + r")(?![A-Za-z0-9_])",
                re.IGNORECASE,
            )
        return self._scrub_re.sub(REDACTED, text)

    def instructions(self) -> str:
        return str((self.phases.get(self.phase) or {}).get("instructions") or "")

    def participant_condition(self) -> str:
        """The condition as participants may see it: codes for blinded variables, names otherwise."""
        parts = []
        for var, level in sorted(self.levels.items()):
            if var in self.blinded or var in self.codes:
                parts.append(f"condition {self.codes.get(var, '?')}")
            else:
                parts.append(f"{var}: {self.scrub(str(level))}")
        return " · ".join(parts)

    def operator_condition(self) -> str:
        parts = []
        for var, level in sorted(self.levels.items()):
            code = self.codes.get(var)
            parts.append(f"{var}={level}" + (f" [{code}]" if code else ""))
        return ", ".join(parts)
