"""The bus: fans the engine's documents out to observers (TUI, progress lines, plugin hooks).

Subscribers are called on the engine's thread, in order, and must be quick:
a UI posts the document to its own event loop (Textual's ``call_from_thread``
or ``post_message``) and returns. A subscriber that raises is dropped from the
fan-out with an error event instead of stopping the run.
"""

from __future__ import annotations

import threading
from typing import Callable

Subscriber = Callable[[dict], None]


class Bus:
    def __init__(self) -> None:
        # copy-on-write: publish (once per document, on the hot path) reads the tuple without locking;
        # the rare subscribe/unsubscribe replace it whole under the lock
        self._subs: tuple[Subscriber, ...] = ()
        self._lock = threading.Lock()
        self.errors: list[str] = []

    def subscribe(self, fn: Subscriber) -> Callable[[], None]:
        """Add a subscriber; returns a function that removes it."""
        with self._lock:
            self._subs = (*self._subs, fn)

        def unsubscribe() -> None:
            self._remove(fn)

        return unsubscribe

    def _remove(self, fn: Subscriber) -> None:
        with self._lock:
            subs = list(self._subs)
            if fn in subs:
                subs.remove(fn)
                self._subs = tuple(subs)

    def publish(self, document: dict) -> None:
        for fn in self._subs:
            try:
                fn(document)
            except Exception as exc:  # a broken observer must not stop a run
                self.errors.append(f"{getattr(fn, '__qualname__', fn)}: {type(exc).__name__}: {exc}")
                self._remove(fn)
