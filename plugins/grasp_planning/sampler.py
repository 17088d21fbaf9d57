"""The antipodal depth-image grasp sampler of Dex-Net 2.0 and the jaws closing along a grasp line.

Facts.md ("Grasp planning"): the depth image is Gaussian-smoothed, pixels whose depth gradient exceeds
0.0025 (m per pixel) are edge pixels, their 2-D surface normals are the gradient's direction (it points
from the nearer surface to the farther one, i.e. out of the object), and a pair of edge pixels is a
candidate when its normals are within the friction cone of each other (μ = 0.8, half-angle atan μ),
the line joining them lies inside both cones, and their distance fits the jaw width. Everything is
vectorised (the pairwise tests are one n×n matrix product); ``benchmarks/bench_ch1_planner.py``
sets it beside a Python-loop reference.

:func:`close_jaws` closes a parallel-jaw gripper along candidate lines (the planner's and the quality
functions' shared model of a top-down grasp): the jaw plane is ``depth_offset`` below the highest
point between the jaw tips (kept ``clearance`` above the surface the tips stand over); the jaws start
at ± half the jaw width and stop at the first pixel nearer than the jaw plane (sub-pixel, by linear
interpolation of the depth profile); a tip that starts inside the object lands on it (no grasp).

Which pixels belong to objects comes from the camera pose: a pixel whose world height (z up, origin on
the table top) exceeds ``min_height`` is an object pixel; only edges next to object pixels are used
(Dex-Net's segmentation mask), so the table's own border is never grasped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from softlab.errors import SoftlabError

from .camera import Intrinsics, check_depth


#: the jaw opening in pixels is followed no nearer than this depth (m), and a speck (fewer than this
#: fraction of the pixels) nearer than the rest does not set it: both bound the profiles' length
NEAR_DEPTH = 0.1
NEAR_QUANTILE = 0.001


@dataclass(frozen=True)
class DepthScene:
    """A depth image prepared for planning (arrays (h, w); depths in m along the camera's z)."""

    depth: np.ndarray  # float32; no-return pixels filled with the nearest return (Dex-Net inpaints too)
    smooth: np.ndarray  # Gaussian-smoothed depth
    gu: np.ndarray  # gradient of ``smooth`` along u (columns), m per pixel
    gv: np.ndarray  # gradient of ``smooth`` along v (rows)
    valid: np.ndarray  # bool: the pixel had a return
    height: np.ndarray  # world height of the pixel's point (m); 0 where no return
    objects: np.ndarray  # bool: higher than min_height above the table
    K: Intrinsics
    pose: np.ndarray  # 4×4 world-from-camera
    near: float = NEAR_DEPTH  # the nearest depth that counts (m): see :func:`near_depth`

    def to_world(self, p_cam: np.ndarray) -> np.ndarray:
        p = np.asarray(p_cam, float)
        return p @ self.pose[:3, :3].T + self.pose[:3, 3]


def check_pose(camera_pose, what: str = "camera_pose") -> np.ndarray:
    """A 4×4 rigid transform (finite, orthonormal rotation, last row 0 0 0 1), or a SoftlabError."""
    T = np.asarray(camera_pose, dtype=float)
    if T.shape != (4, 4):
        raise SoftlabError(f"{what}: expected a 4×4 matrix, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise SoftlabError(f"{what}: not finite")
    R = T[:3, :3]
    if not (np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0
            and np.allclose(T[3], [0, 0, 0, 1])):
        raise SoftlabError(f"{what}: not a rigid transform (rotation must be orthonormal, last row 0 0 0 1)")
    return T


def prepare(depth, K: Intrinsics, camera_pose, *, sigma: float = 1.0, min_height: float = 0.005) -> DepthScene:
    """Check the inputs and compute what sampling and scoring read: filled, smoothed depth, gradients,
    world heights and the object mask."""
    from scipy import ndimage

    if not isinstance(K, Intrinsics):
        raise SoftlabError(f"camera intrinsics must be an Intrinsics, got {type(K).__name__}")
    d = check_depth(depth, K)
    T = check_pose(camera_pose)
    valid = d > 0
    if valid.any() and not valid.all():
        idx = ndimage.distance_transform_edt(~valid, return_distances=False, return_indices=True)
        filled = d[tuple(idx)]
    else:
        filled = d.copy()
    smooth = ndimage.gaussian_filter(filled, sigma=sigma, mode="nearest") if sigma > 0 else filled.copy()
    gv, gu = np.gradient(smooth)
    vv, uu = np.mgrid[0 : K.height, 0 : K.width]
    p = K.deproject(uu, vv, filled)
    height = np.where(valid, p @ T[2, :3] + T[2, 3], 0.0)
    objects = valid & (height > min_height)
    near = float(np.quantile(filled, NEAR_QUANTILE))
    return DepthScene(filled.astype(np.float32), smooth.astype(np.float32), gu.astype(np.float32),
                      gv.astype(np.float32), valid, height, objects, K, T, max(near, NEAR_DEPTH))


def edge_pixels(scene: DepthScene, *, grad_thresh: float = 0.0025) -> tuple[np.ndarray, np.ndarray]:
    """Edge pixels (n, 2) as (u, v) and their unit outward normals (n, 2), next to object pixels."""
    from scipy import ndimage

    mag = np.hypot(scene.gu, scene.gv)
    near = ndimage.binary_dilation(scene.objects, iterations=2)
    vs, us = np.nonzero((mag > grad_thresh) & near & scene.valid)
    n = np.stack([scene.gu[vs, us], scene.gv[vs, us]], axis=-1) / mag[vs, us, None]
    return np.stack([us, vs], axis=-1).astype(float), n


def antipodal_pairs(scene: DepthScene, *, width: float, friction: float = 0.8, grad_thresh: float = 0.0025,
                    max_edge_pixels: int = 1500, rng: np.random.Generator | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Antipodal pairs of edge pixels: (p1 (m, 2), p2 (m, 2)) in pixels (u, v).

    A pair qualifies when n1·n2 < −cos(atan μ) (opposed normals), the line p2→p1 is within atan μ of n1
    and p1→p2 within atan μ of n2, and the metric distance at the nearer pixel's depth is below
    ``width``. When there are more than ``max_edge_pixels`` edge pixels, that many are drawn (``rng``),
    which bounds the n×n tests.
    """
    pts, nrm = edge_pixels(scene, grad_thresh=grad_thresh)
    if len(pts) > max_edge_pixels:
        if rng is None:
            raise SoftlabError("antipodal_pairs: an rng is needed to subsample the edge pixels")
        keep = np.sort(rng.choice(len(pts), max_edge_pixels, replace=False))
        pts, nrm = pts[keep], nrm[keep]
    cos_cone = math.cos(math.atan(friction))
    opposed = np.triu(nrm @ nrm.T < -cos_cone, 1)
    i, j = np.nonzero(opposed)
    d = pts[i] - pts[j]
    dist = np.hypot(d[:, 0], d[:, 1])
    z_edge = scene.smooth[pts[:, 1].astype(int), pts[:, 0].astype(int)]
    z = np.minimum(z_edge[i], z_edge[j])
    metric = np.hypot(d[:, 0] / scene.K.fx, d[:, 1] / scene.K.fy) * z
    ok = (dist > 0) & (metric < width)
    i, j, d, dist = i[ok], j[ok], d[ok], dist[ok]
    v = d / dist[:, None]  # from p2 to p1: out of the object at p1, into it at p2
    in_cones = (np.sum(nrm[i] * v, axis=1) > cos_cone) & (np.sum(nrm[j] * -v, axis=1) > cos_cone)
    return pts[i[in_cones]], pts[j[in_cones]]


def antipodal_pairs_reference(scene: DepthScene, *, width: float, friction: float = 0.8,
                              grad_thresh: float = 0.0025) -> tuple[np.ndarray, np.ndarray]:
    """The same pairs as :func:`antipodal_pairs` (without subsampling), one pair at a time in Python loops:
    the reference the tests and ``bench_ch1_planner`` check the vectorised sampler against."""
    pts, nrm = edge_pixels(scene, grad_thresh=grad_thresh)
    cos_cone = math.cos(math.atan(friction))
    out1, out2 = [], []
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            if float(nrm[i] @ nrm[j]) >= -cos_cone:
                continue
            du, dv = pts[i, 0] - pts[j, 0], pts[i, 1] - pts[j, 1]
            dist = math.hypot(du, dv)
            z = min(scene.smooth[int(pts[i, 1]), int(pts[i, 0])], scene.smooth[int(pts[j, 1]), int(pts[j, 0])])
            if dist == 0 or math.hypot(du / scene.K.fx, dv / scene.K.fy) * z >= width:
                continue
            if (nrm[i, 0] * du + nrm[i, 1] * dv) / dist > cos_cone and -(nrm[j, 0] * du + nrm[j, 1] * dv) / dist > cos_cone:
                out1.append(pts[i])
                out2.append(pts[j])
    return np.reshape(out1, (-1, 2)), np.reshape(out2, (-1, 2))


def pair_grasps(p1: np.ndarray, p2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grasp centres (u, v) and jaw angles in [0, π) of pixel pairs."""
    c = 0.5 * (p1 + p2)
    a = np.mod(np.arctan2(p2[:, 1] - p1[:, 1], p2[:, 0] - p1[:, 0]), np.pi)
    return c[:, 0], c[:, 1], a


@dataclass(frozen=True)
class Jaws:
    """The parallel jaws closed along n candidate lines (arrays (n,); pixels, metres, radians)."""

    ok: np.ndarray  # bool: both jaws found the object and neither tip landed on it
    z: np.ndarray  # depth of the jaw plane (camera z, m)
    s1: np.ndarray  # contact positions along the line from the given centre (px), s1 < s2
    s2: np.ndarray
    half_px: np.ndarray  # half the jaw opening in pixels at z
    width: np.ndarray  # distance between the contacts (m)
    cos1: np.ndarray  # cosine between each contact's outward normal and the jaw pushing on it
    cos2: np.ndarray


def _axis_focal(K: Intrinsics, angle: np.ndarray) -> np.ndarray:
    """Pixels per (metre / depth) along an image direction: the focal length seen along the jaw axis."""
    return 1.0 / np.hypot(np.cos(angle) / K.fx, np.sin(angle) / K.fy)


def close_jaws(scene: DepthScene, u, v, angle, *, width: float, depth_offset: float = 0.015,
               clearance: float = 0.005, step: float = 0.5, noise: np.ndarray | None = None) -> Jaws:
    """Close parallel jaws of opening ``width`` (m) along lines through (u, v) at ``angle`` (see the module
    docstring). ``noise`` (n, S) is added to the sampled depth profiles (Monte-Carlo robustness);
    S = :func:`profile_steps`."""
    from scipy import ndimage

    u, v, angle = (np.atleast_1d(np.asarray(x, float)) for x in (u, v, angle))
    n = len(u)
    f_axis = _axis_focal(scene.K, angle)
    s = profile_offsets(scene, width, step)
    ca, sa = np.cos(angle), np.sin(angle)
    uu = u[:, None] + s[None, :] * ca[:, None]
    vv = v[:, None] + s[None, :] * sa[:, None]
    prof = ndimage.map_coordinates(scene.depth, [vv.ravel(), uu.ravel()], order=1, mode="nearest").reshape(n, -1)
    if noise is not None:
        prof = prof + noise
    # first pass: the jaw opening in pixels at the highest point between the tips seen from the nearest
    # depth in the image (an upper bound), then the jaw plane and the opening at the jaw plane
    half0 = 0.5 * width * f_axis[:, None] / near_depth(scene)
    inside0 = np.abs(s)[None, :] <= half0
    z_top = np.where(inside0, prof, np.inf).min(axis=1)
    half = 0.5 * width * f_axis / np.maximum(z_top, 1e-3)
    inside = np.abs(s)[None, :] <= half[:, None]
    z_top = np.where(inside, prof, np.inf).min(axis=1)
    k_lo = np.argmax(inside, axis=1)  # first and last sample inside the opening: the jaw tips
    k_hi = inside.shape[1] - 1 - np.argmax(inside[:, ::-1], axis=1)
    rows = np.arange(n)
    z_tips = np.minimum(prof[rows, k_lo], prof[rows, k_hi])
    z = np.minimum(z_top + depth_offset, z_tips - clearance)
    ok = z > z_top
    occ = (prof < z[:, None]) & inside
    ok &= ~occ[rows, k_lo] & ~occ[rows, k_hi] & occ.any(axis=1)
    k1 = np.argmax(occ, axis=1)
    k2 = occ.shape[1] - 1 - np.argmax(occ[:, ::-1], axis=1)
    k1p = np.maximum(k1 - 1, 0)
    k2n = np.minimum(k2 + 1, occ.shape[1] - 1)

    def crossing(k_out, k_in):
        a, b = prof[rows, k_out], prof[rows, k_in]
        frac = np.clip((a - z) / np.where(a - b > 1e-9, a - b, 1.0), 0.0, 1.0)
        return s[k_out] + frac * (s[k_in] - s[k_out])

    s1, s2 = crossing(k1p, k1), crossing(k2n, k2)
    z_in = 0.5 * (prof[rows, k1] + prof[rows, k2])
    w = (s2 - s1) * z_in / f_axis
    cu1, cv1 = u + s1 * ca, v + s1 * sa
    cu2, cv2 = u + s2 * ca, v + s2 * sa
    g = [ndimage.map_coordinates(img, [np.r_[cv1, cv2], np.r_[cu1, cu2]], order=1, mode="nearest")
         for img in (scene.gu, scene.gv)]
    gn = np.hypot(g[0], g[1])
    safe = np.where(gn > 1e-9, gn, 1.0)
    nu, nv = g[0] / safe, g[1] / safe
    # jaw 1 pushes along +axis, so contact 1's outward normal should point along −axis; contact 2's along +axis
    cos1 = np.where(gn[:n] > 1e-9, -(nu[:n] * ca + nv[:n] * sa), -1.0)
    cos2 = np.where(gn[n:] > 1e-9, nu[n:] * ca + nv[n:] * sa, -1.0)
    return Jaws(ok, z, s1, s2, half, w, cos1, cos2)


def near_depth(scene: DepthScene) -> float:
    """The depth that sets the widest jaw opening in pixels (the length of the sampled profiles)."""
    return scene.near


def profile_offsets(scene: DepthScene, width: float, step: float = 0.5) -> np.ndarray:
    """The sample positions (px) along a jaw line: enough for the widest opening in this image."""
    f = max(scene.K.fx, scene.K.fy)
    half = 0.5 * width * f / near_depth(scene) + 2 * step
    k = int(math.ceil(half / step))
    return np.arange(-k, k + 1) * step


def profile_steps(scene: DepthScene, width: float, step: float = 0.5) -> int:
    return len(profile_offsets(scene, width, step))
