"""The overhead depth camera of the tabletop by ray casting (``mujoco.mj_multiRay``: no OpenGL), and depth files.

One ray per pixel from the camera's centre through the pixel (pinhole intrinsics of
:class:`softlab_plugins.grasp_planning.camera.Intrinsics`). The rays are not normalised: each has
unit length along the optical axis, so the distance mj_multiRay returns *is* the depth along the
camera's z (the convention of the planner: a flat table at height h reads h at every pixel, while
the range along the ray is h / cos of the pixel's angle off the axis). A pixel with no hit, or
beyond ``max_range``, reads 0. Gaussian noise of σ ``noise`` (m) is added to the pixels that hit,
from the generator the world seeds per trial (a depth sensor's noise; clipped at 0).

Depth files: ``save_depth_npy`` (float32 metres) and ``save_depth_png`` (16-bit grey, millimetres,
the ROS ``16UC1`` convention; 0 stays 0; a depth beyond 65.535 m is refused), and their readers.
The PNG is written with zlib alone, so no imaging library is needed to export a trial's images.
A trial records its image as the stream ``depth``, one row per image row (``v``, then ``u0`` … ``u<w-1>``,
the tabletop_grasp method's layout); :func:`depth_from_rows` puts it back together for these writers.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from softlab.errors import SoftlabError
from softlab_plugins.grasp_planning.camera import Intrinsics, check_depth


def look_down_pose(x: float, y: float, height: float, yaw: float = 0.0) -> np.ndarray:
    """4×4 world-from-camera of a camera at (x, y, height) looking straight down (OpenCV frame):
    image x along the world's x rotated by ``yaw``, image y along −y, optical axis −z."""
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])
    T[:3, 3] = (x, y, height)
    return T


class DepthCamera:
    """A pinhole depth camera in a MuJoCo scene (``model``, ``data``): ``capture()`` casts one ray per pixel."""

    def __init__(self, model, data, intrinsics: Intrinsics, camera_pose: np.ndarray, *, noise: float = 0.0,
                 max_range: float = 3.0, rng: np.random.Generator | None = None, exclude_body: int = -1):
        import mujoco

        self._mj = mujoco
        self.model, self.data = model, data
        self.intrinsics = intrinsics
        self.noise = float(noise)
        self.max_range = float(max_range)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.exclude_body = int(exclude_body)
        self.set_pose(camera_pose)

    def set_pose(self, camera_pose: np.ndarray) -> None:
        T = np.asarray(camera_pose, float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise SoftlabError("depth camera: camera_pose must be a finite 4×4 matrix")
        self.camera_pose = T.copy()
        K = self.intrinsics
        u, v = np.meshgrid(np.arange(K.width, dtype=float), np.arange(K.height, dtype=float))
        rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], axis=-1).reshape(-1, 3)
        self._dirs = np.ascontiguousarray(rays @ T[:3, :3].T).reshape(-1)  # z-unit rays in the world
        self._norm = np.linalg.norm(rays, axis=1)
        self._origin = np.ascontiguousarray(T[:3, 3])
        n = K.width * K.height
        self._dist = np.zeros(n)
        self._geom = np.zeros(n, dtype=np.int32)

    def cast(self) -> tuple[np.ndarray, np.ndarray]:
        """(depth along the optical axis, geom id) per pixel, noise-free; depth −1 and id −1 where nothing is hit."""
        K = self.intrinsics
        self._mj.mj_multiRay(self.model, self.data, self._origin, self._dirs, None, 1, self.exclude_body,
                             self._geom, self._dist, None, K.width * K.height, self.max_range)
        return self._dist.reshape(K.height, K.width).copy(), self._geom.reshape(K.height, K.width).copy()

    def ranges(self) -> np.ndarray:
        """Distance along each pixel's ray (m, noise-free; 0 = no hit)."""
        d, _ = self.cast()
        r = d * self._norm.reshape(d.shape)
        return np.where(d > 0, r, 0.0)

    def capture(self) -> np.ndarray:
        """A depth image: float32 (height, width) metres along the camera's z, 0 = no return."""
        d, _ = self.cast()
        hit = (d > 0) & (d <= self.max_range)
        if self.noise > 0:
            d = d + self.rng.normal(0.0, self.noise, d.shape)
        return np.where(hit, np.maximum(d, 0.0), 0.0).astype(np.float32)


