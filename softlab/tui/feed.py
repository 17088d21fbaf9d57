"""Getting documents from the engine's thread to the UI's: a queue the engine appends to, decimated by the UI.

The bus calls subscribers on the engine's thread, once per document (a 1 kHz
stream recorded one row per tick is a thousand documents a second), and
whatever a subscriber does there the engine waits for. So the subscriber
:class:`LiveFeed` gives the bus is ``deque.append`` itself: one C call, no
Python frame, no dictionary lookup (the former Python subscriber, which
decimated on the engine's thread, was a measurable share of the engine's CPU
per document in ``bench_monitor.py``). Everything
else happens on the UI thread, at its own pace: :meth:`LiveFeed.drain`
takes the queued documents, hands the non-sample ones to the model in
order, and passes each ``samples`` chunk to its stream's :class:`StreamTap`,
which keeps a strided view of the rows (decimation: a 1 kHz stream becomes
the few hundred points a terminal plot can show; a skipped one-row chunk
costs a few attribute lookups, under the UI's CPU budget, not the engine's).

Nothing wakes the UI from the engine's thread: the app polls the feed
(``LiveSource.poll_s``, 0.1 s), so a prompt or a trial's end shows within
a poll plus the redraw pacing. The queue is bounded (``max_queue``); if a
stalled UI (a suspended terminal) lets it overflow, the oldest documents are
dropped, :attr:`LiveFeed.overflowed` says so, and the source rebuilds the
trials from the store (trial documents are idempotent).

:class:`StreamTap` keeps per stream a bounded buffer of decimated rows
covering the last ``window_s`` of run-clock time.
"""

from __future__ import annotations

from collections import deque
import numpy as np


class StreamTap:
    """Decimated recent rows of one stream: every ``stride``-th row, the stride set from the stream's rate.

    The rate is measured from the first rows (streams are often recorded one
    row per control tick, so a single chunk says nothing about it); until
    then every row is kept. Written by the engine's thread only; the UI reads
    a copy of the chunk deque (``deque.copy`` runs under the GIL in one step).
    """

    CALIBRATION_ROWS = 32

    def __init__(self, name: str, window_s: float = 5.0, max_points: int = 320):
        self.name = name
        self.window_s = float(window_s)
        self.max_points = int(max_points)
        self.columns: list[str] = []
        self.stride = 1
        self._calibrated = False
        self._t_first: float | None = None
        self._skip = 0  # rows still to skip before the next kept row (keeps spacing across chunks)
        # each kept chunk is a 2-D array whose first column is t; bounded so memory stays flat
        self._chunks: deque[np.ndarray] = deque(maxlen=4 * self.max_points)
        self.index = None
        self.rows_seen = 0

    def reset(self, index=None) -> None:
        self._chunks.clear()
        self._skip = 0
        self.index = index

    def add(self, columns: list[str], data, index=None) -> None:
        if index != self.index:
            self.reset(index)
        n = len(data)
        if n == 0:
            return
        self.rows_seen += n
        if self._skip >= n and self._calibrated:
            # the common case at 1 kHz, one row per document: skipped without touching the array
            self._skip -= n
            return
        arr = data if isinstance(data, np.ndarray) else np.asarray(data, dtype=float)
        if arr.ndim != 2:
            return
        columns = list(columns)
        if columns != self.columns:
            self.columns = columns
            self._chunks.clear()
        if not self._calibrated:
            self._calibrate(arr)
        start = self._skip
        kept = arr[start :: self.stride]
        # a view, not a copy: the engine hands over chunks it no longer writes to
        self._chunks.append(kept)
        last = start + (kept.shape[0] - 1) * self.stride
        self._skip = last + self.stride - n

    def _calibrate(self, arr: np.ndarray) -> None:
        if self._t_first is None:
            self._t_first = float(arr[0, 0])
        span = float(arr[-1, 0]) - self._t_first
        if self.rows_seen >= self.CALIBRATION_ROWS and span > 0:
            rate = (self.rows_seen - 1) / span
            self.stride = max(1, int(rate * self.window_s / self.max_points))
            self._calibrated = True
            # the rows kept one by one while measuring would break the even spacing: start afresh
            self._chunks.clear()
            self._skip = 0

    def window(self) -> tuple[list[str], np.ndarray]:
        """Columns and the decimated rows of the last ``window_s`` (run clock)."""
        chunks = self._chunks.copy()
        columns = self.columns
        width = len(columns) or 1
        chunks = [c for c in chunks if c.ndim == 2 and c.shape[1] == width]
        if not chunks:
            return columns, np.empty((0, width))
        rows = np.concatenate(chunks, axis=0)
        t_end = rows[-1, 0]
        rows = rows[rows[:, 0] >= t_end - self.window_s]
        return columns, rows[-self.max_points :]


class LiveFeed:
    """A bus subscriber (:attr:`append`, C-level) and the UI-side drain that decimates sample chunks."""

    MAX_QUEUE = 1_000_000  # documents; about 40 s at the fastest engine rate measured, minutes at a rig's

    def __init__(self, window_s: float = 5.0, max_points: int = 320, max_queue: int = MAX_QUEUE):
        self.window_s = window_s
        self.max_points = max_points
        self._docs: deque[dict] = deque(maxlen=max_queue)
        #: what the bus calls on the engine's thread: deque.append, so no Python code runs there
        self.append = self._docs.append
        self.taps: dict[str, StreamTap] = {}
        self.streams_changed = False
        self.overflowed = False

    def __call__(self, doc: dict) -> None:
        """The same as :attr:`append` (for callers that hold the feed itself)."""
        self._docs.append(doc)

    def pending(self) -> int:
        """Documents waiting (the UI's poll asks before doing anything)."""
        return len(self._docs)

    def drain(self) -> list[dict]:  # UI thread
        """The queued non-sample documents, oldest first; sample chunks go to their taps on the way."""
        q = self._docs
        if len(q) == q.maxlen:
            self.overflowed = True  # the oldest were dropped: the source resynchronises from the store
        popleft = q.popleft
        taps = self.taps
        out = []
        # take only what is there now: the engine keeps appending while this runs
        for _ in range(len(q)):
            doc = popleft()
            if doc.get("type") != "samples":
                out.append(doc)
                continue
            tap = taps.get(doc.get("stream"))
            if tap is not None and tap._calibrated and tap.index == doc.get("index"):
                n = len(doc["data"])
                if tap._skip >= n:  # the common case at 1 kHz, one row per document: nothing kept
                    tap._skip -= n
                    tap.rows_seen += n
                    continue
            if tap is None:
                name = doc.get("stream")
                tap = taps[name] = StreamTap(str(name), self.window_s, self.max_points)
            tap.add(doc.get("columns") or (), doc.get("data"), doc.get("index"))
            self.streams_changed = True
        return out

    def windows(self) -> dict[str, tuple[list[str], np.ndarray]]:
        self.streams_changed = False
        return {name: tap.window() for name, tap in list(self.taps.items())}
