"""Braille line plots for the terminal, as pure functions (no textual): arrays in, character grids out.

A character cell holds a 2×4 grid of braille dots, so a plot of W×H cells
resolves 2W×4H points. Each series is mapped onto that grid by its own
x positions (time) and a shared y range; consecutive points are joined by a
vertical run of dots so fast changes stay visible after decimation.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

BRAILLE_BASE = 0x2800
# dot bit for (column, row) within a cell; rows count from the top
_DOTS = ((0x01, 0x02, 0x04, 0x40), (0x08, 0x10, 0x20, 0x80))


def nice_range(lo: float, hi: float) -> tuple[float, float]:
    """A y range that contains [lo, hi] and is never empty (flat signals get ±1 or ±10 %)."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return -1.0, 1.0
    if hi - lo < 1e-12:
        pad = abs(hi) * 0.1 or 1.0
        return lo - pad, hi + pad
    pad = (hi - lo) * 0.05
    return lo - pad, hi + pad


def braille_grid(
    t: np.ndarray,
    series: Sequence[np.ndarray],
    width: int,
    height: int,
    y_range: tuple[float, float] | None = None,
    t_range: tuple[float, float] | None = None,
) -> tuple[list[list[int]], list[list[int]], tuple[float, float]]:
    """Rasterise series (all sampled at times ``t``) into ``height`` rows of ``width`` braille cells.

    Returns (codes, owner, y_range): ``codes[r][c]`` is the braille bit mask of
    a cell, ``owner[r][c]`` the index of the last series that drew in it
    (-1: empty), so a widget can colour cells by series.
    """
    width = max(1, int(width))
    height = max(1, int(height))
    codes = [[0] * width for _ in range(height)]
    owner = [[-1] * width for _ in range(height)]
    t = np.asarray(t, dtype=float)
    if t.size == 0 or not series:
        return codes, owner, y_range or (-1.0, 1.0)
    if y_range is None:
        finite = [s[np.isfinite(s)] for s in series]
        finite = [f for f in finite if f.size]
        lo = min((float(f.min()) for f in finite), default=-1.0)
        hi = max((float(f.max()) for f in finite), default=1.0)
        y_range = nice_range(lo, hi)
    y0, y1 = y_range
    t0, t1 = t_range if t_range is not None else (float(t[0]), float(t[-1]))
    span_t = (t1 - t0) or 1.0
    nx, ny = 2 * width, 4 * height
    xs = np.clip(((t - t0) / span_t * (nx - 1)).round().astype(int), 0, nx - 1)
    code_arr = np.zeros((height, width), dtype=np.int64)
    owner_arr = np.full((height, width), -1, dtype=np.int64)
    bit = np.array(_DOTS, dtype=np.int64)  # bit[x % 2, y % 4]
    for k, s in enumerate(series):
        s = np.asarray(s, dtype=float)
        ok = np.isfinite(s)
        # dot row 0 is the top: high values map to small row numbers
        yf = np.clip(np.nan_to_num((y1 - s) / (y1 - y0) * (ny - 1)), 0, ny - 1)
        xk_, yf, ok = _fill_gaps(xs, yf, ok)
        ys = yf.round().astype(int)
        lo, hi = ys.copy(), ys.copy()
        # join each point to the previous one by a vertical run when they are adjacent in x and both finite
        if ys.size > 1:
            joined = ok[1:] & ok[:-1] & ((xk_[1:] - xk_[:-1]) <= 1)
            lo[1:] = np.where(joined, np.minimum(ys[1:], ys[:-1]), ys[1:])
            hi[1:] = np.where(joined, np.maximum(ys[1:], ys[:-1]), ys[1:])
        xk, lo, hi = xk_[ok], lo[ok], hi[ok]
        mine = np.zeros((height, width), dtype=bool)
        for yy in range(ny):  # one vector pass per dot row: cost grows with the widget, not the samples
            sel = (lo <= yy) & (yy <= hi)
            if not sel.any():
                continue
            x_sel = xk[sel]
            np.bitwise_or.at(code_arr[yy // 4], x_sel // 2, bit[x_sel % 2, yy % 4])
            mine[yy // 4, x_sel // 2] = True
        owner_arr[mine] = k
    return code_arr.tolist(), owner_arr.tolist(), y_range


def _fill_gaps(xs: np.ndarray, ys: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points added on every dot column between two finite neighbours further apart than one column
    (linear in y), so a line stays unbroken when the plot is wider than the samples are many."""
    if xs.size < 2:
        return xs, ys, ok
    gap = xs[1:] - xs[:-1]
    counts = np.where(ok[1:] & ok[:-1] & (gap > 1), gap - 1, 0)
    total = int(counts.sum())
    if total == 0:
        return xs, ys, ok
    left = np.repeat(np.arange(xs.size - 1), counts)
    step = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts) + 1  # 1 .. gap-1 in each gap
    frac = step / gap[left]
    x_new = xs[left] + step
    y_new = ys[left] + (ys[left + 1] - ys[left]) * frac
    order = np.argsort(np.concatenate([np.arange(xs.size, dtype=float), left + frac]), kind="stable")
    return (np.concatenate([xs, x_new])[order], np.concatenate([ys, y_new])[order],
            np.concatenate([ok, np.ones(total, dtype=bool)])[order])


def braille_text(codes: list[list[int]]) -> list[str]:
    """The rows of a grid as strings (a blank braille cell where no dot is set)."""
    return ["".join(chr(BRAILLE_BASE + c) if c else " " for c in row) for row in codes]
