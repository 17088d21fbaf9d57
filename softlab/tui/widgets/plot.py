"""Live plots of recorded streams (force/torque, velocities, positions) drawn in braille.

Rows arrive already decimated by the feed (see ``softlab.tui.feed``); a plot
only rasterises the last window, so its cost depends on the widget's size,
not on the stream's rate.
"""

from __future__ import annotations

import numpy as np
from rich.segment import Segment
from rich.style import Style
from textual.containers import Vertical
from textual.strip import Strip
from textual.widget import Widget

from softlab.tui.braille import braille_grid, braille_text

COLOURS = ("#e06c75", "#98c379", "#61afef", "#e5c07b", "#c678dd", "#56b6c2")
MAX_CHANNELS = 6
_STYLES = tuple(Style(color=c) for c in COLOURS)
_BOLD = Style(bold=True)
_DIM = Style(dim=True)


class StreamPlot(Widget):
    """One stream: a legend line, then its channels overlaid in a braille plot.

    Drawn with the line API: the rows are rasterised once per data update (or
    resize) into strips whose same-colour runs are merged, so a redraw costs a
    few segments per line, not one per character.
    """

    DEFAULT_CSS = """
    StreamPlot { height: 1fr; min-height: 3; }
    """

    def __init__(self, stream: str, **kwargs):
        super().__init__(**kwargs)
        self.stream = stream
        self.columns: list[str] = []
        self.rows = np.empty((0, 1))
        self._strips: list[Strip] = []
        self._drawn_for = None

    def set_data(self, columns: list[str], rows: np.ndarray) -> None:
        self.columns = list(columns)
        self.rows = rows
        self._drawn_for = None
        self.refresh()

    def _draw(self) -> None:
        width, height = max(1, self.size.width), max(1, self.size.height)
        chans = self.columns[1 : 1 + MAX_CHANNELS]
        legend = [Segment(f"{self.stream} ", _BOLD)]
        if self.rows.shape[0] == 0 or not chans:
            legend.append(Segment("(no samples yet)", _DIM))
            self._strips = [Strip(legend).crop_extend(0, width, None)]
            return
        series = [self.rows[:, 1 + k] for k in range(len(chans))]
        codes, owner, (y0, y1) = braille_grid(self.rows[:, 0], series, width, height - 1)
        for k, name in enumerate(chans):
            legend.append(Segment(f"{name} ", _STYLES[k % len(_STYLES)]))
        legend.append(Segment(f"[{y0:.3g}, {y1:.3g}]", _DIM))
        strips = [Strip(legend).crop_extend(0, width, None)]
        for r, line in enumerate(braille_text(codes)):
            segs, run, run_owner = [], [], None
            for c, ch in enumerate(line):
                k = owner[r][c]
                if k != run_owner and run:
                    segs.append(Segment("".join(run), _STYLES[run_owner % len(_STYLES)] if run_owner >= 0 else None))
                    run = []
                run_owner = k
                run.append(ch)
            if run:
                segs.append(Segment("".join(run), _STYLES[run_owner % len(_STYLES)] if run_owner >= 0 else None))
            strips.append(Strip(segs, width))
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

    def update_windows(self, windows: dict) -> None:
        for name, (columns, rows) in sorted(windows.items()):
            plot = self.plots.get(name)
            if plot is None:
                plot = self.plots[name] = StreamPlot(name, id=f"plot-{_css_id(name)}")
                self.mount(plot)
            plot.set_data(columns, rows)


def _css_id(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)
