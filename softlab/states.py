"""The run's state machine: the states, the requests and events that move it, and the one table that says which.

Modelled on Bluesky's RunEngine: every change of a run's state goes through
:func:`transition`, which looks the (state, action) pair up in
:data:`TRANSITIONS` and raises :class:`IllegalRequest` ("cannot pause: the run
is done") for a pair the table does not hold. The engine never assigns a
state any other way, so the table *is* the machine; docs/engine.md draws it.

Actions are the operator's requests (the :class:`softlab.api.EngineControl`
methods of the same names) and the engine's own events (``start``, ``hold``:
the engine pauses itself after a fault under ``faults.policy: pause`` or an
emergency stop; ``finish:<status>``: the run ends with that status). An
accepted request that does not move the run (a note, a verdict, a second
stop) is a pair whose next state is the state itself.

The emergency stop is accepted in every state: it is the safety action, and
an operator who presses it must never be told no. After the run is over it
still puts the rig in its safe state and changes nothing else.

The values are the strings the store and the documents have always held
("done", "stopped" ...), so a ``RunState`` compares equal to them and stored
runs read the same. :data:`FINAL_STATES` (a run's end: the run-stop
document's status) and :data:`FINAL_TRIAL` (statuses that end a trial's
attempt for good) are defined here and nowhere else.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Mapping

from softlab.errors import SoftlabError


class RunState(StrEnum):
    """A run's state; the value is the string stored and shown (``str(RunState.DONE) == "done"``)."""

    IDLE = "idle"  # built and checked, not started
    RUNNING = "running"
    PAUSED = "paused"
    STOPPING = "stopping"  # a stop was requested: the current attempt is being cut off
    DONE = "done"  # the schedule is finished
    STOPPED = "stopped"  # stopped before the end: resumable
    ABORTED = "aborted"  # a fault under faults.policy: abort
    FAILED = "failed"  # the engine, the method's setup or the store failed: resumable once fixed


class Action(StrEnum):
    """What may move a run: the operator's requests and the engine's own events."""

    # the operator's requests: EngineControl methods of the same name
    PAUSE = "pause"
    RESUME = "resume"
    STOP = "stop"
    ABORT_TRIAL = "abort_trial"
    EMERGENCY_STOP = "emergency_stop"
    NOTE = "note"
    VERDICT = "verdict"
    ANSWER = "answer"
    READY = "ready"
    # the engine's own events
    START = "start"
    HOLD = "hold"  # the engine pauses itself: a fault under faults.policy: pause, an emergency stop
    FINISH_DONE = "finish:done"
    FINISH_STOPPED = "finish:stopped"
    FINISH_ABORTED = "finish:aborted"
    FINISH_FAILED = "finish:failed"


class TrialStatus(StrEnum):
    """How an attempt of a trial ended (a trial-stop document's status)."""

    DONE = "done"
    FAILED = "failed"
    ABORTED = "aborted"
    CUTOFF = "cutoff"  # cut off by a stop or a crash: resume reruns the trial
    SKIPPED = "skipped"  # an optional trial of a gated phase whose gate was open


S, A = RunState, Action

#: The run's ends: a run-stop document's status is one of these, and no request moves a run out of one.
FINAL_STATES: frozenset[RunState] = frozenset({S.DONE, S.STOPPED, S.ABORTED, S.FAILED})
#: Attempt statuses after which the trial is over in the monitor's count (a cut-off attempt is rerun).
FINAL_TRIAL: frozenset[TrialStatus] = frozenset({TrialStatus.DONE, TrialStatus.FAILED, TrialStatus.ABORTED,
                                                 TrialStatus.SKIPPED})

#: finish:<status> for each final state (the engine ends a run with the status it reached)
FINISH: Mapping[RunState, Action] = {S.DONE: A.FINISH_DONE, S.STOPPED: A.FINISH_STOPPED,
                                     S.ABORTED: A.FINISH_ABORTED, S.FAILED: A.FINISH_FAILED}


