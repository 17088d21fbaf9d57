"""Live plots of recorded streams (force/torque, velocities, positions) drawn in braille, with axes.

Each plot has a legend line (the stream, each series in its colour with its
latest value and unit), y tick labels at round values on the left, and a
time axis below covering a fixed window of run-clock seconds: 5 s (the
feed's window), or less for short trials, the 1-2-5 span that covers the
longest stretch of a trial seen so far (0.5 s for trials of 0.4 s). The
span only ever grows, so the time scale settles within the first trial and
then stays: a trial's first moments fill the window from the left, then it
scrolls.

Units come from the protocol's stream declaration: its ``units`` mapping
(column -> unit) where it has one, else the description's parentheses when
they can be told apart ("plate force (N)": every series in N; "F/T (N, N·m)"
over six columns: the first three in N, the last three in N·m); a column
with no unit is shown plain.

Rows arrive already decimated by the feed (see ``softlab.tui.feed``); a plot
only rasterises the last window, so its cost depends on the widget's size,
not on the stream's rate. ``benchmarks/bench_plot_render.py`` compares the
cost of a frame with plotext's.
"""

from __future__ import annotations

import math
import re
from typing import Mapping

import numpy as np
from rich.segment import Segment
from rich.style import Style
from textual.containers import Vertical
from textual.strip import Strip
from textual.widget import Widget

from softlab.tui.braille import braille_grid, braille_text, nice_range

COLOURS = ("#e06c75", "#98c379", "#61afef", "#e5c07b", "#c678dd", "#56b6c2")
MAX_CHANNELS = 6
WINDOW_S = 5.0  # the run-clock seconds a plot spans (the live feed keeps as much)
_STYLES = tuple(Style(color=c) for c in COLOURS)
_BOLD = Style(bold=True)
_DIM = Style(dim=True)


def nice_step(span: float, max_ticks: int) -> float:
    """A 1-2-5 step that cuts ``span`` into at most ``max_ticks`` intervals."""
    if not (span > 0 and math.isfinite(span)) or max_ticks < 1:
        return 0.0
    raw = span / max_ticks
    mag = 10 ** math.floor(math.log10(raw))
    return next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)


def _tick_label(v: float, step: float) -> str:
    digits = max(0, -int(math.floor(math.log10(step)))) if step > 0 else 0
    text = f"{v:.{digits}f}"
    if text.startswith("-") and float(text) == 0:
        text = text[1:]  # "-0.0" is zero
    return text if len(text) <= 7 else f"{v:.3g}"


def nice_up(x: float) -> float:
    """The smallest 1-2-5 value (…, 0.5, 1, 2, 5, 10, …) at least ``x`` (> 0)."""
    if not (x > 0 and math.isfinite(x)):
        return 0.0
    mag = 10 ** math.floor(math.log10(x))
    return next(m * mag for m in (1, 2, 5, 10) if m * mag >= x * (1 - 1e-9))


def time_window(t: np.ndarray, window_s: float) -> tuple[float, float]:
    """The run-clock span a plot shows: ``window_s`` from the first row until the rows cover more, then
    the last ``window_s`` (so the time scale stays fixed)."""
    if t.size == 0:
        return 0.0, window_s
    t0, t1 = float(t[0]), float(t[-1])
    return (t1 - window_s, t1) if t1 - t0 > window_s else (t0, t0 + window_s)


