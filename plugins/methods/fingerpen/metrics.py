"""FingerPen metrics: text bounding box, tracing errors against the contour, completion time (thesis §5.4).

Pure functions on touch samples (CSS px, s), and the metric plugins that
apply them to a trial's recorded ``touch`` stream.

- Exp. 1 (§5.4.1): width and height of the bounding box of all touches of the word.
- Exp. 2 (§5.4.2): for each touch p_i, e_i = ‖p_i − nn_i‖ with nn_i the
  nearest point of the original contour (resampled densely, 0.25 px, so the
  discretisation adds at most 0.125 px), after the displaced copy's offset
  is removed; mean, max and std of {e_i} (std with ddof = 0, the population
  sd of the trial's errors; MATLAB's ``std`` would use ddof = 1, which
  differs by a factor √(N/(N−1)) ≈ 1.003 at N ≈ 200 samples).
- time: from the first touch to the last lift.
"""

from __future__ import annotations

from typing import Any, Mapping

from softlab.lazyimport import module
from softlab.api import Metric, NoOptions, TrialResult, TrialSpec

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy


def bbox_size(x, y) -> tuple[float, float]:
    """Width and height (px) of the bounding box of the touches."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size == 0:
        return float("nan"), float("nan")
    return float(x.max() - x.min()), float(y.max() - y.min())


def nn_errors(points, contour) -> np.ndarray:
    """Distance from each point to its nearest neighbour on the densely sampled contour (scipy cKDTree)."""
    from scipy.spatial import cKDTree

    pts = np.asarray(points, float).reshape(-1, 2)
    if pts.size == 0:
        return np.empty(0)
    tree = contour if isinstance(contour, cKDTree) else cKDTree(np.asarray(contour, float))
    d, _ = tree.query(pts)
    return d


def tracing_errors(x, y, contour, offset=(0.0, 0.0)) -> dict[str, float]:
    """mean_err, max_err, std_err (px) of a displaced copy: touches minus ``offset`` against ``contour``.

    ``contour`` is an (M, 2) array of the densely resampled figure, or a cKDTree built on one.
    """
    pts = np.column_stack([np.asarray(x, float) - offset[0], np.asarray(y, float) - offset[1]])
    e = nn_errors(pts, contour)
    if e.size == 0:
        return {"mean_err": float("nan"), "max_err": float("nan"), "std_err": float("nan")}
    return {"mean_err": float(e.mean()), "max_err": float(e.max()), "std_err": float(e.std())}


def completion_time(t) -> float:
    """Seconds from the first touch to the last lift (the last sample is the lift)."""
    t = np.asarray(t, float)
    return float(t.max() - t.min()) if t.size else float("nan")


#: the metrics that are lengths (figure px, or mm with the screen's mm_per_px)
LENGTHS = ("width", "height", "mean_err", "max_err", "std_err")


def mm_per_px_of(screen) -> float | None:
    """The trial's recorded mm per figure px (``data.screen.mm_per_px``), None when its size was not given."""
    v = screen.get("mm_per_px") if isinstance(screen, Mapping) else None
    if v is None:
        return None
    v = float(v)
    if not (np.isfinite(v) and 0.0 < v < 100.0):
        from softlab.errors import SoftlabError

        raise SoftlabError(f"a trial's screen records mm_per_px = {v!r}: not a finite, positive scale",
                           hint="check the touchscreen's screen_width_mm")
    return v


def trial_metrics(touch: Mapping[str, np.ndarray], figure_name: str, offset=None,
                  mm_per_px: float | None = None) -> dict[str, float]:
    """All metrics of one trial: the word's box for words, the tracing errors for figures; time always.

    With ``mm_per_px`` (the screen's physical size was given) the lengths are in mm: the touches and the
    contour are both in figure px, so every box side and every nearest-neighbour distance scales by it.
    Without it they stay in figure px, the virtual phone's CSS px.
    """
    from softlab_plugins.methods.fingerpen.figures import DISPLACEMENT_PX, figure

    fig = figure(figure_name)
    out = {"time": completion_time(touch["t"])}
    if fig.kind == "word":
        w, h = bbox_size(touch["x"], touch["y"])
        out.update(width=w, height=h)
    else:
        off = DISPLACEMENT_PX if offset is None else offset
        out.update(tracing_errors(touch["x"], touch["y"], _dense(fig.name), off))
    if mm_per_px is not None:
        out.update({k: out[k] * mm_per_px for k in LENGTHS if k in out})
    out["samples"] = float(len(touch["t"]))
    return out


_TREES: dict[str, object] = {}


def _dense(name: str):
    """The figure's contour resampled every 0.25 px, as a cKDTree (built once per figure)."""
    from scipy.spatial import cKDTree

    from softlab_plugins.methods.fingerpen.figures import figure

    if name not in _TREES:
        _TREES[name] = cKDTree(figure(name).dense(0.25))
    return _TREES[name]


class _TouchMetric(Metric):
    Options = NoOptions
    keys: tuple[str, ...] = ()

    @classmethod
    def metric_names(cls, options):
        return cls.keys

    def evaluate(self, result: TrialResult, streams: Mapping[str, Any], trial: TrialSpec) -> dict[str, float]:
        touch = streams.get("touch")
        name = trial.levels.get("figure") or result.data.get("figure")
        if touch is None or name is None or len(touch.get("t", ())) == 0:
            return {}
        m = trial_metrics(touch, str(name), result.data.get("offset"), mm_per_px_of(result.data.get("screen")))
        return {k: m[k] for k in self.keys if k in m}


class TextBoxMetric(_TouchMetric):
    """Width and height (CSS px) of the written word's bounding box (thesis §5.4.1)."""

    name = "text_bbox"
    summary = "width and height (CSS px) of the bounding box of a written word's touches"
    keys = ("width", "height")


class TracingErrorMetric(_TouchMetric):
    """Nearest-neighbour tracing errors of a displaced copy (thesis §5.4.2)."""

    name = "tracing_error"
    summary = "mean, max and std (CSS px) of the nearest-neighbour error of a traced figure"
    keys = ("mean_err", "max_err", "std_err")


class CompletionTimeMetric(_TouchMetric):
    """Time from the first touch to the last lift (s)."""

    name = "completion_time"
    summary = "time (s) from the first touch to the last lift"
    keys = ("time",)
