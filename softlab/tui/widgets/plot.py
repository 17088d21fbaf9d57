"""Live plots of recorded streams (force/torque, velocities, positions) drawn in braille.

Rows arrive already decimated by the feed (see ``softlab.tui.feed``); a plot
only rasterises the last window, so its cost depends on the widget's size,
not on the stream's rate.
"""

from __future__ import annotations

import numpy as np
from rich.text import Text
from textual.containers import Vertical
from textual.widget import Widget

from softlab.tui.braille import braille_grid, braille_text

COLOURS = ("#e06c75", "#98c379", "#61afef", "#e5c07b", "#c678dd", "#56b6c2")
MAX_CHANNELS = 6


class StreamPlot(Widget):
    """One stream: a legend line, then its channels overlaid in a braille plot."""

    DEFAULT_CSS = """
    StreamPlot { height: 1fr; min-height: 3; }
    """

    def __init__(self, stream: str, **kwargs):
        super().__init__(**kwargs)
        self.stream = stream
        self.columns: list[str] = []
        self.rows = np.empty((0, 1))

    def set_data(self, columns: list[str], rows: np.ndarray) -> None:
        self.columns = list(columns)
        self.rows = rows
        self.refresh()

    def render(self) -> Text:
        width = max(1, self.size.width)
        height = max(1, self.size.height)
        chans = self.columns[1 : 1 + MAX_CHANNELS]
        text = Text(no_wrap=True, overflow="crop")
        text.append(f"{self.stream} ", style="bold")
        if self.rows.shape[0] == 0 or not chans:
            text.append("(no samples yet)", style="dim")
            return text
        series = [self.rows[:, 1 + k] for k in range(len(chans))]
        codes, owner, (y0, y1) = braille_grid(self.rows[:, 0], series, width, height - 1)
        for k, name in enumerate(chans):
            text.append(f"{name} ", style=COLOURS[k % len(COLOURS)])
        text.append(f"[{y0:.3g}, {y1:.3g}]", style="dim")
        for r, line in enumerate(braille_text(codes)):
            text.append("\n")
            for c, ch in enumerate(line):
                k = owner[r][c]
                text.append(ch, style=COLOURS[k % len(COLOURS)] if k >= 0 else "")
        return text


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
