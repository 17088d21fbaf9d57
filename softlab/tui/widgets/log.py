"""The event log: notes, faults, limits, pauses, verdicts, trial ends, newest at the bottom.

It shows the tail that fits and redraws without a layout pass (a scrolling
log re-lays out the screen on every new line, which costs the engine time);
the whole log is in the store (``softlab show`` / ``softlab export``).
"""

from __future__ import annotations

from rich.segment import Segment
from rich.style import Style
from textual.strip import Strip
from textual.widget import Widget

_KIND = {
    "fault": Style(color="red", bold=True),
    "estop": Style(color="red", bold=True, reverse=True),
    "limit": Style(color="yellow"),
    "refused": Style(color="yellow"),
    "abort": Style(color="yellow"),
}


class EventLog(Widget):
    DEFAULT_CSS = """
    EventLog { height: 1fr; min-height: 3; }
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._lines: list[tuple[str, str]] = []  # (kind, text)
        self._shown = 0  # lines ever given (the model's counter)

    def sync(self, events, total: int) -> None:
        """Take the model's recent events; redraw only when new ones arrived."""
        if total == self._shown:
            return
        self._shown = total
        self._lines = [(e.kind, e.text()) for e in list(events)[-200:]]
        self.refresh()

    @property
    def lines(self) -> list[str]:
        return [text for _, text in self._lines]

    def render_line(self, y: int) -> Strip:
        width, height = self.size.width, self.size.height
        start = max(0, len(self._lines) - height)
        i = start + y
        if i >= len(self._lines):
            return Strip.blank(width)
        kind, text = self._lines[i]
        return Strip([Segment(text, _KIND.get(kind))]).crop_extend(0, width, None)
