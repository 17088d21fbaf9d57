"""Documents: the small dicts the engine emits; the store and the bus consume the same ones.

Every document has ``type`` (one of DOC_TYPES), ``run`` (the run id) and
``t`` (run clock time, s). Per type:

- ``run-start``: protocol_name, protocol_text, protocol_hash, versions (package -> version),
  backend, seed, schedule (a read-only Sequence of TrialSpec dicts computed on demand,
  softlab.protocol.trials.TrialDicts: take len, index it or iterate it, never copy it into a list;
  ``cell_summary()`` gives planned trials per cell), participants (list of pseudonymous ids),
  wall_time (ISO 8601, for the record only)
- ``trial-start``: index, attempt, spec (TrialSpec dict)
- ``state``: index, state (the method's state-machine state, e.g. "approach")
- ``event``: index (or None), kind ("note", "fault", "limit", "pause", "resume", "abort",
  "estop", "verdict", "answer", "prompt", "gate", ...), message, data (JSON-able dict)
- ``samples``: index, attempt, stream, columns (list of names, first is "t"), data (2-D float array)
- ``trial-stop``: index, attempt, status (a softlab.states.TrialStatus: "done", "failed", "aborted",
  "cutoff", "skipped"), success (bool or None), outcome, metrics (name -> float), notes, data
- ``run-stop``: status (one of softlab.states.FINAL_STATES: "done", "stopped", "aborted", "failed"), reason

The statuses come from softlab.states, the one place that defines a run's
states: a run-stop's status is the final state the engine's run reached, and
the store's ``runs.status`` is "running" until that document arrives.
"""

from __future__ import annotations

from typing import Any

from softlab.states import FINAL_STATES, RunState, TrialStatus

DOC_TYPES = ("run-start", "trial-start", "state", "event", "samples", "trial-stop", "run-stop")
TRIAL_STATUSES = tuple(s.value for s in TrialStatus)
#: a run-stop document's status: the run's final states, in the order RunState lists them
RUN_STOP_STATUSES = tuple(s.value for s in RunState if s in FINAL_STATES)
#: what the store's runs.status holds: "running" while the run goes on, then its run-stop status
RUN_STATUSES = (RunState.RUNNING.value, *RUN_STOP_STATUSES)
_STATUS = {"trial-stop": frozenset(TRIAL_STATUSES), "run-stop": frozenset(RUN_STOP_STATUSES)}


def doc(type_: str, run: str, t: float, **fields: Any) -> dict:
    """Make a document, checking its type (and a trial-stop's or run-stop's status); statuses are plain strings."""
    if type_ not in DOC_TYPES:
        raise ValueError(f"unknown document type {type_!r}")
    allowed = _STATUS.get(type_)
    if allowed is not None:
        if fields.get("status") not in allowed:
            raise ValueError(f"{type_} status {fields.get('status')!r} is not one of {sorted(allowed)}")
        fields["status"] = str(fields["status"])  # a RunState / TrialStatus is stored as its string
    return {"type": type_, "run": run, "t": float(t), **fields}


def jsonable(x: Any) -> Any:
    """Arrays (anything with ``tolist``), tuples and dicts with any keys as plain JSON-able values."""
    if hasattr(x, "tolist"):
        return x.tolist()
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    return x
