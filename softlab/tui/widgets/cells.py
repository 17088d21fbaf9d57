"""The success table: one row per (phase, cell), filling in as trials end; the current cell highlighted.

Columns: cell, ok (successes / judged trials), rate (coloured: green from
``GOOD``, yellow from ``FAIR``, red below), its Wilson 95 % interval (the one
``softlab results`` prints, from ``softlab.analysis.tables``) and done (trials
ended / planned). Nothing is ever cut: a run with several phases gets a
heading line per phase instead of a phase column, and a cell label too long
for its column wraps (after its commas, spaces and "=" first) onto more lines.

Drawn with the line API (a DataTable re-measures and re-renders far more on
every change); when the table has more lines than the widget, the window
follows the cell in progress.
"""

from __future__ import annotations

import re

from rich.segment import Segment
from rich.style import Style
from textual.strip import Strip
from textual.widget import Widget

from softlab.analysis.tables import wilson_interval

GOOD = 0.8  # a success rate from here is green
FAIR = 0.5  # from here yellow, below red
HEADERS = ("cell", "ok", "rate", "95% CI", "done")
_HEAD = Style(bold=True, underline=True)
_PHASE = Style(bold=True, color="#61afef")
_CURRENT = Style(reverse=True)
_ODD = Style(dim=True)
_RATE = {"good": Style(color="#98c379", bold=True), "fair": Style(color="#e5c07b", bold=True),
         "poor": Style(color="#e06c75", bold=True)}


def rate_class(rate: float | None) -> str | None:
    """"good", "fair" or "poor" for a success rate (None: nothing judged yet)."""
    if rate is None:
        return None
    return "good" if rate >= GOOD else "fair" if rate >= FAIR else "poor"


def interval_text(successes: int, judged: int) -> str:
    """The Wilson 95 % interval in whole percent, e.g. "45–80" ("-" before any verdict)."""
    if not judged:
        return "-"
    lo, hi = wilson_interval(successes, judged)
    return f"{100 * lo:.0f}–{100 * hi:.0f}"


def wrap(text: str, width: int) -> list[str]:
    """``text`` on lines of at most ``width`` characters, broken after commas, spaces and "=" where it can,
    inside a word only when one word is longer than a line. Every character is kept (spaces at a break
    are dropped)."""
    width = max(1, width)
    if len(text) <= width:
        return [text]
    lines: list[str] = []
    line = ""
    for token in re.findall(r"[^,= ]*[,= ]?", text):
        if not token:
            continue
        if len(line) + len(token.rstrip(" ")) <= width:
            line += token
            continue
        if line:
            lines.append(line.rstrip(" "))
        line = token
        while len(line.rstrip(" ")) > width:
            lines.append(line[:width])
            line = line[width:]
    if line.rstrip(" "):
        lines.append(line.rstrip(" "))
    return lines or [""]


