"""The engine's TrialContext: what a method's ``run_trial(ctx)`` gets, wired to the engine.

Everything a method does here becomes a document (samples, state, event) on
the bus and in the store; ``control_loop`` runs a simulated or a wall-clock
loop (softlab.hardware.loops); ``checkpoint`` honours pause, abort and
emergency stop; ``ask`` goes through the operator prompt mechanism.
"""

from __future__ import annotations

from typing import Any, Callable

from softlab.api import LoopStats, ParticipantState, Tick, TrialContext, TrialSpec


def trial_rng(seed: int, retry: int):
    """The trial's Generator: from its seed alone on the first try, from (seed, retry) on retries."""
    import numpy as np

    return np.random.default_rng(seed if retry == 0 else [seed, retry])


def as_rows(samples: Any, t: Any, now: float) -> tuple[list[str], Any]:
    """Samples (2-D array rows × columns, 1-D array = one row, or dict of columns) → (columns, float64 rows).

    The first column is always "t" (s): a dict's own "t" column, else ``t``,
    else the clock's current time for a single row.
    """
    import numpy as np

    if isinstance(samples, dict):
        # fast path: one row of scalars (the common per-tick call)
        scalars = (float, int, np.floating, np.integer)
        tt = samples.get("t", t)
        if (tt is None or isinstance(tt, scalars)) and all(
                isinstance(v, scalars) for v in samples.values()):
            names = [k for k in samples if k != "t"]
            row = [now if tt is None else float(tt)]
            row.extend(float(samples[k]) for k in names)
            return ["t", *names], np.array([row], dtype=float)
        names = [k for k in samples if k != "t"]
        cols = [np.atleast_1d(np.asarray(samples[k], dtype=float)) for k in names]
        if any(c.ndim != 1 for c in cols):
            raise ValueError("record(): each column of a dict must be a scalar or a 1-D array")
        n = cols[0].shape[0] if cols else (np.atleast_1d(samples["t"]).shape[0] if "t" in samples else 1)
        if any(c.shape[0] != n for c in cols):
            raise ValueError("record(): the columns have different lengths " + str({k: c.shape[0] for k, c in zip(names, cols)}))
        tt = samples.get("t", t)
        body = np.column_stack(cols) if cols else np.empty((n, 0))
    else:
        arr = np.asarray(samples, dtype=float)
        if arr.ndim == 0:
            arr = arr.reshape(1, 1)
        elif arr.ndim == 1:
            arr = arr.reshape(1, -1)
        elif arr.ndim != 2:
            raise ValueError(f"record(): samples must be 1-D or 2-D, got {arr.ndim}-D")
        n = arr.shape[0]
        names = [f"c{i}" for i in range(arr.shape[1])]
        tt = t
        body = arr
    if tt is None:
        if n != 1:
            raise ValueError(f"record(): {n} rows need their times: pass t= (s) or a 't' column")
        times = np.array([now], dtype=float)
    else:
        times = np.atleast_1d(np.asarray(tt, dtype=float))
        if times.shape[0] != n:
            raise ValueError(f"record(): {n} rows but {times.shape[0]} times")
    rows = np.empty((n, 1 + body.shape[1]), dtype=float)
    rows[:, 0] = times
    rows[:, 1:] = body
    return ["t", *names], rows


class EngineTrialContext(TrialContext):
    """TrialContext of one attempt, bound to the engine that runs it."""

    def __init__(self, engine: Any, trial: TrialSpec, participant: ParticipantState, attempt: int, retry: int):
        self._engine = engine
        self._attempt_no = attempt
        self.trial = trial
        self.participant = participant
        self.attempt = retry
        self.devices = engine.rig.devices
        self.world = engine.world
        self.clock = engine.clock
        self.rng = trial_rng(trial.seed, retry)
        self.options = engine.method.options
        self.protocol = engine.protocol
        self.streams: dict[str, list] = {}  # stream -> [(columns, rows)], for criteria and metrics
        self.faults: list[dict] = []  # "fault" events the method recorded: it handled a fault itself

    def record(self, stream: str, samples: Any, t: Any = None) -> None:
        columns, rows = as_rows(samples, t, self.clock.now())
        self.streams.setdefault(stream, []).append((columns, rows))
        self._engine.emit_samples(self.trial.index, self._attempt_no, stream, columns, rows)

    def control_loop(
        self,
        step: Callable[[Tick], Any],
        rate_hz: float,
        duration: float | None = None,
        max_ticks: int | None = None,
        on_fault: Callable[[Exception], None] | None = None,
        batch: Callable[[Tick, float], int] | None = None,
    ) -> LoopStats:
        return self._engine.control_loop(step, rate_hz, duration=duration, max_ticks=max_ticks, on_fault=on_fault,
                                         batch=batch)

    def state(self, name: str) -> None:
        self._engine.emit_state(self.trial.index, self._attempt_no, name)

    def event(self, kind: str, message: str = "", **data: Any) -> None:
        if kind == "fault":
            self.faults.append({"message": message, **data})
        self._engine.emit_event(kind, message, index=self.trial.index, attempt=self._attempt_no, **data)

    def ask(self, prompt: str, choices: list[str] | None = None, default: str | None = None) -> str:
        return self._engine.ask(prompt, choices, default, index=self.trial.index, attempt=self._attempt_no)

    def checkpoint(self) -> None:
        self._engine.checkpoint()

    def stream_arrays(self) -> dict[str, dict[str, Any]]:
        """The recorded streams as column name -> 1-D array (always with "t"), for criteria and metrics."""
        import numpy as np

        out: dict[str, dict[str, Any]] = {}
        for stream, parts in self.streams.items():
            by_cols: dict[tuple, list] = {}
            for cols, rows in parts:
                by_cols.setdefault(tuple(cols), []).append(rows)
            merged: dict[str, Any] = {}
            for cols, blocks in by_cols.items():
                block = np.concatenate(blocks, axis=0)
                for i, c in enumerate(cols):
                    merged[c] = block[:, i] if c not in merged else np.concatenate([merged[c], block[:, i]])
            out[stream] = merged
        return out
