"""The store writer: consumes the engine's documents and makes them durable in SQLite (WAL).

Durability rules (docs/engine.md, "Crash safety"):

- ``run-start`` (run row, full schedule streamed in chunks, participants) is committed with
  ``synchronous=FULL`` before the first trial starts;
- ``trial-start`` inserts the attempt's row with status "running" at once, so
  a crash leaves a row that ``resume`` marks "cutoff";
- samples and events are buffered and flushed at least every
  ``FLUSH_INTERVAL`` seconds of wall time by a flusher thread (and whenever a
  buffer grows large); urgent events (faults, stops) are flushed at once;
- ``trial-stop`` flushes the attempt's buffers and updates its row in one
  transaction committed with ``synchronous=FULL`` before the engine goes on.

The writer is thread-safe: one connection behind a lock (``_lock``, every
transaction), and the buffers behind their own (``_buf``, held only to
append or to swap them out). The engine thread appends a row without waiting
for a flush in progress: the flusher swaps the buffers out and inserts them
while the engine goes on (SQLite releases the GIL while it writes). A
trial-stop waits for that flush's commit, then commits the rest with its
row. The lock order is ``_lock`` then ``_buf``, never the reverse.
"""

from __future__ import annotations

import itertools
import json
import sqlite3
import threading
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from softlab.store import codec
from softlab.store.guard import explain
from softlab.store.schema import _rollback, connect

FLUSH_INTERVAL = 0.25  # s of wall time; the promise is 0.5 s, half of it leaves slack
MAX_BUFFERED_ROWS = 100_000
SCHEDULE_CHUNK = 10_000  # schedule rows per executemany: bounded memory for any schedule
URGENT_EVENTS = frozenset({"fault", "estop", "abort", "stop", "pause", "resume", "watchdog", "error"})


_wall = (-1, "")  # (millisecond, its ISO text): a simulated run stamps thousands of rows per ms


def wall_now() -> str:
    """Wall-clock time for the record only (ISO 8601, UTC, ms); never used for control.

    The text is that of ``datetime.now(timezone.utc).isoformat(timespec="milliseconds")``,
    formatted once per millisecond (the field's resolution) instead of once per row.
    """
    global _wall
    ms = int(time.time() * 1000)
    cached = _wall  # one tuple, replaced whole: another thread sees a consistent pair
    if ms == cached[0]:
        return cached[1]
    text = datetime.fromtimestamp(ms / 1000, timezone.utc).isoformat(timespec="milliseconds")
    _wall = (ms, text)
    return text


def _json_default(o: Any):
    try:
        import numpy as np

        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(o, (set, tuple)):
        return list(o)
    if isinstance(o, Path):
        return str(o)
    return repr(o)


def _slow_json(value: Any) -> str:
    return json.dumps(value, default=_json_default, sort_keys=True)


def _make_json():
    """``_slow_json`` with its C encoder made once: ``json.dumps`` builds an encoder on every call.

    The text is byte for byte ``json.dumps(value, default=_json_default, sort_keys=True)``
    (checked here on a sample, else the plain call is used). The encoder's
    circular-reference markers are reused, so after any error it is rebuilt.
    """
    try:
        from json.encoder import c_make_encoder, encode_basestring_ascii
    except ImportError:  # pragma: no cover - CPython without the _json accelerator
        return _slow_json
    if c_make_encoder is None:  # pragma: no cover
        return _slow_json

    def build():
        return c_make_encoder({}, _json_default, encode_basestring_ascii, None, ": ", ", ", True, False, True)

    try:
        sample = {"b": [1, 2.5, float("nan"), None, True], "a": {"z": "é\n", "y": (1,)}, "c": Path("x")}
        if "".join(build()(sample, 0)) != _slow_json(sample):
            return _slow_json
    except Exception:  # pragma: no cover - another interpreter's _json
        return _slow_json
    enc = [build()]

    def _json(value: Any) -> str:
        if not value and type(value) is dict:
            return "{}"
        try:
            return "".join(enc[0](value, 0))
        except BaseException:
            enc[0] = build()
            raise

    return _json


_json = _make_json()


def _bool_or_none(v: Any) -> int | None:
    return None if v is None else int(bool(v))