class SuccessTable(Widget):
    """The success table (see the module's docstring); ``rows`` are (phase, cell, ok, rate, interval,
    done, current, rate class) tuples, as shown."""

    DEFAULT_CSS = """
    SuccessTable { height: 1fr; padding: 0 1; }
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._rows: tuple = ()
        self._layout_for = None
        self._lines: list[tuple] = []  # (kind, payload): "phase" name | "row" (row index, cell text, first line)

    def show(self, rows) -> None:
        # ok = successes of the judged trials; trials without a verdict yet are not in the denominator
        table = tuple(
            (row.phase, row.label, f"{row.successes}/{row.judged}" if row.judged else "-",
             f"{100 * row.successes / row.judged:.0f}%" if row.judged else "-",
             interval_text(row.successes, row.judged), f"{row.trials}/{row.planned}", row.current,
             rate_class(row.successes / row.judged if row.judged else None))
            for row in rows
        )
        if table != self._rows:  # a redraw with nothing new draws nothing
            self._rows = table
            self._layout_for = None
            self.refresh()

    @property
    def rows(self) -> tuple:
        return self._rows

    def _widths(self, width: int) -> tuple[int, int, int, int, int]:
        """(cell, ok, rate, interval, done) widths for a line of ``width`` characters: each number column
        as wide as its header or its widest value, the cell column as wide as its longest label where
        there is room, else the rest (never under 4; longer labels wrap)."""
        key = (width, self._rows)
        if getattr(self, "_widths_for", None) == key:
            return self._widths_cached  # asked once per line drawn: computed once per table and width
        cols = [max([len(HEADERS[k])] + [len(r[k + 1]) for r in self._rows]) for k in range(1, 5)]
        longest = max([len(HEADERS[0])] + [len(r[1]) for r in self._rows])
        self._widths_cached = (max(4, min(longest, width - sum(cols) - 4)), *cols)
        self._widths_for = key
        return self._widths_cached

    def lines(self, width: int) -> list[tuple]:
        """The table as display lines for ``width`` characters, below the header."""
        key = (width, self._rows)
        if self._layout_for == key:
            return self._lines
        cell_w = self._widths(width)[0]
        several = len({r[0] for r in self._rows}) > 1
        out: list[tuple] = []
        phase = None
        for i, row in enumerate(self._rows):
            if several and row[0] != phase:
                out.extend(("phase", part) for part in wrap(row[0], width))
            phase = row[0]
            for k, part in enumerate(wrap(row[1], cell_w)):
                out.append(("row", (i, part, k == 0)))
        self._lines, self._layout_for = out, key
        return out

    def height_for(self, width: int) -> int:
        """Lines the whole table takes at ``width`` characters (header included)."""
        return 1 + len(self.lines(width))

    def text_lines(self, width: int) -> list[str]:
        """The whole table as plain text (header included), as drawn at ``width`` characters."""
        return [self._strip(y, width, len(self.lines(width)) + 1, 0).text.rstrip() for y in range(self.height_for(width))]

    def _numbers(self, row: tuple | None, widths, style) -> list[Segment]:
        _, o, r, c, d = widths
        if row is None:
            return [Segment(f" {HEADERS[1]:>{o}} {HEADERS[2]:>{r}} {HEADERS[3]:>{c}} {HEADERS[4]:>{d}}", style)]
        rate_style = _RATE.get(row[7])
        if rate_style is not None and style is not None:
            rate_style = style + rate_style
        return [Segment(" ", style), Segment(f"{row[2]:>{o}}", rate_style or style), Segment(" ", style),
                Segment(f"{row[3]:>{r}}", rate_style or style), Segment(f" {row[4]:>{c}} {row[5]:>{d}}", style)]

    def _strip(self, y: int, width: int, height: int, start: int | None = None) -> Strip:
        widths = self._widths(width)
        cell_w = widths[0]
        if y == 0:
            segs = [Segment(f"{HEADERS[0]:<{cell_w}}", _HEAD)] + self._numbers(None, widths, _HEAD)
            return Strip(segs).crop_extend(0, width, None)
        lines = self.lines(width)
        if start is None:
            start = self._start(lines, height)
        n = start + y - 1
        if n >= len(lines):
            return Strip.blank(width)
        kind, payload = lines[n]
        if kind == "phase":
            return Strip([Segment(payload, _PHASE)]).crop_extend(0, width, None)
        i, part, first = payload
        row = self._rows[i]
        style = _CURRENT if row[6] else (_ODD if i % 2 else None)
        segs = [Segment(f"{part:<{cell_w}}", style)]
        if first:
            segs += self._numbers(row, widths, style)
        return Strip(segs).crop_extend(0, width, None)

    def _start(self, lines: list[tuple], height: int) -> int:
        """The first table line in the window: the window follows the cell in progress."""
        key = (id(lines), len(lines), height, self._rows)
        if getattr(self, "_start_for", None) != key:
            body = max(1, height - 1)
            current = next((n for n, (kind, p) in enumerate(lines) if kind == "row" and self._rows[p[0]][6]), 0)
            self._start_cached = 0 if len(lines) <= body else min(max(0, current - body // 2), len(lines) - body)
            self._start_for = key
        return self._start_cached

    def render_line(self, y: int) -> Strip:
        return self._strip(y, self.size.width, self.size.height)
