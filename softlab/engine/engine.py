"""The run engine: walks a run's schedule on its own thread, one trial at a time, and records everything.

States (softlab.states, drawn in docs/engine.md): idle → running ⇄ paused → stopping → done | stopped |
aborted | failed; every change is checked against softlab.states.TRANSITIONS (``_move``).

- ``pause``/``resume`` take effect at the method's next ``ctx.checkpoint()``
  (and every simulated control-loop tick) and between trials;
- ``abort_trial`` ends the current trial as "aborted" (final: not rerun);
- ``stop`` cuts the current trial off (status "cutoff", rerun by resume) and
  ends the run as "stopped";
- ``emergency_stop`` puts the rig in its safe state at once from the calling
  thread and latches the guards (any command raises EmergencyStop); the trial
  ends as "aborted" and the run pauses;
- a fault (DeviceFault or any exception from the method) puts the rig in its
  safe state, is recorded as an event of kind "fault", and the protocol's
  ``faults.policy`` decides: ``retry`` (up to ``retries`` more attempts, then
  like ``skip``), ``skip`` (the trial stays failed, the run goes on),
  ``pause`` (the run pauses; on resume the trial is tried again) or ``abort``
  (the run ends as "aborted").

Operator actions come from other threads (TUI, CLI signal handlers, tests);
their events are queued and published from the engine's thread, so a
subscriber is never called on the thread that made the call. The emergency
stop's safe state is the one thing done on the caller's thread.
"""

from __future__ import annotations

import threading
import traceback
from array import array
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from softlab.api import EmergencyStop, ParticipantState, TrialAborted, TrialResult, TrialSpec
from softlab.engine.bus import Bus
from softlab.engine.context import EngineTrialContext
from softlab.engine.documents import doc, jsonable
from softlab.engine.indexmaps import IndexCounts, IndexSet
from softlab.engine.evaluate import OPERATOR, build_criterion, build_metrics, evaluate
from softlab.engine.operator import STOPPED_BY_OPERATOR, OperatorControl
from softlab.engine.operator import StopRun as _StopRun
from softlab.states import FINISH, Action, RunState
from softlab.store.writer import wall_now

COMPLETED = ("done", "failed")


@dataclass
class RunInfo:
    """What hooks and ``Method.setup`` receive about a run."""

    run_id: str
    protocol: Any
    loaded: Any
    schedule: Any
    backend: str
    seed: int
    store_path: Path
    resumed: bool
    rig: Any
    world: Any
    clock: Any
    headless: bool
    status: str = "running"


def participant_seed(run_seed: int, participant_index: int) -> int:
    """A participant's seed: from (run seed, participant index) only, never from wall time."""
    import numpy as np

    ss = np.random.SeedSequence(int(run_seed), spawn_key=(int(participant_index), 0x50415254))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


