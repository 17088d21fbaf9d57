"""Where the monitor's documents come from: the live bus (with control) or the store (read-only).

Both sources give the app the same three things: ``drain()`` (new documents,
oldest first), ``windows()`` (decimated recent rows per stream) and
``control`` (an EngineControl, or None when read-only). No textual here.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable

from softlab.tui.feed import LiveFeed
from softlab.states import FINAL_STATES


def _protocol_of(loaded: Any) -> Any:
    """The validated Protocol inside a LoadedProtocol (or the object itself)."""
    return getattr(loaded, "protocol", None) or loaded


class LiveSource:
    """Documents from a running engine's bus; controls go to its handle."""

    live = True
    #: how often the app polls the feed: nothing wakes it from the engine's thread (see softlab.tui.feed)
    poll_s = 0.1

    def __init__(self, handle: Any, window_s: float = 5.0, max_points: int = 320):
        self.handle = handle
        self.control = handle
        self.feed = LiveFeed(window_s=window_s, max_points=max_points)
        # subscribe at once: the engine is already running in its own thread
        self._unsubscribe: Callable[[], None] = handle.bus.subscribe(self.feed.append)

    def prime(self, model) -> None:
        """What the handle knows before any document arrives: run id, protocol, schedule."""
        model.run_id = str(getattr(self.handle, "run_id", "") or "")
        loaded = getattr(self.handle, "loaded", None)
        if loaded is not None:
            model.set_protocol(_protocol_of(loaded))
        schedule = getattr(self.handle, "schedule", None)
        if schedule is not None:
            model.set_schedule(getattr(schedule, "trials", schedule))
        state = getattr(self.handle, "state", None)
        if isinstance(state, str) and state:
            model.status = state
        # the engine started before this subscriber: take what it already recorded
        self._backfill(model)
        pending = getattr(self.handle, "pending", None)
        if callable(pending):
            try:
                model.apply_all(pending())  # prompts, questionnaires, verdicts already waiting
            except Exception:
                pass

    def _backfill(self, model) -> None:
        """Trials finished before the monitor attached, read from the store (trial documents are idempotent)."""
        if model.run_id:
            model.apply_all(self._stored_trial_docs(model.run_id))

    def _stored_trial_docs(self, run_id: str) -> list[dict]:
        path = getattr(self.handle, "store_path", None)
        if not path or not run_id:
            return []
        try:
            from softlab.store.read import read_store

            with read_store(path) as reader:
                src = StoreSource(run_id, reader=reader)
                docs = src._trial_docs(src._trial_rows())
        except Exception:  # nothing stored yet, or no store module: the bus brings the rest
            return []
        return sorted(docs, key=lambda d: d["t"])

    def pending(self) -> int:
        return self.feed.pending()

    def drain(self) -> list[dict]:
        docs = self.feed.drain()
        if self.feed.overflowed:  # a stalled UI let the queue drop documents: the store has the trials
            self.feed.overflowed = False
            run_id = str(getattr(self.handle, "run_id", "") or "")
            docs = self._stored_trial_docs(run_id) + docs
        return docs

    @property
    def streams_changed(self) -> bool:
        return self.feed.streams_changed

    def windows(self) -> dict:
        return self.feed.windows()

    def run_over(self) -> bool:
        return str(getattr(self.handle, "state", "")) in FINAL_STATES

    def close(self) -> None:
        self._unsubscribe()


def _epoch(stamp: Any) -> float | None:
    """Epoch seconds of a store timestamp (ISO 8601), or None: the monitor's ETA paces on wall time."""
    if not isinstance(stamp, str) or not stamp:
        return None
    from datetime import datetime, timezone

    try:
        when = datetime.fromisoformat(stamp)
    except ValueError:
        return None
    if when.tzinfo is None:
        when = when.replace(tzinfo=timezone.utc)
    return when.timestamp()


def _clean(value: Any) -> Any:
    """pandas/numpy scalars and NaN as plain Python values."""
    if value is None:
        return None
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        try:
            value = value.item()
        except Exception:
            pass
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


