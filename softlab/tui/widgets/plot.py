"""Live plots of recorded streams (force/torque, velocities, positions) drawn in braille.

Rows arrive already decimated by the feed (see ``softlab.tui.feed``); a plot
only rasterises the last window, so its cost depends on the widget's size,
not on the stream's rate.
"""

from __future__ import annotations

import math
import re

import numpy as np
from rich.segment import Segment
from rich.style import Style
from textual.containers import Vertical
from textual.strip import Strip
from textual.widget import Widget

from softlab.tui.braille import braille_grid, braille_text, nice_range

COLOURS = ("#e06c75", "#98c379", "#61afef", "#e5c07b", "#c678dd", "#56b6c2")
MAX_CHANNELS = 6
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
    return f"{v:.{digits}f}"


def time_axis(t0: float, t1: float, width: int, gutter: int) -> str:
    """One line: tick labels (s) on a rule, each label starting at its tick's column, unit at the right."""
    line = [" "] * gutter + ["─"] * max(0, width - gutter)
    plot_w = width - gutter
    unit = " t (s)"
    if plot_w < 8 or not (t1 > t0):
        return "".join(line)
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


def _units(description: str, n: int) -> list[str | None]:
    """Per-series units from a stream's description, when they can be told apart: the text in its
    parentheses, e.g. "F/T reading (N)" → every series in N; as many units as series → one each."""
    found = [u.strip() for group in re.findall(r"\(([^()]*)\)", description or "") for u in group.split(",")]
    found = [u for u in found if u]
    if len(found) == 1:
        return found * n
    if len(found) == n:
        return found
    return [None] * n


class StreamPlot(Widget):
    """One stream: a legend line (name, description, each series in its colour with its unit), then the
    channels overlaid in a braille plot with the y range on the left and a time axis (s) below.

    Drawn with the line API: the rows are rasterised once per data update (or
    resize) into strips whose same-colour runs are merged, so a redraw costs a
    few segments per line, not one per character.
    """

    DEFAULT_CSS = """
    StreamPlot { height: 1fr; min-height: 4; }
    """

    def __init__(self, stream: str, description: str = "", **kwargs):
        super().__init__(**kwargs)
        self.stream = stream
        self.description = description
        self.columns: list[str] = []
        self.rows = np.empty((0, 1))
        self._strips: list[Strip] = []
        self._drawn_for = None

    def set_data(self, columns: list[str], rows: np.ndarray, description: str | None = None) -> None:
        self.columns = list(columns)
        self.rows = rows
        if description is not None:
            self.description = description
        self._drawn_for = None
        self.refresh()

    def legend(self) -> list[tuple[str, str | None]]:
        """(series name with its unit, colour) pairs, in drawing order."""
        chans = self.columns[1 : 1 + MAX_CHANNELS]
        units = _units(self.description, len(chans))
        return [(f"{name} ({u})" if u else name, COLOURS[k % len(COLOURS)])
                for k, (name, u) in enumerate(zip(chans, units))]

    def _draw(self) -> None:
        width, height = max(1, self.size.width), max(1, self.size.height)
        chans = self.columns[1 : 1 + MAX_CHANNELS]
        head = [Segment(f"{self.stream} ", _BOLD)]
        if self.description:
            head.append(Segment(f"{self.description}  ", _DIM))
        if self.rows.shape[0] == 0 or not chans:
            head.append(Segment("(no samples yet)", _DIM))
            self._strips = [Strip(head).crop_extend(0, width, None)]
            return
        for k, (text, _) in enumerate(self.legend()):
            head.append(Segment(f"■ {text}  ", _STYLES[k % len(_STYLES)]))
        if len(self.columns) - 1 > len(chans):
            head.append(Segment(f"(+{len(self.columns) - 1 - len(chans)} more)", _DIM))
        t = self.rows[:, 0]
        series = [self.rows[:, 1 + k] for k in range(len(chans))]
        plot_h = max(1, height - 2)  # legend above, time axis below
        # y labels in a left gutter: the range's top on the first row, its bottom on the last
        finite = [x[np.isfinite(x)] for x in series]
        finite = [f for f in finite if f.size]
        y_range = nice_range(min((float(f.min()) for f in finite), default=-1.0),
                             max((float(f.max()) for f in finite), default=1.0))
        labels = (f"{y_range[1]:.3g}", f"{y_range[0]:.3g}")
        gutter = max(len(x) for x in labels) + 1
        codes, owner, _ = braille_grid(t, series, max(1, width - gutter), plot_h, y_range=y_range)
        strips = [Strip(head).crop_extend(0, width, None)]
        for r, line in enumerate(braille_text(codes)):
            label = labels[0] if r == 0 else (labels[1] if r == plot_h - 1 else "")
            segs, run, run_owner = [Segment(f"{label:>{gutter - 1}}▕", _DIM)], [], None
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
        if height >= 3:
            t0, t1 = (float(t[0]), float(t[-1])) if t.size else (0.0, 0.0)
            strips.append(Strip([Segment(time_axis(t0, t1, width, gutter), _DIM)]).crop_extend(0, width, None))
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
    """One StreamPlot per stream seen so far (or declared by the protocol)."""

    DEFAULT_CSS = """
    StreamPlots { height: auto; }
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.plots: dict[str, StreamPlot] = {}

    def update_windows(self, windows: dict, descriptions: dict | None = None) -> None:
        """New rows per stream; ``descriptions`` (stream -> the protocol's description) label the plots."""
        descriptions = descriptions or {}
        for name, (columns, rows) in sorted(windows.items()):
            plot = self.plots.get(name)
            if plot is None:
                plot = self.plots[name] = StreamPlot(name, descriptions.get(name, ""), id=f"plot-{_css_id(name)}")
                self.mount(plot)
            plot.set_data(columns, rows, descriptions.get(name))


def _css_id(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)
