"""Figures and metrics of the FingerPen study (thesis §5.4.1, §5.4.2) checked against geometry."""

import math

import numpy as np
import pytest

from softlab_plugins.methods.fingerpen import figures as F
from softlab_plugins.methods.fingerpen import metrics as M


def test_all_figures_exist_and_are_single_traces():
    """§5.4.2: four evaluation and three training figures, traced in one stroke; CIAO is a word."""
    assert set(F.TRACING_FIGURES) == {"triangle", "quadrangle", "ellipse", "puzzle"}
    assert set(F.TRAINING_FIGURES) == {"house", "three", "boat"}
    for name in (*F.TRACING_FIGURES, *F.TRAINING_FIGURES):
        fig = F.figure(name)
        assert fig.kind == "trace" and len(fig.strokes) == 1
        # flattened finer than 1 px
        assert np.linalg.norm(np.diff(fig.strokes[0], axis=0), axis=1).max() <= 1.0 + 1e-9
    assert F.figure("ciao").kind == "word" and len(F.figure("ciao").strokes) == 5  # C, I, A (2), O


def test_ellipse_perimeter_and_rotation():
    """Ramanujan's perimeter of the 120 × 65 px ellipse is 2π·sqrt... ≈ 594.6 px; its major axis is at 30°."""
    fig = F.figure("ellipse")
    a, b = 120.0, 65.0
    h = ((a - b) / (a + b)) ** 2
    ramanujan = math.pi * (a + b) * (1 + 3 * h / (10 + math.sqrt(4 - 3 * h)))
    assert fig.length() == pytest.approx(ramanujan, rel=1e-4)
    pts = fig.strokes[0] - fig.strokes[0].mean(axis=0)
    w, v = np.linalg.eigh(np.cov(pts.T))
    major = v[:, np.argmax(w)]
    ang = math.degrees(math.atan2(major[1], major[0])) % 180
    assert ang == pytest.approx(30.0, abs=0.5)


def test_triangle_closed_and_quadrangle_has_obtuse_angles():
    tri = F.figure("triangle").strokes[0]
    assert np.allclose(tri[0], tri[-1])
    q = np.array([(90, 80), (300, 60), (320, 250), (60, 285)], float)
    angles = []
    for i in range(4):
        u, w = q[i - 1] - q[i], q[(i + 1) % 4] - q[i]
        angles.append(math.degrees(math.atan2(abs(u[0] * w[1] - u[1] * w[0]), u @ w)))  # interior angle
    assert sum(angles) == pytest.approx(360.0)
    assert any(a > 90 for a in angles) and any(a < 90 for a in angles)


def test_perfect_trace_has_subpixel_error_and_offset_is_removed():
    """A trace exactly on the contour, displaced by the start-circle offset, has errors ≤ half the
    0.25 px resampling step once the offset is removed."""
    fig = F.figure("puzzle")
    pts = F.resample(fig.strokes[0], 3.0)
    off = F.DISPLACEMENT_PX
    e = M.tracing_errors(pts[:, 0] + off[0], pts[:, 1] + off[1], fig.dense(0.25), off)
    assert e["max_err"] <= 0.125 + 1e-9
    # without removing the offset the error is the displacement itself (the figure is far away)
    e2 = M.tracing_errors(pts[:, 0] + off[0], pts[:, 1] + off[1], fig.dense(0.25), (0, 0))
    assert e2["mean_err"] > 100


def test_nn_error_of_a_shifted_square_is_the_shift():
    """Points of a square's sides shifted outward by 5 px (away from corners) are 5 px from the contour."""
    square = F.polygon((0, 0), (100, 0), (100, 100), (0, 100))
    dense = F.resample(square, 0.25)
    x = np.linspace(20, 80, 31)
    pts = np.column_stack([x, np.full_like(x, -5.0)])
    e = M.tracing_errors(pts[:, 0], pts[:, 1], dense)
    assert e["mean_err"] == pytest.approx(5.0, abs=1e-9)
    assert e["std_err"] == pytest.approx(0.0, abs=1e-9)
    # mixed distances: mean, max, std of {e_i} by hand
    pts2 = np.array([[50, -1.0], [50, -3.0], [50, 104.0]])
    e2 = M.tracing_errors(pts2[:, 0], pts2[:, 1], dense)
    assert e2["mean_err"] == pytest.approx(8 / 3)
    assert e2["max_err"] == pytest.approx(4.0)
    assert e2["std_err"] == pytest.approx(np.std([1, 3, 4]))


def test_bbox_and_time():
    assert M.bbox_size([1, 5, 3], [10, 2, 7]) == (4.0, 8.0)
    assert M.completion_time([2.0, 2.5, 9.0]) == 7.0
    assert all(math.isnan(v) for v in M.bbox_size([], []))


def test_unknown_figure_is_a_clear_error():
    from softlab.errors import SoftlabError

    with pytest.raises(SoftlabError, match="did you mean 'ellipse'"):
        F.figure("elipse")