def _stays(state: RunState, *actions: Action) -> dict[Action, RunState]:
    """Requests accepted in ``state`` that leave it as it is."""
    return {a: state for a in actions}


# a live run (running, paused, stopping) can end with any status: a stop's cut-off, an estop during
# the last trial (paused, then done), a fault under policy abort, an error anywhere
_ENDS = {FINISH[s]: s for s in FINAL_STATES}

#: state -> {action -> next state}; a pair not here is refused (IllegalRequest).
TRANSITIONS: Mapping[RunState, Mapping[Action, RunState]] = {
    S.IDLE: {A.START: S.RUNNING,
             **_stays(S.IDLE, A.EMERGENCY_STOP, A.NOTE, A.VERDICT, A.ANSWER, A.READY)},
    S.RUNNING: {A.PAUSE: S.PAUSED, A.HOLD: S.PAUSED, A.STOP: S.STOPPING, **_ENDS,
                **_stays(S.RUNNING, A.ABORT_TRIAL, A.EMERGENCY_STOP, A.NOTE, A.VERDICT, A.ANSWER, A.READY)},
    S.PAUSED: {A.RESUME: S.RUNNING, A.STOP: S.STOPPING, **_ENDS,
               **_stays(S.PAUSED, A.HOLD, A.ABORT_TRIAL, A.EMERGENCY_STOP, A.NOTE, A.VERDICT, A.ANSWER, A.READY)},
    # the first stop wins: a second one is accepted and changes nothing
    S.STOPPING: {**_ENDS, **_stays(S.STOPPING, A.STOP, A.EMERGENCY_STOP, A.NOTE, A.VERDICT, A.ANSWER, A.READY)},
    # a late verdict still updates a finished trial's success; the emergency stop is always accepted
    **{s: _stays(s, A.EMERGENCY_STOP, A.VERDICT) for s in FINAL_STATES},
}

_VERB = {A.PAUSE: "pause", A.RESUME: "resume", A.STOP: "stop", A.ABORT_TRIAL: "abort the trial",
         A.EMERGENCY_STOP: "make an emergency stop", A.NOTE: "add a note", A.VERDICT: "give a verdict",
         A.ANSWER: "answer", A.READY: "mark the participant ready", A.START: "start", A.HOLD: "pause",
         **{a: f"finish as {s}" for s, a in FINISH.items()}}
_WHERE = {S.IDLE: "has not started", S.RUNNING: "is running", S.PAUSED: "is paused", S.STOPPING: "is stopping",
          S.DONE: "is done", S.STOPPED: "was stopped", S.ABORTED: "was aborted", S.FAILED: "has failed"}
_SAY = {(S.PAUSED, A.PAUSE): "is already paused", (S.RUNNING, A.RESUME): "is not paused",
        (S.RUNNING, A.START): "has already started", (S.PAUSED, A.START): "has already started",
        (S.STOPPING, A.START): "has already started"}
_HINT = {S.STOPPING: "the run ends once the current attempt is cut off",
         S.STOPPED: "a stopped run is continued with softlab resume",
         S.FAILED: "once the cause is fixed, a failed run is continued with softlab resume"}
_ENGINE = frozenset({A.START, A.HOLD, *FINISH.values()})  # the engine's own events: no hint for an operator


class IllegalRequest(SoftlabError):
    """A request (or an engine event) the run's state refuses: ``state`` and ``action`` say which."""

    def __init__(self, state: RunState, action: Action, message: str | None = None):
        self.state, self.action = state, action
        why = message or f"the run {_SAY.get((state, action), _WHERE[state])}"
        super().__init__(f"cannot {_VERB[action]}: {why}", hint=None if action in _ENGINE else _HINT.get(state))


def transition(current: RunState | str, action: Action | str) -> RunState:
    """The state ``action`` moves a run in state ``current`` to; IllegalRequest when the table refuses it."""
    state, act = RunState(current), Action(action)
    nxt = TRANSITIONS[state].get(act)
    if nxt is None:
        raise IllegalRequest(state, act)
    return nxt
