"""Getting documents from the engine's thread to the UI's: a bus subscriber that decimates and coalesces.

The bus calls subscribers on the engine's thread, so :class:`LiveFeed` does
O(1) work per document there: it appends non-sample documents to a deque and,
for a ``samples`` chunk, keeps a strided view of its rows (decimation in the
subscriber: a 1 kHz stream becomes the few hundred points a terminal plot
can show; a skipped one-row chunk costs a few dictionary lookups). Samples
never wake the UI (plots follow its redraws); other documents wake it at
most once per drain: the first one after a drain calls ``wake`` (the app posts itself a message, which Textual makes
thread-safe); documents that arrive before the UI drains ride on that one
wake-up. The UI drains at its own pace (the app caps it at ~15 Hz), so a
fast engine never floods the UI's queue and a slow UI never blocks the engine.

:class:`StreamTap` keeps per stream a bounded buffer of decimated rows
covering the last ``window_s`` of run-clock time.
"""

from __future__ import annotations

from collections import deque
from typing import Callable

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
    """A bus subscriber: queues documents for the UI thread and decimates sample chunks."""

    def __init__(self, wake: Callable[[], None] | None = None, window_s: float = 5.0, max_points: int = 320):
        self.wake = wake
        self.window_s = window_s
        self.max_points = max_points
        self._docs: deque[dict] = deque()
        self.taps: dict[str, StreamTap] = {}
        self._woken = False
        self.streams_changed = False

    def __call__(self, doc: dict) -> None:  # engine thread: keep it to a few dict lookups
        if doc.get("type") == "samples":
            tap = self.taps.get(doc.get("stream"))
            if tap is not None and tap._calibrated and tap.index == doc.get("index"):
                n = len(doc["data"])
                if tap._skip >= n:  # the common case at 1 kHz, one row per document: nothing kept
                    tap._skip -= n
                    tap.rows_seen += n
                    return
            if tap is None:
                name = doc.get("stream")
                tap = self.taps[name] = StreamTap(str(name), self.window_s, self.max_points)
            tap.add(doc.get("columns") or (), doc.get("data"), doc.get("index"))
            # kept rows do not wake the UI: plots follow its own redraws (documents and its poll)
            self.streams_changed = True
            return
        self._docs.append(doc)
        if not self._woken:
            self._woken = True
            if self.wake is not None:
                self.wake()

    def drain(self) -> list[dict]:  # UI thread
        """Every queued document, oldest first. Re-arms the wake-up first, so none is stranded."""
        self._woken = False
        out = []
        while True:
            try:
                out.append(self._docs.popleft())
            except IndexError:
                return out

    def windows(self) -> dict[str, tuple[list[str], np.ndarray]]:
        self.streams_changed = False
        return {name: tap.window() for name, tap in list(self.taps.items())}