class Engine(OperatorControl):
    """One run. Built (and validated) on the caller's thread; ``start()`` runs it on its own thread."""

    def __init__(self, loaded: Any, schedule: Any, store: Any, run_id: str, *, seed: int, pm: Any,
                 headless: bool = True, prior: list[dict] | None = None, prior_events: list[dict] | None = None,
                 clock_start: float = 0.0, miss_limit: int = 5):
        from softlab.hardware.clock import VirtualClock, WallClock
        from softlab.hardware.rig import build_rig

        self.loaded = loaded
        self.protocol = loaded.protocol
        self.schedule = schedule
        self.store = store
        self.store_path = Path(store.path)
        self.run_id = run_id
        self.seed = int(seed)
        self.pm = pm
        self.headless = headless
        self.miss_limit = miss_limit
        self.bus = Bus()
        self.resumed = prior is not None
        self._cv = threading.Condition(threading.RLock())
        self._state = RunState.IDLE  # from here on it changes only through _move (the checked table)
        self._paused = self._abort = self._stop = self._estop = False
        self._stop_reason = STOPPED_BY_OPERATOR  # set by stop(reason): who or what stopped the run
        self._attention = False
        self._outbox: deque = deque()
        self._drain_lock = threading.Lock()
        self._pending: dict[str, dict] = {}
        self._answers: dict[str, Any] = {}
        self._verdict_wait: int | None = None
        self._verdicts: dict[int, bool | None] = {}
        self._origins: dict[str, str | None] = {}  # who answered a prompt / verdict (softlab.engine.control)
        self._ready: set[tuple[str, str]] = set()
        self._current: TrialSpec | None = None
        self._last_spec: TrialSpec | None = None
        self._current_attempt: int | None = None
        self._prompt_n = 0
        self._done = threading.Event()
        self._thread: threading.Thread | None = None
        self.status = "idle"
        self.reason = ""
        self.limit_hits = 0
        self.errors: list[str] = []
        self.run_lock: Any = None  # the store's per-run lock, released when the run ends
        self.notices: list[str] = []  # for the operator: e.g. resume found the rig file changed on disk

        reg = pm.get("method", self.protocol.method.plugin)
        self.method = reg.cls(loaded.method_options)
        self.world = None
        if loaded.backend == "sim" and self.protocol.world is not None:
            wcls = pm.get("world", self.protocol.world.plugin).cls
            wopts = loaded.world_options if loaded.world_options is not None else wcls.Options(**self.protocol.world.options)
            self.world = wcls(wopts, seed=self.seed)
        if loaded.backend == "sim":
            step = self.world.stepper() if self.world is not None else None
            self.clock = VirtualClock(step=step, dt=float(getattr(self.world, "dt", 1e-3) or 1e-3), start=clock_start)
        else:
            self.clock = WallClock()
        self.criterion = build_criterion(loaded, pm)
        self.metrics = build_metrics(loaded, pm)
        self._phases = {p.name: p for p in self.protocol.phases}
        # from the design, not by walking every trial (softlab.protocol.trials)
        self._last_in_phase, self._last_of_participant = schedule.trials.lasts()
        self._load_prior(prior or [], prior_events or [])
        # devices last: once built (a real rig connects here) nothing else can fail before start()
        self.rig = build_rig(loaded, pm=pm, roles=dict(getattr(reg.cls, "roles", {}) or {}), world=self.world,
                             clock=self.clock, on_limit=self._on_limit, on_inject=self._on_inject)
        self.info = RunInfo(run_id, self.protocol, loaded, schedule, loaded.backend, self.seed, self.store_path,
                            self.resumed, self.rig, self.world, self.clock, headless)

    # -- prior attempts (resume) ------------------------------------------------
    def _load_prior(self, rows: list[dict], events: list[dict]) -> None:
        # a byte / a word per trial (softlab.engine.indexmaps): a 10^6-trial run's bookkeeping stays small
        self._final = IndexSet()
        self._attempts = IndexCounts()
        self._retries: dict[int, int] = {}
        # completed trials by index (the specs are rebuilt from the schedule), the current participant's cached
        self._completed: dict[str, array] = {}
        self._completed_cache: tuple[str | None, list[TrialSpec]] = (None, [])
        self._outcomes: dict[tuple[str, str], list] = {}
        self._gate_reported: set[tuple[str, str]] = set()
        specs = self.schedule.trials.by_index  # on demand: a 10^6-trial schedule is never copied
        for r in sorted(rows, key=lambda r: (r["index"], r["attempt"])):
            i = r["index"]
            self._attempts[i] = max(self._attempts.get(i, 0), r["attempt"] + 1)
            if r["status"] == "failed" and not r["final"]:
                self._retries[i] = self._retries.get(i, 0) + 1
            if r["final"]:
                self._final.add(i)
            self._note_completed(specs(i), r["status"], r["final"], r["success"])
        self._q_done = {e["data"].get("key") for e in events if e["kind"] == "questionnaire-answer"}
        # an operator's "ready" before a crash still holds after resume
        self._ready |= {(e["data"].get("participant"), e["data"].get("phase")) for e in events if e["kind"] == "ready"}

    def _note_completed(self, spec: TrialSpec, status: str, final: bool, success: Any) -> None:
        """Participant state: final done/failed trials; in practice phases every attempt that ran."""
        phase = self._phases.get(spec.phase)
        practice = bool(phase is not None and phase.practice)
        if (final and status in COMPLETED) or (practice and status in ("cutoff", "failed")):
            self._completed.setdefault(spec.participant, array("q")).append(spec.index)
        if final and status in COMPLETED:
            self._outcomes.setdefault((spec.participant, spec.phase), []).append(success)

    def participant_state(self, spec: TrialSpec) -> ParticipantState:
        return ParticipantState(
            id=spec.participant, kind=self.protocol.participants.kind,
            seed=participant_seed(self.seed, spec.participant_index),
            model=self.loaded.participant_model, completed=self._completed_specs(spec.participant),
        )

    def _completed_specs(self, participant: str) -> tuple[TrialSpec, ...]:
        """The participant's completed trials as specs; only the current participant's are kept built."""
        done = self._completed.get(participant, ())
        who, specs = self._completed_cache
        if who != participant or len(specs) > len(done):
            specs = []
        by_index = self.schedule.trials.by_index
        specs.extend(by_index(i) for i in done[len(specs):])
        self._completed_cache = (participant, specs)
        return tuple(specs)

    # -- documents --------------------------------------------------------------
    def _emit(self, d: dict) -> None:
        self.store.write(d)
        self.bus.publish(d)

    def _drain(self) -> None:
        if not self._outbox:
            return
        with self._drain_lock:
            while self._outbox:
                self._emit(self._outbox.popleft())

    def _post(self, kind: str, message: str = "", index: int | None = None, attempt: int | None = None,
              **data: Any) -> None:
        """Queue an event made on an operator's thread; the engine's thread publishes it."""
        self._outbox.append(doc("event", self.run_id, self.clock.now(), index=index, attempt=attempt, kind=kind,
                                message=message, data=data))
        with self._cv:
            self._attention = True
            self._cv.notify_all()

    def emit_event(self, kind: str, message: str = "", index: int | None = None, attempt: int | None = None,
                   **data: Any) -> None:
        if self._outbox:
            self._drain()
        # doc("event", ...) spelt out: a method may emit one per control tick, and this is the same dict
        d = {"type": "event", "run": self.run_id, "t": float(self.clock.now()), "index": index, "attempt": attempt,
             "kind": kind, "message": message, "data": data}
        self.store.write(d)
        self.bus.publish(d)

    def emit_state(self, index: int, attempt: int, state: str) -> None:
        self._emit(doc("state", self.run_id, self.clock.now(), index=index, attempt=attempt, state=state))

    def emit_samples(self, index: int, attempt: int, stream: str, columns: list[str], rows: Any) -> None:
        self._emit(doc("samples", self.run_id, self.clock.now(), index=index, attempt=attempt, stream=stream,
                       columns=columns, data=rows))

    def _on_limit(self, role: str, limit: str, requested: Any, applied: Any) -> None:
        self.limit_hits += 1
        cur = self._current
        self._emit(doc("event", self.run_id, self.clock.now(), index=cur.index if cur else None,
                       attempt=self._current_attempt, kind="limit", message=f"{role}: {limit}",
                       data={"device": role, "limit": limit, "requested": jsonable(requested),
                             "applied": jsonable(applied)}))

    def _on_inject(self, role: str, fault: Any, number: int, t: float, call: int) -> None:
        """An injected fault took effect (softlab.hardware.faults): the trial records which, when and where."""
        cur = self._current
        self._emit(doc("event", self.run_id, t, index=cur.index if cur else None, attempt=self._current_attempt,
                       kind="fault-injected", message=f"{role}: {fault.kind} injected",
                       data={"device": role, "fault_kind": fault.kind, "fault": number, "call": call}))

    # -- control loops ------------------------------------------------------------
    def control_loop(self, step, rate_hz, *, duration=None, max_ticks=None, on_fault=None, batch=None):
        from softlab.hardware.loops import RealtimeLoop, run_sim_loop

        if getattr(self.clock, "virtual", False):
            return run_sim_loop(step, rate_hz, self.clock, duration=duration, max_ticks=max_ticks,
                                checkpoint=self.checkpoint, on_fault=on_fault, safe_state=self.rig.safe_state,
                                miss_limit=self.miss_limit, batch=batch)
        # a wall clock: every cycle is step(tick) (a batch is for virtual time only)
        loop = RealtimeLoop(self.clock, safe_state=self.rig.safe_state, miss_limit=self.miss_limit,
                            should_stop=self._interrupt)
        try:
            stats = loop.run(step, rate_hz, duration=duration, max_ticks=max_ticks, on_fault=on_fault)
        except BaseException as exc:
            self._drain()
            if getattr(exc, "loop_stats", None) is not None:
                self._loop_event(exc.loop_stats, rate_hz)
            raise
        self._drain()
        self._loop_event(stats, rate_hz)
        return stats

    def _loop_event(self, stats, rate_hz: float) -> None:
        cur = self._current
        self.emit_event("loop", f"{stats.ticks} ticks at {rate_hz:g} Hz, {stats.missed_deadlines} missed",
                        cur.index if cur else None, self._current_attempt, ticks=stats.ticks,
                        missed=stats.missed_deadlines, lateness_p50=stats.lateness_p50,
                        lateness_p99=stats.lateness_p99, max_lateness=stats.max_lateness,
                        stopped_by=stats.stopped_by)

    # -- running ------------------------------------------------------------------
    def start(self) -> "Engine":
        """Write the run (schedule first) and start the engine's thread."""
        from softlab.engine.versions import package_versions

        self._emit(doc(
            "run-start", self.run_id, self.clock.now(), protocol_name=self.protocol.name,
            protocol_path=str(Path(self.loaded.path).resolve()) if self.loaded.path else None, protocol_text=self.loaded.text,
            protocol_hash=self.loaded.sha256,
            # the rig file as resolved now: resume rebuilds the rig from this record, not from the disk
            rig_path=str(Path(self.loaded.rig_path).resolve()) if self.loaded.rig_path else None,
            rig_text=self.loaded.rig_text, versions=package_versions(self.pm, self.protocol),
            backend=self.loaded.backend, seed=self.seed, schedule=self.schedule.trials.dicts(),
            participants=list(self.schedule.participants), participant_kind=self.protocol.participants.kind,
            codes={k: dict(v) for k, v in (self.schedule.codes or {}).items()}, wall_time=wall_now(),
            resumed=self.resumed,
        ))
        self.store.start_flusher()
        self._move(Action.START)
        self._thread = threading.Thread(target=self._main, name=f"softlab-engine-{self.run_id}", daemon=True)
        self._thread.start()
        return self

    def wait(self, timeout: float | None = None) -> RunState:
        self._done.wait(timeout)
        return self._state

    def _hook(self, name: str, **kw: Any) -> None:
        """Call every implementation of an observer hook on its own, in pluggy's order (last registered
        first): one that raises is recorded as an event naming its plugin, and the others still run."""
        caller = getattr(self.pm.hook, name)
        for impl in reversed(caller.get_hookimpls()):
            try:
                impl.function(**{a: kw[a] for a in impl.argnames if a in kw})
            except Exception as exc:  # an observer plugin must not stop a run, nor silence the others
                self.emit_event("error", f"hook {name} of plugin '{impl.plugin_name}': {type(exc).__name__}: {exc}",
                                plugin=impl.plugin_name, hook=name)

    def _main(self) -> None:
        status, reason = "done", ""
        try:
            self._hook("run_started", run=self.info)
            self.method.setup(self.info)
            for spec in self.schedule.trials:
                if spec.index in self._final:
                    if self.resumed:  # questionnaires a stop cut off after this trial (given ones are skipped)
                        self._after_trial(spec)
                    continue
                if not self._between_trials():
                    status, reason = "stopped", self._stop_reason
                    break
                if spec.optional and self._gate_open(spec):
                    self._skip(spec)
                    self._after_trial(spec)
                    continue
                outcome = self._run_trial(spec)
                if outcome == "abort":
                    status, reason = "aborted", f"fault in trial {spec.index} (fault policy: abort)"
                    break
                if outcome == "stop":
                    status, reason = "stopped", self._stop_reason
                    break
                self._after_trial(spec)
            else:
                if self._stop:
                    status, reason = "stopped", self._stop_reason
            if status == "done":
                for pid in self.schedule.participants:
                    self._questionnaires("end_of_run", pid, None)
        except BaseException as exc:
            status, reason = "failed", f"{type(exc).__name__}: {exc}"
            self.errors.append(traceback.format_exc())
            try:
                self.emit_event("error", reason, traceback=traceback.format_exc()[-4000:])
            except Exception:
                pass
        finally:
            self._finish_run(status, reason)

    def _finish_run(self, status: str, reason: str) -> None:
        self.rig.safe_state()
        try:
            self.method.teardown()
        except Exception as exc:
            self.errors.append(f"teardown: {exc}")
        try:
            self._drain()
            self._emit(doc("run-stop", self.run_id, self.clock.now(), status=status, reason=reason,
                           limit_hits=self.limit_hits))
        except Exception as exc:
            self.errors.append(f"run-stop: {exc}")
            status = "failed"
        self.status, self.reason = status, reason
        self.info.status = status
        self._hook("run_finished", run=self.info)
        self.rig.close()
        try:
            self.store.close()
        except Exception as exc:
            self.errors.append(f"store close: {exc}")
        if self.run_lock is not None:
            self.run_lock.release()
        try:
            self._move(FINISH[RunState(status)])
        finally:  # whatever the table says, nobody waits for ever
            self._done.set()

    def _between_trials(self) -> bool:
        """Block while paused; False when the run is to stop."""
        while True:
            self._drain()
            with self._cv:
                if self._stop:
                    return False
                estop = self._estop
                if estop:  # an emergency stop between trials: nothing to abort, pause
                    self._estop = False
                    self._paused = True
                    self._move(Action.HOLD)
                    self._flags()
            if estop:
                self.emit_event("pause", "emergency stop between trials: the run is paused", reason="estop")
                continue
            with self._cv:
                if not self._paused:
                    return True
                self._cv.wait(0.2)

    def _pause_run(self, reason: str, message: str) -> None:
        with self._cv:
            if self._stop:
                return
            self._paused = True
            self._move(Action.HOLD)
            self._flags()
        self.emit_event("pause", message, reason=reason)

    def _gate_open(self, spec: TrialSpec) -> bool:
        from softlab.protocol.schedule import gate_satisfied

        phase = self._phases[spec.phase]
        if phase.gate is None:
            return False
        key = (spec.participant, spec.phase)
        outcomes = self._outcomes.get(key, [])
        ready = self.headless or key in self._ready
        ok = gate_satisfied(phase.gate, list(outcomes), ready)
        if ok and key not in self._gate_reported:
            self._gate_reported.add(key)
            self.emit_event("gate", f"gate open for {spec.participant} in {spec.phase} after {len(outcomes)} trials",
                            spec.index, participant=spec.participant, phase=spec.phase, until=phase.gate.until)
        return ok

    def _skip(self, spec: TrialSpec) -> None:
        attempt = self._attempts.get(spec.index, 0)
        self._attempts[spec.index] = attempt + 1
        self._emit(doc("trial-stop", self.run_id, self.clock.now(), index=spec.index, attempt=attempt, retry=0,
                       status="skipped", success=None, outcome="skipped: gate open", metrics={}, notes="", data={},
                       final=True))
        self._final.add(spec.index)

    def _run_trial(self, spec: TrialSpec) -> str:
        policy = self.protocol.faults
        retry = self._retries.get(spec.index, 0)
        while True:
            attempt = self._attempts.get(spec.index, 0)
            self._attempts[spec.index] = attempt + 1
            status, result, fault, ctx = self._attempt(spec, attempt, retry)
            if status == "failed":
                if policy.policy == "retry" and retry < policy.retries:
                    self._finish(spec, attempt, retry, "failed", result, ctx, fault, final=False)
                    retry += 1
                    if not self._between_trials():  # a pause or stop also holds between retries
                        return "stop"
                    continue
                if policy.policy == "pause":
                    self._finish(spec, attempt, retry, "failed", result, ctx, fault, final=False)
                    retry += 1
                    self._pause_run("fault", f"trial {spec.index} failed ({fault}); resume to try it again")
                    if not self._between_trials():
                        return "stop"
                    continue
                self._finish(spec, attempt, retry, "failed", result, ctx, fault, final=True)
                return "abort" if policy.policy == "abort" else "next"
            if status == "cutoff":
                self._finish(spec, attempt, retry, "cutoff", result, ctx, None, final=False)
                return "stop"
            if status == "aborted":
                self._finish(spec, attempt, retry, "aborted", result, ctx, None, final=True)
                with self._cv:
                    estop, self._estop = self._estop, False
                if estop:
                    self._pause_run("estop", "emergency stop: the run is paused; resume when the rig is safe")
                return "next"
            done = self._finish(spec, attempt, retry, "done", result, ctx, None, final=True)
            return "stop" if done == "stop" else "next"

    def _attempt(self, spec: TrialSpec, attempt: int, retry: int):
        participant = self.participant_state(spec)
        with self._cv:
            self._abort = False
            self._current, self._current_attempt = spec, attempt
            self._last_spec = spec
            self._flags()
        self.rig.reset_guards()
        t0 = self.clock.now()
        self._emit(doc("trial-start", self.run_id, t0, index=spec.index, attempt=attempt, retry=retry,
                       spec=spec.to_dict()))
        ctx = EngineTrialContext(self, spec, participant, attempt, retry)
        ctx.t_start = t0
        result, fault, status = None, None, "done"
        self.rig.begin_trial(spec.index, spec.seed, retry, t0)  # injected faults: drawn from the trial's seed
        try:
            if self.world is not None:
                self.world.reset(spec, participant)
            result = self.method.run_trial(ctx)
            if not isinstance(result, TrialResult):
                raise TypeError(f"{type(self.method).__name__}.run_trial returned {type(result).__name__}, "
                                "not a TrialResult")
            with self._cv:
                if self._estop:
                    status = "aborted"
            if status == "done" and ctx.faults:
                # the method caught a device fault, went safe in that cycle and recorded it: the attempt
                # still failed, so the fault policy applies (its result, metrics and outcome, is kept)
                from softlab.errors import DeviceFault

                first = ctx.faults[0]
                status = "failed"
                fault = DeviceFault(first.get("message") or "device fault", device=first.get("device"),
                                    kind=str(first.get("fault_kind") or "fault"))
                self.rig.safe_state()
        except EmergencyStop:
            status = "aborted"
        except _StopRun:
            status = "cutoff"
        except TrialAborted:
            status = "aborted"
        except Exception as exc:
            errs = self.rig.safe_state()
            status, fault = "failed", exc
            self.emit_event(
                "fault", f"{type(exc).__name__}: {exc}", spec.index, attempt, error=type(exc).__name__,
                device=getattr(exc, "device", None), fault_kind=getattr(exc, "kind", "exception"), retry=retry,
                policy=self.protocol.faults.policy, safe_state_errors=errs, traceback=traceback.format_exc()[-4000:],
            )
        self.rig.end_trial()
        self.rig.safe_state()  # between trials every device rests
        ctx.t_stop = self.clock.now()
        return status, result, fault, ctx

    def _finish(self, spec, attempt, retry, status, result, ctx, fault, *, final: bool) -> str | None:
        out = None
        result = result if isinstance(result, TrialResult) else TrialResult()
        if status == "done":
            streams = ctx.stream_arrays()
            import numpy as np

            streams["_trial"] = {"t": np.array([ctx.t_start, ctx.t_stop])}
            errors: list[str] = []
            result = evaluate(result, streams, spec, self.criterion, self.metrics, errors)
            for e in errors:
                self.emit_event("error", e, spec.index, attempt)
            if self.criterion == OPERATOR:
                result.success = None  # the operator's, not the method's: undecided until a verdict
                try:
                    result.success = self._operator_verdict(spec, attempt)
                except _StopRun:
                    out = "stop"
                except (TrialAborted, EmergencyStop):  # undecided; an estop pauses the run next
                    pass
        elif status != "failed":
            result.success = None
        if fault is not None:
            kind = getattr(fault, "kind", None)
            # a DeviceFault's kind (stale, watchdog, connection ...) says what went wrong; its type alone did not
            result.outcome = result.outcome or (f"fault: {kind} ({type(fault).__name__})" if kind
                                                else f"fault: {type(fault).__name__}")
        self._drain()
        self._emit(doc("trial-stop", self.run_id, ctx.t_stop, index=spec.index, attempt=attempt, retry=retry,
                       status=status, success=result.success if status == "done" else None,
                       outcome=result.outcome, metrics=result.metrics, notes=result.notes,
                       data=jsonable(result.data), final=final))
        with self._cv:
            self._current = None
            self._current_attempt = None
            self._abort = False
            self._flags()
        if final:
            self._final.add(spec.index)
        self._note_completed(spec, status, final, result.success if status == "done" else None)
        if final:
            self._hook("trial_finished", run=self.info, trial=spec, result=result)
        return out

    # -- questionnaires -------------------------------------------------------------
    def _after_trial(self, spec: TrialSpec) -> None:
        if self._stop:
            return
        if self._last_in_phase.get((spec.participant, spec.phase)) == spec.index:
            self._questionnaires("end_of_phase", spec.participant, spec.phase)
        if self._last_of_participant.get(spec.participant) == spec.index:
            self._questionnaires("end_of_participant", spec.participant, None)

    def _questionnaires(self, when: str, participant: str, phase: str | None) -> None:
        from softlab.engine.questionnaires import administer

        for q in self.protocol.questionnaires:
            if q.when != when or (when == "end_of_phase" and q.phase not in (None, phase)):
                continue
            key = f"{q.name}:{participant}:{phase or ''}"
            if key in self._q_done:
                continue
            if administer(self, q, participant, phase, key):
                self._q_done.add(key)
