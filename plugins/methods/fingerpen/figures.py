"""The FingerPen study's stimuli as vector paths: tracing figures, training figures and the "CIAO" box.

Thesis §5.4.2 (Fig. 5.5): evaluation figures triangle (straight lines, sharp
angles), quadrangle (straight lines, sharp and obtuse angles), ellipse (curved,
symmetry axes rotated with respect to the screen axes), puzzle piece (straight
and curved lines); training figures house, three, boat. §5.4.1: the word
"CIAO" in capitals inside a rectangular box.

The thesis prints the figures but not their coordinates; the paths here are
drawn to match their description, sized for a phone canvas (CSS px, x right,
y down, origin top-left of the canvas). Each path is made of primitives
(segments and elliptic arcs) flattened to polylines finer than 1 px; the
tracing error is measured against the path resampled every 0.25 px.

Displaced copy (Fig. 5.6): the figure is shown in the upper part of the
canvas with its start point (blue circle); the participant starts tracing at
a hollow circle in the lower part, ``displacement`` px below. Touches land in
the lower part; subtracting the displacement brings them onto the figure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from softlab.lazyimport import module

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

#: canvas of the virtual phone (CSS px): 390 × 844 is a common phone viewport
CANVAS_PX = (390.0, 844.0)
#: vertical offset (CSS px) between the figure's blue start circle and the hollow start circle
DISPLACEMENT_PX = (0.0, 380.0)

TRACING_FIGURES = ("triangle", "quadrangle", "ellipse", "puzzle")
TRAINING_FIGURES = ("house", "three", "boat")
WORDS = ("ciao",)


def segment(p0, p1, step: float = 1.0) -> np.ndarray:
    """Points from p0 to p1 (inclusive) no more than ``step`` px apart."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    n = max(1, int(math.ceil(np.linalg.norm(p1 - p0) / step)))
    s = np.linspace(0.0, 1.0, n + 1)[:, None]
    return p0 + s * (p1 - p0)


def elliptic_arc(center, rx: float, ry: float, rotation_deg: float, start_deg: float, end_deg: float,
                 step: float = 1.0) -> np.ndarray:
    """Points of an elliptic arc (angles in the ellipse's own frame, degrees, y down so positive is clockwise)."""
    cx, cy = center
    span = math.radians(end_deg - start_deg)
    n = max(2, int(math.ceil(abs(span) * max(rx, ry) / step)) + 1)
    th = math.radians(start_deg) + np.linspace(0.0, span, n)
    c, s = math.cos(math.radians(rotation_deg)), math.sin(math.radians(rotation_deg))
    ex, ey = rx * np.cos(th), ry * np.sin(th)
    return np.column_stack([cx + c * ex - s * ey, cy + s * ex + c * ey])


def chain(*parts: np.ndarray) -> np.ndarray:
    """Join consecutive polylines, dropping the duplicated joint points."""
    out = [parts[0]]
    for p in parts[1:]:
        out.append(p[1:] if np.allclose(p[0], out[-1][-1], atol=1e-9) else p)
    return np.vstack(out)


def polygon(*vertices, closed: bool = True) -> np.ndarray:
    pts = list(vertices) + ([vertices[0]] if closed else [])
    return chain(*[segment(a, b) for a, b in zip(pts[:-1], pts[1:])])


@dataclass(frozen=True)
class Figure:
    """A stimulus: one or more strokes (each an (N, 2) polyline in CSS px), in drawing order."""

    name: str
    kind: str  # "trace" (displaced copy) or "word" (write inside a box)
    strokes: tuple[np.ndarray, ...]
    box: tuple[float, float, float, float] | None = None  # x, y, width, height (px) for words
    description: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def start(self) -> np.ndarray:
        return self.strokes[0][0]

    def length(self) -> float:
        return float(sum(np.linalg.norm(np.diff(s, axis=0), axis=1).sum() for s in self.strokes))

    def dense(self, spacing: float = 0.25) -> np.ndarray:
        """All strokes resampled every ``spacing`` px (the contour the errors are measured against)."""
        return np.vstack([resample(s, spacing) for s in self.strokes])


def resample(poly: np.ndarray, spacing: float) -> np.ndarray:
    """A polyline resampled at equal arc-length steps of ``spacing`` (end points kept)."""
    poly = np.asarray(poly, float)
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0:
        return poly[:1].copy()
    n = max(2, int(math.ceil(s[-1] / spacing)) + 1)
    u = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(u, s, poly[:, 0]), np.interp(u, s, poly[:, 1])])


# -- the figures (CSS px; the figure area is the canvas's upper part, y in [40, 320]) --------
def _triangle() -> np.ndarray:
    return polygon((195, 60), (315, 270), (75, 270))


def _quadrangle() -> np.ndarray:
    # an irregular convex quadrangle: two sharp corners (~60°, ~75°) and two obtuse ones (~115°, ~110°)
    return polygon((90, 80), (300, 60), (320, 250), (60, 285))