# -- files -------------------------------------------------------------------------------------------
def save_depth_npy(path: str | Path, depth) -> Path:
    """Write a depth image as float32 metres (.npy)."""
    d = check_depth(depth)
    path = Path(path)
    np.save(path, d.astype(np.float32), allow_pickle=False)
    return path


def depth_from_rows(rows) -> np.ndarray:
    """The depth image (float32, metres) of a recorded ``depth`` stream: a mapping or DataFrame with the
    columns ``v`` (the image row) and ``u0`` … ``u<w-1>``, one row per image row (one capture)."""
    cols = {str(k): np.asarray(rows[k], float) for k in (rows.columns if hasattr(rows, "columns") else rows)}
    us = sorted((int(k[1:]), k) for k in cols if k[:1] == "u" and k[1:].isdigit())
    if "v" not in cols or not us or [i for i, _ in us] != list(range(len(us))):
        raise SoftlabError("a depth stream has the columns v, u0 … u<w-1> (one row per image row)")
    v = cols["v"]
    if v.size == 0 or not np.all(np.isfinite(v)) or not np.array_equal(np.sort(v), np.arange(v.size)):
        raise SoftlabError(f"the depth stream's rows v are not 0 … {v.size - 1} once each (one capture)")
    img = np.column_stack([cols[k] for _, k in us])[np.argsort(v)]
    return check_depth(img, what="the recorded depth stream")


def load_depth_npy(path: str | Path) -> np.ndarray:
    try:
        d = np.load(Path(path), allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise SoftlabError(f"{path}: not a depth .npy file ({exc})") from None
    return check_depth(d, what=str(path))


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack("!I", len(data)) + kind + data + struct.pack("!I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def save_depth_png(path: str | Path, depth) -> Path:
    """Write a depth image as a 16-bit greyscale PNG of millimetres (0 = no return), rounded to 1 mm."""
    d = check_depth(depth)
    mm = np.rint(d.astype(np.float64) * 1000.0)
    if mm.size and mm.max() > 65535:
        raise SoftlabError(f"{path}: depth {float(d.max()):.3f} m does not fit a 16-bit millimetre PNG (≤ 65.535 m)")
    h, w = mm.shape
    rows = np.zeros((h, 1 + 2 * w), dtype=np.uint8)  # filter byte 0, then big-endian uint16 pixels
    rows[:, 1:] = mm.astype(">u2").view(np.uint8).reshape(h, 2 * w)
    png = (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack("!IIBBBBB", w, h, 16, 0, 0, 0, 0))
           + _chunk(b"IDAT", zlib.compress(rows.tobytes(), 6)) + _chunk(b"IEND", b""))
    path = Path(path)
    path.write_bytes(png)
    return path


def load_depth_png(path: str | Path) -> np.ndarray:
    """Read a 16-bit greyscale millimetre PNG written by :func:`save_depth_png` (float32 metres)."""
    raw = Path(path).read_bytes()
    if raw[:8] != b"\x89PNG\r\n\x1a\n":
        raise SoftlabError(f"{path}: not a PNG file")
    pos, idat, head = 8, b"", None
    while pos + 8 <= len(raw):
        (n,), kind = struct.unpack("!I", raw[pos:pos + 4]), raw[pos + 4:pos + 8]
        data = raw[pos + 8:pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            head = struct.unpack("!IIBBBBB", data)
        elif kind == b"IDAT":
            idat += data
        elif kind == b"IEND":
            break
    if head is None or head[2:] != (16, 0, 0, 0, 0):
        raise SoftlabError(f"{path}: not a 16-bit greyscale PNG without interlacing (a depth PNG in mm)")
    w, h = head[0], head[1]
    rows = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(h, 1 + 2 * w)
    if np.any(rows[:, 0] != 0):
        raise SoftlabError(f"{path}: PNG row filters other than 'none' are not read here "
                           "(write it with save_depth_png)")
    return (rows[:, 1:].copy().view(">u2").astype(np.float32) / 1000.0).reshape(h, w)
