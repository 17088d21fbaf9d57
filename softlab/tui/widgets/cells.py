"""The success table: one row per (phase, cell), filling in as trials end; the current cell highlighted.

Drawn with the line API (a DataTable re-measures and re-renders far more on
every change); when there are more cells than lines, the window follows the
cell in progress.
"""

from __future__ import annotations

from rich.segment import Segment
from rich.style import Style
from textual.strip import Strip
from textual.widget import Widget

_HEAD = Style(bold=True, underline=True)
_CURRENT = Style(reverse=True)
_ODD = Style(dim=True)


def _fit(text: str, width: int) -> str:
    if width <= 0:
        return ""
    return text if len(text) <= width else text[: max(0, width - 1)] + "…"


class SuccessTable(Widget):
    """Columns: phase (left out when the run has one phase: the status panel names it), cell, ok
    (successes / judged trials), rate and done (trials ended / planned). Widths come from the content:
    the phase and cell columns are shortened only when the widget is too narrow for them."""

    DEFAULT_CSS = """
    SuccessTable { height: 1fr; padding: 0 1; }
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._rows: tuple = ()  # (phase, label, ok, rate, done, current)

    def show(self, rows) -> None:
        # ok = successes of the judged trials; trials without a verdict yet are not in the denominator
        table = tuple(
            (row.phase, row.label, f"{row.successes}/{row.judged}" if row.judged else "-",
             f"{100 * row.successes / row.judged:.0f}%" if row.judged else "-",
             f"{row.trials}/{row.planned}", row.current)
            for row in rows
        )
        if table != self._rows:  # a redraw with nothing new draws nothing
            self._rows = table
            self.refresh()

    @property
    def rows(self) -> tuple:
        return self._rows

    def _widths(self, width: int) -> tuple[int, int, int, int, int]:
        """(phase, cell, ok, rate, done) widths for a line of ``width`` characters; phase 0 = no column."""
        phases = {r[0] for r in self._rows}
        phase = max([5] + [len(r[0]) for r in self._rows]) if len(phases) > 1 else 0
        ok = max([2] + [len(r[2]) for r in self._rows])
        rate = max([4] + [len(r[3]) for r in self._rows])
        done = max([4] + [len(r[4]) for r in self._rows])
        cell_full = max([4] + [len(r[1]) for r in self._rows])
        room = width - ok - rate - done - 3 - (phase + 1 if phase else 0)
        if phase and room < cell_full:
            # too narrow: the phase gives way first (to 5 characters), then the cell
            cut = min(phase - 5, cell_full - room)
            phase -= cut
            room += cut
        return phase, max(4, room), ok, rate, done

    def _line(self, cols: tuple[str, ...], widths, style) -> Strip:
        p, c, o, r, d = widths
        text = (f"{_fit(cols[0], p):<{p}} " if p else "") + \
            f"{_fit(cols[1], c):<{c}} {cols[2]:>{o}} {cols[3]:>{r}} {cols[4]:>{d}}"
        return Strip([Segment(text, style)]).crop_extend(0, self.size.width, None)

    def render_line(self, y: int) -> Strip:
        width, height = self.size.width, self.size.height
        widths = self._widths(width)
        if y == 0:
            return self._line(("phase", "cell", "ok", "rate", "done"), widths, _HEAD)
        body = max(1, height - 1)
        current = next((i for i, r in enumerate(self._rows) if r[5]), 0)
        start = 0 if len(self._rows) <= body else min(max(0, current - body // 2), len(self._rows) - body)
        i = start + y - 1
        if i >= len(self._rows):
            return Strip.blank(width)
        row = self._rows[i]
        style = _CURRENT if row[5] else (_ODD if i % 2 else None)
        return self._line(row[:5], widths, style)
