"""Operator actions on a running engine (the EngineControl half of the engine) and waiting for answers.

Every action is thread-safe. Events an action makes are queued (``_post``)
and published by the engine's thread, so a subscriber is never called on
the operator's thread; the emergency stop's safe state is the one thing done
on the caller's thread, at once.

Every action is checked against the run's state machine (softlab.states)
first, under the engine's lock: one the state refuses raises
``IllegalRequest`` ("cannot resume: the run is not paused") and changes
nothing. The emergency stop is never refused. ``_move`` is the only place a
run's state changes.
"""

from __future__ import annotations

from typing import Any

from softlab.api import EmergencyStop, EngineControl, TrialAborted, TrialSpec
from softlab.engine.documents import doc
from softlab.errors import SoftlabError
from softlab.states import FINAL_STATES, Action, IllegalRequest, RunState, transition

STOPPED_BY_OPERATOR = "stopped by the operator"


class StopRun(TrialAborted):
    """The operator stopped the run: the current attempt is cut off."""


def _origin(origin: str | None) -> dict:
    """The event field naming where an action came from (softlab.engine.control: a second terminal);
    none for the run's own process (its monitor, Ctrl-C, a signal)."""
    return {"origin": str(origin)} if origin else {}


class OperatorControl(EngineControl):
    """Mixin of the Engine: pause, resume, abort, stop, emergency stop, notes, verdicts, answers, ready."""

    # -- state ------------------------------------------------------------------
    @property
    def state(self) -> RunState:  # type: ignore[override]
        return self._state

    def _move(self, action: Action) -> RunState:
        """Apply ``action`` to the run's state, checked by the table (IllegalRequest when refused)."""
        with self._cv:
            self._state = transition(self._state, action)
            self._cv.notify_all()
            return self._state

    def _flags(self) -> None:
        self._attention = self._paused or self._abort or self._stop or self._estop or bool(self._outbox)

    def _interrupt(self) -> BaseException | None:
        if self._estop:
            return EmergencyStop("emergency stop")
        if self._stop:
            return StopRun(f"run {self._stop_reason}")
        if self._abort:
            return TrialAborted("trial aborted by the operator")
        return None

    def checkpoint(self) -> None:
        """Blocks while paused; raises EmergencyStop / TrialAborted when the operator says so."""
        if not self._attention:
            return
        self._drain()
        while True:
            with self._cv:
                exc = self._interrupt()
                if exc is not None:
                    raise exc
                if not self._paused:
                    self._flags()
                    return
                self._cv.wait(0.2)
            self._drain()

    # -- operator actions (any thread) -------------------------------------------
    def pause(self, origin: str | None = None) -> None:
        with self._cv:
            self._move(Action.PAUSE)
            self._paused = True
            self._flags()
        self._post("pause", "paused by the operator", reason="operator", **_origin(origin))

    def resume(self, origin: str | None = None) -> None:
        with self._cv:
            self._move(Action.RESUME)
            self._paused = False
            self._flags()
        self._post("resume", "resumed by the operator", **_origin(origin))

    def abort_trial(self, origin: str | None = None) -> None:
        with self._cv:
            self._move(Action.ABORT_TRIAL)
            if self._current is None:  # running or paused between trials: nothing to abort
                raise IllegalRequest(self._state, Action.ABORT_TRIAL, "no trial is running")
            self._abort = True
            self._flags()
            idx = self._current.index
        self._post("abort", "trial aborted by the operator", index=idx, **_origin(origin))

    def stop(self, reason: str | None = None, origin: str | None = None) -> None:
        """Cut the current attempt off and end the run as "stopped" (resumable).

        ``reason`` says who or what stopped it, as the run records it
        (``softlab show``, the run's last line): "stopped by the operator"
        when not given; the CLI passes "terminated by signal SIGTERM" and the
        like. The first stop wins: a later one (the run is stopping) is
        accepted and changes nothing. Refused (IllegalRequest) before the run
        starts and once it is over.
        """
        why = " ".join(str(reason).split()) if reason else STOPPED_BY_OPERATOR
        with self._cv:
            self._move(Action.STOP)
            if self._stop:
                return
            self._stop = True
            self._stop_reason = why
            self._flags()
        self._post("stop", f"run {why}", reason=why, **_origin(origin))

    def emergency_stop(self, origin: str | None = None) -> str:
        """Latch the guards and put the rig in its safe state on this thread, now; never refused.

        During a run the trial ends "aborted" and the run pauses (the engine's
        ``hold``). Once the run is over the rig is put in its safe state again
        and nothing else changes (its record is closed). Returns what was done,
        for the operator.
        """
        self.rig.latch()
        errs = self.rig.safe_state()  # on the caller's thread, now: not through the method
        with self._cv:
            state = self._move(Action.EMERGENCY_STOP)
            if state in FINAL_STATES:
                return f"emergency stop: rig in its safe state (the run is already {state}: nothing else to stop)"
            self._estop = True
            self._flags()
            self._cv.notify_all()
            idx = self._current.index if self._current else None
        self._post("estop", "emergency stop: rig in its safe state", index=idx, safe_state_errors=errs,
                   **_origin(origin))
        return "emergency stop: rig in its safe state"

    def note(self, text: str, origin: str | None = None) -> None:
        self._move(Action.NOTE)  # refused once the run is over: its record is closed
        cur = self._current
        self._post("note", str(text), index=cur.index if cur else None, **_origin(origin))

    def verdict(self, index: int, success: bool, origin: str | None = None) -> None:
        with self._cv:
            self._move(Action.VERDICT)
            if self._verdict_wait == index:
                self._verdicts[index] = None if success is None else bool(success)
                self._origins[f"verdict-{index}"] = origin
                self._cv.notify_all()
                return
            known = index in self._final
        if not known:
            raise SoftlabError(f"trial {index} awaits no verdict and has not finished")
        if self._state in FINAL_STATES:  # the run's writer is closed: a short-lived one for the update
            from softlab.store import open_store

            st = open_store(self.store_path)
            try:
                st.set_success(self.run_id, index, success)
                st.write(doc("event", self.run_id, self.clock.now(), index=index, attempt=None, kind="verdict",
                             message=f"trial {index}: {'success' if success else 'failure'} (late verdict)",
                             data={"success": success, "late": True, **_origin(origin)}))
            finally:
                st.close()
            return
        self.store.set_success(self.run_id, index, success)
        self._post("verdict", f"trial {index}: {'success' if success else 'failure'} (late verdict)", index=index,
                   success=success, late=True, **_origin(origin))

    def answer(self, prompt_id: str, value: Any, origin: str | None = None) -> None:
        with self._cv:
            self._move(Action.ANSWER)
            if prompt_id not in self._pending:
                raise SoftlabError(f"no pending prompt '{prompt_id}'", hint="pending: " + ", ".join(self._pending))
            self._answers[prompt_id] = value
            self._origins[prompt_id] = origin
            self._cv.notify_all()

    def ready(self, origin: str | None = None) -> None:
        """The operator says the current participant is ready to leave the current (gated) phase."""
        with self._cv:
            self._move(Action.READY)
            cur = self._current or self._last_spec
            if cur is not None:
                self._ready.add((cur.participant, cur.phase))
        if cur is not None:
            self._post("ready", f"operator ready: {cur.participant} {cur.phase}", index=cur.index,
                       participant=cur.participant, phase=cur.phase, **_origin(origin))

    def pending(self) -> list[dict]:
        """Prompts, questionnaires and verdicts awaiting an answer (for observers that attach late)."""
        with self._cv:
            return [dict(d) for d in self._pending.values()]

    # -- waiting for the operator -------------------------------------------------
    def _wait_for(self, ready_fn, interruptible: bool = True):
        while True:
            self._drain()
            with self._cv:
                ok, value = ready_fn()
                if ok:
                    return value
                if interruptible:
                    exc = self._interrupt()
                    if exc is not None:
                        raise exc
                self._cv.wait(0.2)

    def ask(self, prompt: str, choices: list[str] | None = None, default: str | None = None,
            index: int | None = None, attempt: int | None = None) -> str:
        self._prompt_n += 1
        pid = f"prompt-{self._prompt_n}"
        fallback = default if default is not None else (choices[0] if choices else "")
        d = doc("event", self.run_id, self.clock.now(), index=index, attempt=attempt, kind="prompt", message=prompt,
                data={"id": pid, "prompt": prompt, "choices": list(choices or []), "default": default})
        if self.headless:
            self.emit_event("prompt", prompt, index, attempt, **d["data"])
            value, source = fallback, "default"
        else:
            with self._cv:
                self._pending[pid] = d
            self.emit_event("prompt", prompt, index, attempt, **d["data"])
            try:
                value = self._wait_for(lambda: (pid in self._answers, self._answers.get(pid)))
            finally:
                with self._cv:
                    self._pending.pop(pid, None)
                    self._answers.pop(pid, None)
                    who = self._origins.pop(pid, None)
            source = "operator"
        self.emit_event("answer", str(value), index, attempt, id=pid, value=value, source=source,
                        **_origin(who if source == "operator" else None))
        return str(value)

    def _operator_verdict(self, spec: TrialSpec, attempt: int) -> bool | None:
        d = doc("event", self.run_id, self.clock.now(), index=spec.index, attempt=attempt, kind="verdict-needed",
                message=f"verdict for trial {spec.index}?", data={"index": spec.index, "id": f"verdict-{spec.index}"})
        if self.headless:
            self._emit(d)
            self.emit_event("verdict", "no operator (headless): success left undecided", spec.index, attempt,
                            success=None, source="headless")
            return None
        with self._cv:
            self._verdict_wait = spec.index
            self._pending[d["data"]["id"]] = d
        self._emit(d)
        try:
            value = self._wait_for(lambda: (spec.index in self._verdicts, self._verdicts.get(spec.index)),
                                   interruptible=True)
        finally:
            with self._cv:
                self._verdict_wait = None
                self._pending.pop(d["data"]["id"], None)
                self._verdicts.pop(spec.index, None)
                who = self._origins.pop(f"verdict-{spec.index}", None)
        self.emit_event("verdict", f"trial {spec.index}: {'success' if value else 'failure'}", spec.index, attempt,
                        success=value, source="operator", **_origin(who))
        return value