def time_axis(t0: float, t1: float, width: int, gutter: int, left: str = "") -> str:
    """One line: tick labels (s) on a rule, each label starting at its tick's column, unit at the right;
    ``left`` (the y unit) fills the gutter."""
    line = list(f"{left[:max(0, gutter - 1)]:>{max(0, gutter - 1)}} "[:gutter]) + ["─"] * max(0, width - gutter)
    plot_w = width - gutter
    unit = " t (s)"
    if plot_w < 8 or not (t1 > t0):
        return "".join(line[:width])
    step = nice_step(t1 - t0, max(1, plot_w // 12))
    first = math.ceil(t0 / step - 1e-9) * step
    v = first
    last_end = gutter - 1
    while v <= t1 + 1e-9 * step:
        col = gutter + int(round((v - t0) / (t1 - t0) * (plot_w - 1)))
        label = "┴" + _tick_label(v, step)
        if col > last_end and col + len(label) <= width - len(unit):
            line[col:col + len(label)] = list(label)
            last_end = col + len(label)
        v += step
    line[width - len(unit):] = list(unit)
    return "".join(line[:width])


def y_ticks(lo: float, hi: float, rows: int) -> tuple[tuple[float, float], list[tuple[int, str]]]:
    """A y range of round values containing [lo, hi], and (row, label) pairs for ``rows`` character rows:
    the range's ends on the first and last row, round values between where a row is free."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        lo, hi = -1.0, 1.0
    if hi - lo < 1e-12 * max(1.0, abs(hi)):
        lo, hi = nice_range(lo, hi)
    step = nice_step(hi - lo, max(1, rows))
    y0, y1 = math.floor(lo / step + 1e-9) * step, math.ceil(hi / step - 1e-9) * step
    if y1 <= y0:
        y1 = y0 + step
    ny = 4 * rows
    ticks: dict[int, str] = {}
    n = int(round((y1 - y0) / step))
    for k in range(n + 1):
        v = y1 - k * step
        row = min(rows - 1, int(round((y1 - v) / (y1 - y0) * (ny - 1))) // 4)
        ticks.setdefault(row, _tick_label(v, step))
    ticks[rows - 1] = _tick_label(y0, step)  # the bottom row names the range's bottom
    return (y0, y1), sorted(ticks.items())


def _units(description: str, n: int) -> list[str | None]:
    """Per-series units from a stream's description, when they can be told apart: the text in its
    parentheses, e.g. "F/T reading (N)" → every series in N; as many units as series → one each; one
    parenthesis listing k units over k·m series → m series in each, in order ("(N, N·m)" over fx … mz)."""
    groups = re.findall(r"\(([^()]*)\)", description or "")
    found = [u.strip() for group in groups for u in group.split(",")]
    found = [u for u in found if u]
    if len(found) == 1:
        return found * n
    if len(found) == n:
        return found
    if len(groups) == 1 and len(found) > 1 and n % len(found) == 0:
        return [u for u in found for _ in range(n // len(found))]
    return [None] * n


def units_for(columns: list[str], declared: Mapping[str, str] | None, description: str) -> list[str | None]:
    """The unit of each series (``columns`` without t): the declared mapping when the stream has one
    (a column it does not name is plain), else what the description says (``_units``)."""
    if declared:
        return [declared.get(c) or None for c in columns]
    return _units(description, len(columns))


def _value(v: float) -> str:
    text = "nan" if not math.isfinite(v) else f"{v:.3g}"
    return "0" if text == "-0" else text


class StreamPlot(Widget):
    """One stream: a legend line (name, each series in its colour with its latest value and unit, then
    the description where there is room), then the channels overlaid in a braille plot with y tick
    labels on the left and a time axis (s) below.

    Drawn with the line API: the rows are rasterised once per data update (or
    resize) into strips whose same-colour runs are merged, so a redraw costs a
    few segments per line, not one per character.
    """

    DEFAULT_CSS = """
    StreamPlot { height: 1fr; min-height: 4; }
    """

    def __init__(self, stream: str, description: str = "", units: Mapping[str, str] | None = None,
                 window_s: float = WINDOW_S, **kwargs):
        super().__init__(**kwargs)
        self.stream = stream
        self.description = description
        self.units = dict(units or {})
        self.window_s = float(window_s)
        self.span_s = 0.0  # the span shown: grows to cover the longest stretch seen, up to window_s
        self.columns: list[str] = []
        self.rows = np.empty((0, 1))
        self._strips: list[Strip] = []
        self._drawn_for = None

    def set_data(self, columns: list[str], rows: np.ndarray, description: str | None = None,
                 units: Mapping[str, str] | None = None) -> None:
        self.columns = list(columns)
        self.rows = rows
        if description is not None:
            self.description = description
        if units is not None:
            self.units = dict(units)
        self._drawn_for = None
        self.refresh()

    def _span(self) -> float:
        """The time span shown (see the module's docstring), updated from the rows."""
        rows = self.rows
        if rows.shape[0] > 1 and rows.shape[1] >= 1:
            seen = float(rows[-1, 0] - rows[0, 0])
            if math.isfinite(seen) and seen > 0:
                self.span_s = max(self.span_s, min(self.window_s, nice_up(seen)))
        return self.span_s or self.window_s

    def _window_rows(self) -> np.ndarray:
        rows = self.rows
        if rows.shape[0] and rows.shape[1] >= 1:
            t0, _ = time_window(rows[:, 0], self._span())
            rows = rows[rows[:, 0] >= t0]
        return rows

    def legend(self) -> list[tuple[str, str | None]]:
        """(series name, its latest value and unit; colour) pairs, in drawing order."""
        chans = self.columns[1 : 1 + MAX_CHANNELS]
        units = units_for(chans, self.units, self.description)
        rows = self._window_rows()
        out = []
        for k, (name, u) in enumerate(zip(chans, units)):
            col = rows[:, 1 + k] if rows.shape[0] and rows.shape[1] > 1 + k else np.empty(0)
            finite = col[np.isfinite(col)]
            value = _value(float(finite[-1])) if finite.size else "-"
            out.append((f"{name} {value}" + (f" {u}" if u else ""), COLOURS[k % len(COLOURS)]))
        return out

    def _head(self, width: int, chans: list[str]) -> list[list[Segment]]:
        """The legend, on as many lines as it needs (one, mostly); the description only where it fits."""
        lines: list[list[Segment]] = [[Segment(f"{self.stream} ", _BOLD)]]
        used = len(self.stream) + 1
        items = [(f"■ {text}  ", _STYLES[k % len(_STYLES)]) for k, (text, _) in enumerate(self.legend())]
        if len(self.columns) - 1 > len(chans):
            items.append((f"(+{len(self.columns) - 1 - len(chans)} more)  ", _DIM))
        for text, style in items:
            if used + len(text.rstrip()) > width and used > 0:
                lines.append([Segment("  ")])
                used = 2
            lines[-1].append(Segment(text, style))
            used += len(text)
        if self.description and used + len(self.description) <= width:
            lines[-1].append(Segment(self.description, _DIM))
        return lines

    def _draw(self) -> None:
        width, height = max(1, self.size.width), max(1, self.size.height)
        chans = self.columns[1 : 1 + MAX_CHANNELS]
        rows = self._window_rows()
        if rows.shape[0] == 0 or not chans:
            head = [Segment(f"{self.stream} ", _BOLD)]
            if self.description:
                head.append(Segment(f"{self.description}  ", _DIM))
            head.append(Segment("(no samples yet)", _DIM))
            self._strips = [Strip(head).crop_extend(0, width, None)]
            return
        head = self._head(width, chans)
        t = rows[:, 0]
        series = [rows[:, 1 + k] for k in range(len(chans))]
        plot_h = max(1, height - len(head) - 1)  # legend above, time axis below
        finite = [x[np.isfinite(x)] for x in series]
        finite = [f for f in finite if f.size]
        y_range, ticks = y_ticks(min((float(f.min()) for f in finite), default=-1.0),
                                 max((float(f.max()) for f in finite), default=1.0), plot_h)
        labels = dict(ticks)
        units = {u for u in units_for(chans, self.units, self.description)}
        y_unit = units.pop() if len(units) == 1 and None not in units else ""
        gutter = max([len(x) for x in labels.values()] + [len(y_unit)]) + 1
        t_range = time_window(t, self._span())
        codes, owner, _ = braille_grid(t, series, max(1, width - gutter), plot_h, y_range=y_range, t_range=t_range)
        strips = [Strip(segs).crop_extend(0, width, None) for segs in head]
        for r, line in enumerate(braille_text(codes)):
            label = labels.get(r)
            mark = "┤" if label is not None else "│"
            segs, run, run_owner = [Segment(f"{label or '':>{gutter - 1}}{mark}", _DIM)], [], None
            for c, ch in enumerate(line):
                k = owner[r][c]
                if k != run_owner and run:
                    segs.append(Segment("".join(run), _STYLES[run_owner % len(_STYLES)] if run_owner >= 0 else None))
                    run = []
                run_owner = k
                run.append(ch)
            if run:
                segs.append(Segment("".join(run), _STYLES[run_owner % len(_STYLES)] if run_owner >= 0 else None))
            strips.append(Strip(segs).crop_extend(0, width, None))
        if height >= len(head) + 2:
            axis = time_axis(t_range[0], t_range[1], width, gutter, left=y_unit)
            strips.append(Strip([Segment(axis, _DIM)]).crop_extend(0, width, None))
        self._strips = strips

    def render_line(self, y: int) -> Strip:
        key = (self.size, id(self.rows))
        if self._drawn_for != key:
            self._draw()
            self._drawn_for = key
        if y < len(self._strips):
            return self._strips[y]
        return Strip.blank(self.size.width)


class StreamPlots(Vertical):
    """One StreamPlot per stream seen so far (or declared by the protocol); the operator picks which show."""

    DEFAULT_CSS = """
    StreamPlots { height: auto; }
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.plots: dict[str, StreamPlot] = {}
        self.hidden: set[str] = set()  # streams the operator took off the screen (new ones show)

    def names(self) -> list[str]:
        return list(self.plots)

    def shown(self) -> set[str]:
        return {n for n in self.plots if n not in self.hidden}

    def show_only(self, names: set[str]) -> None:
        self.hidden = {n for n in self.plots if n not in names}
        for name, plot in self.plots.items():
            plot.display = name not in self.hidden

    def update_windows(self, windows: dict, descriptions: dict | None = None, units: dict | None = None) -> None:
        """New rows per stream; ``descriptions`` and ``units`` (stream -> the protocol's description, and
        its column -> unit mapping) label the plots."""
        descriptions = descriptions or {}
        units = units or {}
        for name, (columns, rows) in sorted(windows.items()):
            plot = self.plots.get(name)
            if plot is None:
                plot = self.plots[name] = StreamPlot(name, descriptions.get(name, ""), units.get(name),
                                                     id=f"plot-{_css_id(name)}")
                plot.display = name not in self.hidden
                self.mount(plot)
            plot.set_data(columns, rows, descriptions.get(name), units.get(name))


def _css_id(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)
