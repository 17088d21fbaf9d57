"""The pinhole depth camera and the planned-grasp records shared by planner, world and method.

Frames: the world frame has its origin at the centre of the table top, z up. The camera frame is
OpenCV's (x right, y down, z along the optical axis); ``camera_pose`` is the 4×4 world-from-camera
transform. A depth image is float32 metres along the camera's z, ``(height, width)``; a pixel with no
return is ``0`` (never NaN: NaN is refused at the boundary).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from softlab.errors import SoftlabError


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels: ``u = fx·x/z + cx``, ``v = fy·y/z + cy``."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self):
        for k in ("fx", "fy", "cx", "cy"):
            v = getattr(self, k)
            if not math.isfinite(v):
                raise SoftlabError(f"camera intrinsics: {k} must be finite, got {v!r}")
        if self.width < 2 or self.height < 2 or self.width > 8192 or self.height > 8192:
            raise SoftlabError(f"camera intrinsics: size {self.width}×{self.height} outside 2…8192 pixels")
        if self.fx <= 0 or self.fy <= 0:
            raise SoftlabError(f"camera intrinsics: focal lengths must be positive, got fx={self.fx}, fy={self.fy}")

    @classmethod
    def from_fov(cls, width: int, height: int, fovy_deg: float) -> "Intrinsics":
        """Square pixels, principal point at the image centre, vertical field of view ``fovy_deg``."""
        if not (math.isfinite(fovy_deg) and 1.0 <= fovy_deg <= 170.0):
            raise SoftlabError(f"camera: fovy must be in 1…170°, got {fovy_deg!r}")
        f = 0.5 * height / math.tan(math.radians(fovy_deg) / 2.0)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def deproject(self, u, v, depth) -> np.ndarray:
        """Camera-frame points (…, 3) of pixels (u, v) at ``depth`` metres."""
        u, v, depth = np.asarray(u, float), np.asarray(v, float), np.asarray(depth, float)
        return np.stack([(u - self.cx) / self.fx * depth, (v - self.cy) / self.fy * depth, depth], axis=-1)

    def project(self, p_cam) -> np.ndarray:
        """Pixels (…, 2) of camera-frame points (…, 3)."""
        p = np.asarray(p_cam, float)
        return np.stack([self.fx * p[..., 0] / p[..., 2] + self.cx, self.fy * p[..., 1] / p[..., 2] + self.cy], axis=-1)


def check_depth(depth, intrinsics: Intrinsics | None = None, *, what: str = "depth image") -> np.ndarray:
    """A depth image as float32 (h, w), refused with a SoftlabError when not finite, negative or mis-sized."""
    d = np.asarray(depth)
    if d.ndim != 2 or d.size == 0:
        raise SoftlabError(f"{what}: expected a 2-D array, got shape {d.shape}")
    if not np.issubdtype(d.dtype, np.number):
        raise SoftlabError(f"{what}: expected numbers, got dtype {d.dtype}")
    d = d.astype(np.float32, copy=False)
    if not np.all(np.isfinite(d)):
        raise SoftlabError(f"{what}: {int(np.count_nonzero(~np.isfinite(d)))} pixels are NaN or infinite "
                           "(a pixel with no return is 0)")
    if np.any(d < 0):
        raise SoftlabError(f"{what}: negative depths")
    if intrinsics is not None and d.shape != (intrinsics.height, intrinsics.width):
        raise SoftlabError(f"{what}: shape {d.shape} does not match the intrinsics "
                           f"({intrinsics.height}, {intrinsics.width})")
    return d


@dataclass(frozen=True)
class Grasp2D:
    """A planar parallel-jaw grasp in the image: centre pixel, jaw axis angle (rad, image plane, from +u
    towards +v), depth of the grasp centre (m, camera z), jaw width (m) and quality in [0, 1]."""

    u: float
    v: float
    angle: float
    depth: float
    width: float
    quality: float


@dataclass(frozen=True)
class PlannedGrasp:
    """A planned grasp in the world frame: ``center`` (m), ``axis`` the unit jaw axis (horizontal for a
    top-down grasp), ``approach`` the unit approach direction (down, −z, for a top-down grasp), ``width``
    the estimated actual width of the object between the jaws (m, §1.2.1)."""

    grasp: Grasp2D
    center: np.ndarray
    axis: np.ndarray
    approach: np.ndarray
    width: float
    quality: float
    candidates: int = 0
    info: dict = field(default_factory=dict)
