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
- ``trial-stop``: index, attempt, status ("done", "failed", "aborted", "cutoff", "skipped"),
  success (bool or None), outcome, metrics (name -> float), notes, data
- ``run-stop``: status ("done", "stopped", "aborted", "failed"), reason
"""

from __future__ import annotations

from typing import Any

DOC_TYPES = ("run-start", "trial-start", "state", "event", "samples", "trial-stop", "run-stop")
TRIAL_STATUSES = ("done", "failed", "aborted", "cutoff", "skipped")
RUN_STATUSES = ("running", "paused", "done", "stopped", "aborted", "failed")


def doc(type_: str, run: str, t: float, **fields: Any) -> dict:
    """Make a document, checking its type."""
    if type_ not in DOC_TYPES:
        raise ValueError(f"unknown document type {type_!r}")
    return {"type": type_, "run": run, "t": float(t), **fields}
