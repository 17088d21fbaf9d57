"""What one plot frame costs: the monitor's braille StreamPlot (axes, ticks, legend) against plotext's.

The monitor redraws a plot when new rows arrive (a few times a second); its CPU time is taken from the
engine (one interpreter), so the plot's cost per frame and the widget's import cost decide. Both draw the
same rows (three series of 320 points over a 5 s window, the feed's decimated window) at the same size
(78×6 cells, a plot at 80 columns) with braille markers, axes and tick labels. The plotext side is the
path textual-plotext's ``PlotextPlot.render`` takes (``build()``, then ``Text.from_ansi``); it runs only
where ``textual_plotext`` imports (textual-plotext 1.0.1 needs ``plotext<6``):

    python benchmarks/bench_plot_render.py [--frames 200]
    pip install textual-plotext 'plotext<6'   # to compare
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

WIDTH, HEIGHT = 78, 6


def rows(n_series: int = 3, n: int = 320) -> np.ndarray:
    t = np.linspace(10.0, 15.0, n)
    return np.column_stack([t] + [np.sin(t + k) * (1 + k) for k in range(n_series)])


def braille_frame_s(data: np.ndarray, frames: int) -> float:
    from textual.geometry import Size

    from softlab.tui.widgets.plot import StreamPlot

    class Fixed(StreamPlot):  # a plot of a fixed size, without an app around it
        @property
        def size(self) -> Size:
            return Size(WIDTH, HEIGHT)

    plot = Fixed("wrench", "F/T (N)")
    plot.columns = ["t"] + [f"f{k}" for k in range(data.shape[1] - 1)]
    plot.rows = data
    plot._draw()
    c0 = time.process_time()
    for _ in range(frames):
        plot._draw()  # everything a new window costs: legend, ticks, rasterising, strips
    return (time.process_time() - c0) / frames


def plotext_frame_s(data: np.ndarray, frames: int) -> float | None:
    try:
        from rich.text import Text
        from textual_plotext.plot import Plot
    except Exception:  # not installed, or the plotext it needs is not
        return None
    plt = Plot()
    t = data[:, 0].tolist()
    series = [data[:, k].tolist() for k in range(1, data.shape[1])]

    def frame() -> None:
        plt.clear_data()
        plt.clear_figure()
        plt.plotsize(WIDTH, HEIGHT)
        for s in series:
            plt.plot(t, s, marker="braille")
        Text.from_ansi(plt.build())

    frame()
    c0 = time.process_time()
    for _ in range(frames):
        frame()
    return (time.process_time() - c0) / frames


def import_ms(module: str, runs: int = 5) -> float | None:
    """Median wall time ``module`` adds to the monitor's start-up: importing it in a fresh interpreter that
    has already imported the monitor (``softlab.tui.app``: textual, numpy, the braille plots)."""
    code = ("import time, softlab.tui.app; t = time.perf_counter(); "
            f"import {module}; print(time.perf_counter() - t)")
    out = []
    for _ in range(runs):
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
        if r.returncode != 0:
            return None
        out.append(float(r.stdout.strip()) * 1e3)
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=200)
    args = ap.parse_args()
    for n_series in (3, 6):
        data = rows(n_series)
        ours = braille_frame_s(data, args.frames)
        theirs = plotext_frame_s(data, max(10, args.frames // 4))
        line = f"{n_series} series × {data.shape[0]} points at {WIDTH}×{HEIGHT}: braille StreamPlot {ours * 1e3:.2f} ms/frame"
        if theirs is not None:
            line += f", plotext {theirs * 1e3:.2f} ms/frame -> plotext / braille {theirs / ours:.1f}"
        print(line)
    extra = import_ms("textual_plotext")
    if extra is None:
        print("textual_plotext does not import here: pip install textual-plotext 'plotext<6' to compare")
    else:
        print(f"textual_plotext adds {extra:.1f} ms to the monitor's start-up (median of 5 fresh interpreters)")

if __name__ == "__main__":
    main()
