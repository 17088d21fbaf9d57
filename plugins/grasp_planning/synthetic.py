"""Synthetic overhead depth images of boxes and lying cylinders on the table, for the planner's tests and
benchmark (and to try ``softlab cs plan-grasp`` without a camera).

Each pixel's ray (the pinhole model, ``Intrinsics.deproject``) is intersected exactly with the table
plane (z = 0) and the shapes; no MuJoCo, so the planner's checks stand on their own.
"""

from __future__ import annotations

import numpy as np

from .camera import Intrinsics
from .planner import top_down_pose

HEIGHT = 0.6  # camera above the table (m), inside the thesis's 55-70 cm


def camera(width=160, height=120, fovy=45.0, cam_height=HEIGHT):
    """(Intrinsics, world-from-camera pose) of a camera looking straight down at the table's centre."""
    return Intrinsics.from_fov(width, height, fovy), top_down_pose(cam_height)


def _rays(K, pose):
    vv, uu = np.mgrid[0 : K.height, 0 : K.width]
    d_cam = K.deproject(uu, vv, np.ones_like(uu, float))  # z = 1: the depth along a ray is its parameter
    return pose[:3, 3], d_cam @ pose[:3, :3].T


def _to_object(o, d, centre, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])  # world-from-object
    return (o - centre) @ R, d @ R


def render(K, pose, shapes):
    """Depth image (float32) of the table and ``shapes``: dicts ``kind`` = "box" (size (3,), centre
    (x, y), yaw) or "cylinder" (radius, length, centre (x, y), yaw: its axis along object x, lying)."""
    o, d = _rays(K, pose)
    t = np.where(d[..., 2] < 0, -o[2] / np.where(d[..., 2] < 0, d[..., 2], -1.0), np.inf)  # the table
    for sh in shapes:
        if sh["kind"] == "box":
            half = np.asarray(sh["size"], float) / 2
            centre = np.array([*sh["centre"], half[2]])
            oo, dd = _to_object(o, d, centre, sh.get("yaw", 0.0))
            with np.errstate(divide="ignore", invalid="ignore"):
                t1 = (-half - oo) / dd
                t2 = (half - oo) / dd
            tn = np.nanmax(np.minimum(t1, t2), axis=-1)
            tf = np.nanmin(np.maximum(t1, t2), axis=-1)
            hit = (tn <= tf) & (tn > 0)
        else:
            r, L = float(sh["radius"]), float(sh["length"])
            centre = np.array([*sh["centre"], r])
            oo, dd = _to_object(o, d, centre, sh.get("yaw", 0.0))
            # |(p_y, p_z)| = r with p = oo + t dd, and |p_x| <= L/2 (caps ignored: seen from above they hide)
            a = dd[..., 1] ** 2 + dd[..., 2] ** 2
            b = 2 * (oo[1] * dd[..., 1] + oo[2] * dd[..., 2])
            c = oo[1] ** 2 + oo[2] ** 2 - r * r
            disc = b * b - 4 * a * c
            tn = (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a)
            x = oo[0] + tn * dd[..., 0]
            hit = (disc >= 0) & (np.abs(x) <= L / 2) & (tn > 0)
        t = np.where(hit & (tn < t), tn, t)
    depth = np.where(np.isfinite(t), t * 1.0, 0.0)  # d has unit camera z, so t is the camera depth
    return depth.astype(np.float32)


def world_to_pixel(K, pose, p_world):
    """Pixels (u, v) of world points (the pinhole model, ``Intrinsics.project``)."""
    p = (np.asarray(p_world, float) - pose[:3, 3]) @ pose[:3, :3]
    return K.project(p)
