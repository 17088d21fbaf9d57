"""The event log: notes, faults, limits, pauses, verdicts, trial ends, as they happen."""

from __future__ import annotations

from textual.widgets import Log


class EventLog(Log):
    DEFAULT_CSS = """
    EventLog { height: 1fr; min-height: 3; }
    """

    def __init__(self, **kwargs):
        super().__init__(max_lines=1000, auto_scroll=True, **kwargs)
        self._shown = 0  # lines of the model's log already written

    def sync(self, lines: list[str], total: int) -> None:
        """Write the lines the log has not shown yet; ``total`` counts every line ever added."""
        new = total - self._shown
        if new <= 0:
            return
        self.write_lines(lines[-new:])  # one batch: one layout pass however many lines arrived
        self._shown = total