class StoreSource:
    """Documents rebuilt from the store by polling, for a running or a finished run.

    Read-only, unless ``control`` is given: a client of the run's control
    socket (softlab.engine.control.ControlClient), through which the keys of
    ``softlab monitor`` in a second terminal reach the running engine.
    """

    live = False

    def __init__(self, run_id: str, store_path: str | Path | None = None, reader: Any = None, max_points: int = 320,
                 control: Any = None):
        self.control = control
        if reader is None:
            from softlab.store.read import read_store

            reader = read_store(store_path)
        self.reader = reader
        self.run_id = run_id
        self.max_points = max_points
        self._after = 0
        self._seen_trials: dict[tuple, tuple] = {}
        self._started = False
        self._final = False
        self._streams: list[str] = []
        self._pending: list[dict] = []
        self.streams_changed = False
        self.run: dict = {}

    def prime(self, model) -> None:
        self.poll()
        model.run_id = self.run_id

    def poll(self) -> None:
        """Read what is new in the store into the pending documents."""
        if self._final:
            return
        # the schedule once, for the run-start document: not 10^6 rows at every poll
        run = self.reader.run(self.run_id, schedule=not self._started)
        self.run = dict(run)
        docs = self._pending
        if not self._started:
            self._started = True
            docs.append(
                {
                    "type": "run-start",
                    "run": self.run_id,
                    "t": 0.0,
                    "protocol_name": run.get("protocol_name", ""),
                    "protocol_text": run.get("protocol_text", ""),
                    "backend": run.get("backend", ""),
                    "seed": run.get("seed"),
                    "schedule": run.get("schedule") or [],
                    **({"wall": _epoch(run.get("started"))} if _epoch(run.get("started")) is not None else {}),
                }
            )
            self._streams = self._stream_names(run)
        trials = self._trial_rows()
        batch = self._trial_docs(trials)
        for ev in self.reader.events(self.run_id, after_id=self._after):
            self._after = max(self._after, int(ev.get("id", self._after)))
            batch.append(self._event_doc(ev))
        # one poll may cover many trials: interleave trials and events by run-clock time, as they happened
        batch.sort(key=lambda d: (d["t"], 0 if d["type"] == "trial-start" else 1))
        docs.extend(batch)
        if not self._streams or len(batch):
            self._streams = self._stream_names(run) or self._streams
        if self._streams:
            self.streams_changed = True
        status = str(run.get("status") or "")
        if status in FINAL_STATES:
            self._final = True
            stop = {"type": "run-stop", "run": self.run_id, "t": self._t_last(trials), "status": status,
                    "reason": run.get("reason") or ""}
            if _epoch(run.get("ended")) is not None:
                stop["wall"] = _epoch(run.get("ended"))  # a finished run's elapsed time ends when it did
            docs.append(stop)

    def _stream_names(self, run: dict) -> list[str]:
        names = list(run.get("streams") or [])
        if not names and hasattr(self.reader, "streams"):
            try:
                names = list(self.reader.streams(self.run_id))
            except Exception:
                names = []
        if not names and run.get("protocol_text"):
            try:
                import yaml

                names = list((yaml.safe_load(run["protocol_text"]) or {}).get("streams") or {})
            except Exception:
                names = []
        return [str(n) for n in names]

    def _trial_rows(self) -> list[dict]:
        """One dict per attempt; without pandas where the reader offers it (start-up stays light)."""
        rows_fn = getattr(self.reader, "trial_rows", None)
        if callable(rows_fn):
            return rows_fn(self.run_id)
        frame = self.reader.trials(self.run_id)
        return frame.to_dict("records") if hasattr(frame, "to_dict") else list(frame)

    @staticmethod
    def _t_last(trials: list[dict]) -> float:
        stops = [float(t) for t in (_clean(r.get("t_stop")) for r in trials) if t is not None]
        return max(stops, default=0.0)

    def _trial_docs(self, trials) -> list[dict]:
        out = []
        for row in trials or []:
            row = {k: _clean(v) for k, v in row.items()}
            index = int(row.get("index", 0))
            attempt = int(row.get("attempt") or 0)
            status = str(row.get("status") or "")
            key = (index, attempt)
            sig = (status, row.get("success"))
            if self._seen_trials.get(key) == sig:
                continue
            self._seen_trials[key] = sig
            levels = {k[len("level."):]: v for k, v in row.items() if k.startswith("level.") and v is not None}
            levels = levels or dict(row.get("levels") or {})
            codes = {k[len("code."):]: v for k, v in row.items() if k.startswith("code.") and v is not None}
            codes = codes or row.get("codes") or {}
            if isinstance(codes, str):
                import json

                try:
                    codes = json.loads(codes)
                except ValueError:
                    codes = {}
            spec = {"index": index, "phase": row.get("phase", ""), "participant": row.get("participant", ""),
                    "levels": levels, "codes": codes}
            t0 = row.get("t_start") or 0.0
            start = {"type": "trial-start", "run": self.run_id, "t": float(t0), "index": index,
                     "attempt": attempt, "spec": spec}
            if _epoch(row.get("wall_start")) is not None:
                start["wall"] = _epoch(row.get("wall_start"))
            out.append(start)
            if status and status not in ("running", "pending"):
                cut = bool(row.get("cutoff")) and status == "cutoff"
                out.append({"type": "trial-stop", "run": self.run_id, "t": float(row.get("t_stop") or t0),
                            "index": index, "attempt": attempt, "status": "cutoff" if cut else status,
                            "success": row.get("success"), "outcome": row.get("outcome") or "",
                            "final": bool(row.get("final", True)),
                            "metrics": {k[2:]: v for k, v in row.items() if k.startswith("m.")}
                            or dict(row.get("metrics") or {})})
                if _epoch(row.get("wall_stop")) is not None:
                    out[-1]["wall"] = _epoch(row.get("wall_stop"))
        return out

    def _event_doc(self, ev: dict) -> dict:
        data = ev.get("data") or {}
        if isinstance(data, str):
            import json

            try:
                data = json.loads(data)
            except ValueError:
                data = {}
        wall = {"wall": _epoch(ev.get("wall"))} if _epoch(ev.get("wall")) is not None else {}
        if ev.get("kind") == "state":  # the store keeps state documents as events
            return {"type": "state", "run": self.run_id, "t": float(ev.get("t") or 0.0), "index": ev.get("index"),
                    "state": ev.get("message") or "", **wall}
        return {"type": "event", "run": self.run_id, "t": float(ev.get("t") or 0.0), "index": ev.get("index"),
                "kind": ev.get("kind", ""), "message": ev.get("message") or "", "data": data, **wall}

    def drain(self) -> list[dict]:
        self.poll()
        out, self._pending = self._pending, []
        return out

    def windows(self) -> dict:
        self.streams_changed = False
        out = {}
        for name in self._streams:
            try:
                frame = self.reader.latest_samples(self.run_id, name, max_rows=2000)
            except Exception:  # a stream with no samples yet
                continue
            if hasattr(frame, "columns") and "index" in frame.columns and len(frame):
                # the plot follows the latest trial, as the live view does
                frame = frame[frame["index"] == frame["index"].iloc[-1]]
                frame = frame.drop(columns=[c for c in ("index", "attempt") if c in frame.columns])
            columns, rows = _as_rows(frame)
            if rows is None or len(rows) == 0:
                continue
            stride = max(1, len(rows) // self.max_points)
            out[name] = (columns, rows[::stride])
        return out

    def run_over(self) -> bool:
        return self._final

    def close(self) -> None:
        for part in (self.control, self.reader):
            close = getattr(part, "close", None)
            if callable(close):
                close()


def _as_rows(frame: Any):
    """A (columns, 2-D float array) pair from a DataFrame or an array whose first column is t."""
    import numpy as np

    if frame is None:
        return [], None
    if hasattr(frame, "columns") and hasattr(frame, "to_numpy"):
        cols = [str(c) for c in frame.columns]
        if "t" in cols and cols[0] != "t":
            cols = ["t"] + [c for c in cols if c != "t"]
            frame = frame[cols]
        numeric = [c for c in cols if c == "t" or np.issubdtype(frame[c].dtype, np.number)]
        return numeric, frame[numeric].to_numpy(dtype=float)
    arr = np.asarray(frame, dtype=float)
    if arr.ndim != 2:
        return [], None
    return ["t"] + [f"c{i}" for i in range(1, arr.shape[1])], arr