def _ellipse() -> np.ndarray:
    # semi-axes 120 × 65 px, major axis rotated 30° from the screen's x axis; starts at the major-axis end
    return elliptic_arc((195, 170), 120, 65, 30, 0, 360)


def _puzzle() -> np.ndarray:
    # a 160 px square piece with a round tab on its top side and one on its right side; each tab is
    # a circle of radius r whose centre sits 0.8 r outside the edge, so it meets the edge at ±0.6 r
    x0, y0, a, r = 110.0, 100.0, 160.0, 24.0
    knee = math.degrees(math.atan2(0.8, 0.6))  # 53.13°
    cx, cy = x0 + a / 2, y0 - 0.8 * r
    tab_top = elliptic_arc((cx, cy), r, r, 0, 180 - knee, 360 + knee)  # over the top (y down)
    cx2, cy2 = x0 + a + 0.8 * r, y0 + a / 2
    tab_right = elliptic_arc((cx2, cy2), r, r, 0, 180 + (90 - knee), 360 + 180 - (90 - knee))
    return chain(
        segment((x0, y0), tab_top[0]), tab_top, segment(tab_top[-1], (x0 + a, y0)),
        segment((x0 + a, y0), tab_right[0]), tab_right, segment(tab_right[-1], (x0 + a, y0 + a)),
        polygon((x0 + a, y0 + a), (x0, y0 + a), (x0, y0), closed=False),
    )


def _house() -> np.ndarray:
    # square body with a gabled roof, drawn in one stroke from the bottom-left corner
    return polygon((100, 300), (100, 170), (195, 70), (290, 170), (290, 300), closed=True)


def _three() -> np.ndarray:
    # the digit 3: two arcs opening to the left, meeting at the middle
    upper = elliptic_arc((195, 125), 70, 55, 0, -160, 90)
    lower = elliptic_arc((195, 240), 80, 60, 0, -90, 160)
    return chain(upper, segment(upper[-1], lower[0]), lower)


def _boat() -> np.ndarray:
    # hull (trapezoid), mast and a triangular sail, in one stroke starting at the hull's top-left
    return chain(
        polygon((70, 230), (320, 230), (280, 290), (110, 290), (70, 230), closed=False),
        segment((70, 230), (195, 230)),
        polygon((195, 230), (195, 60), (290, 200), (195, 200), closed=False),
    )


#: the "CIAO" box (x, y, width, height in CSS px) and the letters' nominal size
CIAO_BOX = (25.0, 120.0, 340.0, 160.0)
LETTER_H = 90.0


def _ciao() -> tuple[np.ndarray, ...]:
    x, y, w, h = CIAO_BOX
    base = y + h / 2 + LETTER_H / 2  # baseline (y down)
    top = base - LETTER_H
    mid = (base + top) / 2
    lw, gap = 58.0, 22.0
    x0 = x + (w - (4 * lw - lw + 8 + 3 * gap)) / 2  # centre the word ("I" is 8 px wide)
    c = elliptic_arc((x0 + lw / 2, mid), lw / 2, LETTER_H / 2, 0, -45, -315)  # open on the right
    xi = x0 + lw + gap + 4
    i = segment((xi, top), (xi, base))
    xa = xi + 4 + gap
    a1 = polygon((xa, base), (xa + lw / 2, top), (xa + lw, base), closed=False)
    a2 = segment((xa + lw * 0.2, base - LETTER_H * 0.4), (xa + lw * 0.8, base - LETTER_H * 0.4))
    xo = xa + lw + gap
    o = elliptic_arc((xo + lw / 2, mid), lw / 2, LETTER_H / 2, 0, -90, 270)
    return (c, i, a1, a2, o)


_TRACE = {
    "triangle": (_triangle, "straight lines and sharp angles"),
    "quadrangle": (_quadrangle, "straight lines, sharp and obtuse angles"),
    "ellipse": (_ellipse, "curved line, symmetry axes rotated 30° from the screen axes"),
    "puzzle": (_puzzle, "straight and curved lines"),
    "house": (_house, "training: square body and roof"),
    "three": (_three, "training: the digit three"),
    "boat": (_boat, "training: hull, mast and sail"),
}

_CACHE: dict[str, Figure] = {}


def figure(name: str) -> Figure:
    """The stimulus called ``name`` (one of TRACING_FIGURES, TRAINING_FIGURES or WORDS)."""
    key = str(name).lower()
    if key in _CACHE:
        return _CACHE[key]
    if key == "ciao":
        fig = Figure("ciao", "word", _ciao(), box=CIAO_BOX, description='the word "CIAO" in capitals inside a box')
    elif key in _TRACE:
        fn, desc = _TRACE[key]
        fig = Figure(key, "trace", (fn(),), description=desc)
    else:
        from softlab.errors import SoftlabError, did_you_mean

        raise SoftlabError(f"unknown FingerPen figure '{name}'", hint=did_you_mean(key, names()))
    _CACHE[key] = fig
    return fig


def names() -> list[str]:
    return [*TRACING_FIGURES, *TRAINING_FIGURES, *WORDS]
