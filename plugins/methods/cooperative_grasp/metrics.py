"""Per-trial metrics of the ch. 4 experiments, computed from the recorded streams (pure functions).

Streams are ``{"column": 1-D array}`` dicts with a "t" column (s), as the
engine hands them to metrics: ``plate`` (x, y, z in m; the end-effector's
contact frame, what the thesis's Cartesian coordinates are), ``wrench`` (fx..mz,
N and N·m, the F/T reading at the patch centre), ``box`` (sim only: x, y, z and
detach_x, detach_y in rad) and ``status`` (moving flag: 1 between the
operator's start and the placement).

- completion time (s), means of |f|, |m|, |v|, |ω| while moving (Fig. 4.7),
- diff: |final − initial| plate position per axis, std: per-trial standard
  deviation per axis (Fig. 4.7's diff and maxstd are made of these over trials),
- detachment angles about the plate's x and y (final and largest; §4.4.2.2),
- placement error (position, angle) of the box from the target (§4.4.2.2),
- SPARC of each velocity component (§4.4.2.3) via softlab.analysis.sparc:
  the velocity is differentiated from the plate position at the stream rate.
"""

from __future__ import annotations

import math
from typing import Any, Mapping


from softlab.lazyimport import module
from softlab.api import Metric, TrialResult, TrialSpec

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

AXES = ("x", "y", "z")
# every name transport_metrics can return (validate checks a criterion's metric against them)
TRANSPORT_METRICS = (
    "completion_time", *(f"{k}_{a}" for k in ("diff", "std", "sparc") for a in AXES), "mean_speed",
    "mean_angular_speed", "mean_force", "mean_torque", "detach_x_deg", "detach_y_deg", "detach_x_max_deg",
    "detach_y_max_deg", "placement_error", "placement_angle_deg", "min_corners_in_contact",
)


def _moving(streams: Mapping[str, Mapping[str, np.ndarray]], name: str) -> dict[str, np.ndarray]:
    """The rows of a stream while the box was moving (all rows when no status stream exists)."""
    s = streams.get(name) or {}
    if not s:
        return {}
    status = streams.get("status")
    if not status or "moving" not in status or len(status["moving"]) != len(s["t"]):
        return {k: np.asarray(v, float) for k, v in s.items()}
    keep = np.asarray(status["moving"]) > 0.5
    if not keep.any():
        return {k: np.asarray(v, float) for k, v in s.items()}
    return {k: np.asarray(v, float)[keep] for k, v in s.items()}


def velocities(plate: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Linear velocity (n-1, 3) by finite differences of the plate position, and its sample rate (Hz)."""
    t = np.asarray(plate["t"], float)
    if t.size < 3:
        return np.zeros((0, 3)), 0.0
    pos = np.column_stack([plate[a] for a in AXES])
    dt = np.diff(t)
    v = np.diff(pos, axis=0) / dt[:, None]
    return v, float(1.0 / np.median(dt))


def angular_speed(plate: Mapping[str, np.ndarray]) -> np.ndarray:
    """|ω| by finite differences of the plate's rotation vector columns rx, ry, rz (rad/s)."""
    if not all(k in plate for k in ("rx", "ry", "rz")) or len(plate["t"]) < 3:
        return np.zeros(0)
    r = np.column_stack([plate["rx"], plate["ry"], plate["rz"]])
    dt = np.diff(np.asarray(plate["t"], float))
    # small increments: the difference of rotation vectors approximates the angle increment
    return np.linalg.norm(np.diff(r, axis=0), axis=1) / dt


def transport_metrics(streams: Mapping[str, Mapping[str, np.ndarray]], fs_min: float = 20.0) -> dict[str, float]:
    """Every metric that the recorded streams of one trial support (names as in the docs)."""
    from softlab.analysis.sparc import sparc

    out: dict[str, float] = {}
    plate = _moving(streams, "plate")
    if plate and len(plate["t"]) >= 3:
        t = plate["t"]
        out["completion_time"] = float(t[-1] - t[0])
        pos = np.column_stack([plate[a] for a in AXES])
        for i, a in enumerate(AXES):
            out[f"diff_{a}"] = float(abs(pos[-1, i] - pos[0, i]))
            out[f"std_{a}"] = float(np.std(pos[:, i]))
        v, fs = velocities(plate)
        out["mean_speed"] = float(np.mean(np.linalg.norm(v, axis=1)))
        w = angular_speed(plate)
        if w.size:
            out["mean_angular_speed"] = float(np.mean(w))
        if fs >= fs_min and v.shape[0] >= 8:
            for i, a in enumerate(AXES):
                if np.any(v[:, i] != 0.0):  # SPARC is undefined for a motionless axis
                    out[f"sparc_{a}"] = float(sparc(v[:, i], fs)[0])
    wrench = _moving(streams, "wrench")
    if wrench and len(wrench["t"]):
        f = np.column_stack([wrench["fx"], wrench["fy"], wrench["fz"]])
        m = np.column_stack([wrench["mx"], wrench["my"], wrench["mz"]])
        out["mean_force"] = float(np.mean(np.linalg.norm(f, axis=1)))
        out["mean_torque"] = float(np.mean(np.linalg.norm(m, axis=1)))
    box = _moving(streams, "box")
    if box and len(box.get("t", ())):
        dx = np.abs(np.asarray(box["detach_x"], float))
        dy = np.abs(np.asarray(box["detach_y"], float))
        out["detach_x_deg"] = math.degrees(float(dx[-1]))
        out["detach_y_deg"] = math.degrees(float(dy[-1]))
        out["detach_x_max_deg"] = math.degrees(float(dx.max()))
        out["detach_y_max_deg"] = math.degrees(float(dy.max()))
        if "err_pos" in box:
            out["placement_error"] = float(box["err_pos"][-1])
            out["placement_angle_deg"] = math.degrees(float(box["err_ang"][-1]))
        if "corners" in box:
            out["min_corners_in_contact"] = float(np.min(box["corners"]))
    return out


class CooperativeTransportMetrics(Metric):
    """Completion time, mean |f| |m| |v| |ω|, diff/std per axis, detachment, placement error, SPARC (ch. 4)."""

    name = "cooperative_transport_metrics"
    summary = "Ch. 4 transport metrics from the recorded plate, wrench and box streams"

    @classmethod
    def metric_names(cls, options):
        return TRANSPORT_METRICS

    def evaluate(self, result: TrialResult, streams: Mapping[str, Any], trial: TrialSpec) -> dict[str, float]:
        return transport_metrics(streams)