class Store:
    """A writable store file. ``write(document)`` is the whole interface the engine needs."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._con = connect(str(self.path))
        self._lock = threading.RLock()  # the connection: every transaction
        self._buf = threading.Lock()  # the buffers below and _inflight (after _lock when both)
        self._chunks: dict[tuple, list] = {}  # (run, idx, attempt, stream, columns) -> [arrays]
        self._rows = 0
        self._events: list[tuple] = []
        self._last_flush = time.monotonic()
        self._closed = False
        self._flusher: threading.Thread | None = None
        self._stop_flusher = threading.Event()
        self._inflight: tuple | None = None  # buffers taken by a flush whose transaction has not committed
        self._run: str | None = None  # the run being written (for the hint of a write error)

    # -- flushing ------------------------------------------------------------
    def start_flusher(self) -> None:
        """Flush buffered samples and events from a background thread (at most FLUSH_INTERVAL apart)."""
        if self._flusher is not None:
            return

        def loop() -> None:
            while not self._stop_flusher.wait(FLUSH_INTERVAL):
                try:
                    self.flush()
                except Exception:  # the next trial-stop commit will surface a real problem
                    pass

        self._flusher = threading.Thread(target=loop, name="softlab-store-flusher", daemon=True)
        self._flusher.start()

    def _flush_locked(self) -> None:
        """Insert the buffered rows in the open transaction (the caller holds ``_lock``)."""
        with self._buf:
            if not self._chunks and not self._events:
                return
            chunks, self._chunks, rows_n, self._rows = self._chunks, {}, self._rows, 0
            events, self._events = self._events, []
            # until the transaction commits: a rolled-back flush (disk full ...) puts them back, nothing is lost
            self._inflight = (chunks, events, rows_n)
        import numpy as np

        rows = []
        for (run, idx, attempt, stream, columns), arrays in chunks.items():
            block = arrays[0] if len(arrays) == 1 else np.concatenate(arrays, axis=0)
            rows.append(
                (run, idx, attempt, stream, _json(list(columns)), int(block.shape[0]), codec.CODEC,
                 codec.encode(block), float(block[0, 0]), float(block[-1, 0]))
            )
        if rows:
            self._con.executemany(
                "INSERT INTO chunks(run, idx, attempt, stream, columns, nrows, codec, data, t0, t1) "
                "VALUES (?,?,?,?,?,?,?,?,?,?)",
                rows,
            )
        if events:
            self._con.executemany(
                "INSERT INTO events(run, idx, attempt, t, wall, kind, message, data) VALUES (?,?,?,?,?,?,?,?)",
                events,
            )
        self._last_flush = time.monotonic()

    def _rolled_back(self) -> None:
        """The transaction failed: roll back (if SQLite has not already) and keep its buffered rows."""
        _rollback(self._con)
        with self._buf:
            if self._inflight is not None:
                chunks, events, n = self._inflight
                for key, arrays in self._chunks.items():  # rows buffered since: after the taken ones
                    chunks.setdefault(key, []).extend(arrays)
                self._chunks, self._events, self._rows = chunks, events + self._events, n + self._rows
                self._inflight = None

    def flush(self) -> None:
        """Write buffered samples and events (synchronous=NORMAL: survives a process crash)."""
        with self._lock:
            if self._closed or (not self._chunks and not self._events):  # a racing append: the next flush
                return
            try:
                self._con.execute("BEGIN IMMEDIATE")
                self._flush_locked()
                self._con.execute("COMMIT")
                self._inflight = None
            except sqlite3.Error as exc:
                self._rolled_back()
                raise self._explain(exc, "record buffered samples and events") from None
            except BaseException:
                self._rolled_back()
                raise

    def _commit_full(self, fn) -> None:
        """Run fn inside one transaction committed with synchronous=FULL (fsync before returning)."""
        with self._lock:
            self._con.execute("PRAGMA synchronous=FULL")
            try:
                self._con.execute("BEGIN IMMEDIATE")
                try:
                    self._flush_locked()
                    fn()
                    self._con.execute("COMMIT")
                    self._inflight = None
                except BaseException:
                    self._rolled_back()
                    raise
            finally:
                self._con.execute("PRAGMA synchronous=NORMAL")

    def _explain(self, exc: sqlite3.Error, doing: str, run: str | None = None):
        """An SQLite error while writing as one clear StoreError; a full disk says how to go on."""
        run = run or self._run
        hint = "free space on the store's disk, then run it again (nothing of this run was stored)"
        if run is not None:
            hint = (f"free space on the store's disk, then `softlab resume {run}`: every trial committed "
                    "before is kept")
        return explain(exc, self.path, doing, hint=hint)

    # -- documents -----------------------------------------------------------
    def write(self, d: dict) -> None:
        kind = d["type"]
        try:
            if kind == "event":  # the per-tick kinds first: no name building on the hot path
                self._on_event(d)
            elif kind == "samples":
                self._on_samples(d)
            else:
                getattr(self, "_on_" + kind.replace("-", "_"))(d)
        except sqlite3.Error as exc:
            run = d.get("run")
            what = {"run-start": "the start", "run-stop": "the end", "trial-start": "the start",
                    "trial-stop": "the result", "samples": "samples", "event": "an event", "state": "a state"}
            trial = f" of trial {d['index']} (attempt {d.get('attempt', 0)})" if d.get("index") is not None else ""
            doing = f"record {what.get(kind, kind)}{trial} of run {run}"
            if kind == "run-start" and not d.get("resumed"):
                run = None  # nothing of it is stored (one transaction): the hint is to run it again
            raise self._explain(exc, doing, run) from None
        if kind == "run-start":
            self._run = d.get("run")

    def _on_run_start(self, d: dict) -> None:
        run = d["run"]

        def fn() -> None:
            exists = self._con.execute("SELECT 1 FROM runs WHERE id=?", (run,)).fetchone()
            if exists and not d.get("resumed"):
                from softlab.errors import SoftlabError

                raise SoftlabError(f"a run with id {run} is already in {self.path}")
            if exists:  # a resumed run: the schedule is already there
                self._con.execute(
                    "UPDATE runs SET status='running', reason='', wall_stop=NULL WHERE id=?", (run,)
                )
                return
            schedule = d["schedule"]
            self._con.execute(
                "INSERT INTO runs(id, protocol_name, protocol_path, protocol_text, protocol_hash, rig_path, rig_text, "
                "versions, backend, seed, status, codes, wall_start, n_trials) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
                (run, d["protocol_name"], d.get("protocol_path"), d["protocol_text"], d["protocol_hash"],
                 d.get("rig_path"), d.get("rig_text"), _json(d.get("versions", {})), d["backend"], int(d["seed"]),
                 "running",
                 _json(d.get("codes", {})), d.get("wall_time") or wall_now(), len(schedule)),
            )
            # streamed in chunks inside this one transaction: the schedule may be 10^6 trials computed on
            # demand (softlab.protocol.trials), never a list of them
            rows = (
                (run, s["index"], s["phase"], s["participant"], s.get("participant_index", 0),
                 s.get("repetition", 0), int(bool(s.get("optional", False))), int(s["seed"]),
                 _json(s.get("levels", {})), _json(s.get("codes", {})))
                for s in schedule
            )
            while True:
                chunk = list(itertools.islice(rows, SCHEDULE_CHUNK))
                if not chunk:
                    break
                self._con.executemany(
                    "INSERT INTO schedule(run, idx, phase, participant, participant_index, repetition, optional, "
                    "seed, levels, codes) VALUES (?,?,?,?,?,?,?,?,?,?)",
                    chunk,
                )
            kinds = d.get("participant_kind", "virtual")
            self._con.executemany(
                "INSERT INTO participants(run, id, idx, kind) VALUES (?,?,?,?)",
                [(run, p, i, kinds) for i, p in enumerate(d.get("participants", []))],
            )

        self._commit_full(fn)

    def _on_trial_start(self, d: dict) -> None:
        with self._lock:
            self._con.execute(
                "INSERT INTO trials(run, idx, attempt, retry, status, t_start, wall_start) "
                "VALUES (?,?,?,?,?,?,?)",
                (d["run"], d["index"], d["attempt"], d.get("retry", 0), "running", d["t"], wall_now()),
            )

    def _on_state(self, d: dict) -> None:
        self._on_event(
            {"run": d["run"], "index": d.get("index"), "attempt": d.get("attempt"), "t": d["t"],
             "kind": "state", "message": d["state"], "data": {}}
        )

    def _on_event(self, d: dict) -> None:
        kind = d["kind"]
        row = (d["run"], d.get("index"), d.get("attempt"), float(d["t"]), wall_now(), kind,
               d.get("message", ""), _json(d.get("data", {})))
        with self._buf:
            self._events.append(row)
        if kind in URGENT_EVENTS:
            self.flush()

    def _on_samples(self, d: dict) -> None:
        key = (d["run"], d["index"], d["attempt"], d["stream"], tuple(d["columns"]))
        data = d["data"]
        with self._buf:
            self._chunks.setdefault(key, []).append(data)
            self._rows += data.shape[0]
            full = self._rows >= MAX_BUFFERED_ROWS
        if full:
            self.flush()

    def _on_trial_stop(self, d: dict) -> None:
        def fn() -> None:
            cur = self._con.execute(
                "UPDATE trials SET status=?, success=?, outcome=?, metrics=?, notes=?, data=?, t_stop=?, "
                "wall_stop=?, cutoff=?, final=? WHERE run=? AND idx=? AND attempt=?",
                (d["status"], _bool_or_none(d.get("success")), d.get("outcome", "") or "",
                 _json(d.get("metrics", {})), d.get("notes", "") or "", _json(d.get("data", {})), d["t"],
                 wall_now(), int(d["status"] == "cutoff"), int(bool(d.get("final", True))), d["run"],
                 d["index"], d["attempt"]),
            )
            if cur.rowcount == 0:  # skipped trials never started
                self._con.execute(
                    "INSERT INTO trials(run, idx, attempt, retry, status, success, outcome, metrics, notes, "
                    "data, t_start, t_stop, wall_start, wall_stop, cutoff, final) "
                    "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
                    (d["run"], d["index"], d["attempt"], d.get("retry", 0), d["status"],
                     _bool_or_none(d.get("success")), d.get("outcome", "") or "", _json(d.get("metrics", {})),
                     d.get("notes", "") or "", _json(d.get("data", {})), d["t"], d["t"], wall_now(), wall_now(),
                     int(d["status"] == "cutoff"), int(bool(d.get("final", True)))),
                )

        self._commit_full(fn)

    def _on_run_stop(self, d: dict) -> None:
        def fn() -> None:
            self._con.execute(
                "UPDATE runs SET status=?, reason=?, wall_stop=? WHERE id=?",
                (d["status"], d.get("reason", ""), wall_now(), d["run"]),
            )

        self._commit_full(fn)

    # -- maintenance ---------------------------------------------------------
    def mark_cutoff(self, run: str) -> int:
        """Mark attempts left "running" by a crash as cut off; returns how many."""

        def fn() -> None:
            cur = self._con.execute(
                "UPDATE trials SET status='cutoff', cutoff=1, final=0 WHERE run=? AND status='running'", (run,)
            )
            self._marked = cur.rowcount

        self._marked = 0
        try:
            self._commit_full(fn)
        except sqlite3.Error as exc:
            raise self._explain(exc, f"mark run {run}'s interrupted attempts as cut off", run) from None
        return self._marked

    def set_success(self, run: str, index: int, success: bool | None) -> None:
        """An operator's late verdict on a finished trial (its final attempt)."""

        def fn() -> None:
            self._con.execute(
                "UPDATE trials SET success=? WHERE run=? AND idx=? AND final=1", (_bool_or_none(success), run, index)
            )

        try:
            self._commit_full(fn)
        except sqlite3.Error as exc:
            raise self._explain(exc, f"record the verdict on trial {index} of run {run}", run) from None

    def close(self) -> None:
        self._stop_flusher.set()
        if self._flusher is not None:
            self._flusher.join(timeout=2)
        with self._lock:
            if self._closed:
                return
            try:
                self.flush()
            finally:
                self._closed = True
                self._con.close()


def keep_summary(path: str | Path, run_id: str, key: str, body: str) -> None:
    """Write (or replace) a run's kept `show` document in the derived table ``summaries``, created on first use."""
    from datetime import datetime, timezone

    from softlab.store.schema import connect

    con = connect(str(path))
    try:
        con.execute("BEGIN IMMEDIATE")
        con.execute("CREATE TABLE IF NOT EXISTS summaries (run TEXT PRIMARY KEY, key TEXT NOT NULL, "
                    "body TEXT NOT NULL, created TEXT NOT NULL)")
        con.execute("INSERT OR REPLACE INTO summaries (run, key, body, created) VALUES (?, ?, ?, ?)",
                    (run_id, key, body, datetime.now(timezone.utc).isoformat()))
        con.execute("COMMIT")
    finally:
        if con.in_transaction:
            con.execute("ROLLBACK")
        con.close()
