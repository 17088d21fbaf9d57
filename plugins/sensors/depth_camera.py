"""The ``depth_camera`` device: an overhead depth image, from the simulated world (sim) or a ROS camera (real).

Both backends offer ``capture() -> float32 (height, width)`` metres along the optical axis, 0 = no
return; ``intrinsics`` (:class:`softlab_plugins.grasp_planning.camera.Intrinsics`) and ``camera_pose``
(4×4 world-from-camera, OpenCV frame: x right, y down, z forward).

sim: the world's ray-cast camera (``world.sim.depth_camera``: the ch. 1 ``tabletop`` world's), with
the world's resolution, field of view, height and noise.

real: ``sensor_msgs/Image`` and ``sensor_msgs/CameraInfo`` over rosbridge v2 (the link of
:mod:`softlab_plugins.rosbridge`), as an Xtion / RealSense driver publishes them
(``/camera/depth/image_raw``, ``/camera/depth/camera_info``). An image is checked field by field
before it counts: ``height``/``width`` (1…8192), ``encoding`` ``32FC1`` (metres) or ``16UC1``
(millimetres), ``is_bigendian``, ``step`` ≥ width × pixel size, ``data`` (base64, or a list of
bytes) exactly ``step × height`` bytes. Per REP 118 a 16UC1 pixel of 0, and a 32FC1 NaN or ±Inf,
mean "no return" and read 0 (``nonfinite: refuse`` refuses them instead); a depth below 0 or beyond
``max_depth_m`` is refused. CameraInfo gives K (``K`` in ROS 1, ``k`` in ROS 2): nine finite
numbers, positive focal lengths, no skew, for the image's size (the distortion D is not applied:
subscribe to the driver's rectified depth, e.g. ``image_rect_raw``). A refused message is a
``DeviceFault(kind="reading")`` naming it until a valid one comes; no image for
``stale_timeout_s`` is ``kind="stale"``; a closed link ``kind="connection"``. The camera's pose on
the table (the extrinsic calibration) is an option (``position``, ``quaternion`` w x y z).
"""

from __future__ import annotations

import base64
import binascii
import json
import math
import threading
import time
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from softlab.lazyimport import module
from softlab.errors import DeviceFault, SoftlabError
from softlab.hardware.interfaces import DevicePlugin, Endpoint
from softlab_plugins.rosbridge import (
    MalformedMessage, check_ros_name, check_ws_url, close_link, connect, parse_op, receive_loop,
)
from softlab_plugins.simworld import need_sim

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

ENCODINGS = {"32FC1": 4, "16UC1": 2}
MAX_PIXELS = 8192


class SimDepthCamera:
    """The world's ray-cast camera (looked up at each call: the world rebuilds its scene per object)."""

    QUERIES = ("capture",)  # a read: the limit guard passes it (softlab.hardware.limits)

    def __init__(self, sim: Any):
        if getattr(sim, "depth_camera", None) is None:
            raise SoftlabError("the sim backend of 'depth_camera' needs a world with a depth camera",
                               hint="use the tabletop world: `world: {plugin: tabletop}`")
        self.sim = sim

    def capture(self) -> np.ndarray:
        return self.sim.depth_camera.capture()

    @property
    def intrinsics(self):
        return self.sim.depth_camera.intrinsics

    @property
    def camera_pose(self) -> np.ndarray:
        return self.sim.depth_camera.camera_pose.copy()

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        pass


# -- messages ------------------------------------------------------------------------------------
def _int(msg: dict, key: str, lo: int, hi: int, where: str) -> int:
    v = msg.get(key)
    if isinstance(v, bool) or not isinstance(v, int):
        raise MalformedMessage(f"{where}.{key} is not an integer ({v!r})")
    if not lo <= v <= hi:
        raise MalformedMessage(f"{where}.{key} = {v} is outside {lo}…{hi}")
    return v


def _bytes(data: Any, where: str) -> bytes:
    if isinstance(data, str):
        try:
            return base64.b64decode(data, validate=True)
        except (binascii.Error, ValueError):
            raise MalformedMessage(f"{where}.data is not base64") from None
    if isinstance(data, list):
        if not all(isinstance(b, int) and not isinstance(b, bool) and 0 <= b <= 255 for b in data):
            raise MalformedMessage(f"{where}.data is a list but not of bytes (0…255)")
        return bytes(data)
    raise MalformedMessage(f"{where}.data is neither base64 nor a list of bytes")


def depth_from_image(msg: Any, *, max_depth: float = 10.0, nonfinite: str = "no_return") -> np.ndarray:
    """float32 metres (0 = no return) from a sensor_msgs/Image dict; MalformedMessage unless it is a depth image."""
    where = "image"
    if not isinstance(msg, dict):
        raise MalformedMessage("the image message is not an object")
    h = _int(msg, "height", 1, MAX_PIXELS, where)
    w = _int(msg, "width", 1, MAX_PIXELS, where)
    enc = msg.get("encoding")
    if enc not in ENCODINGS:
        raise MalformedMessage(f"image.encoding {enc!r} is not a depth encoding softlab reads (32FC1 or 16UC1)")
    size = ENCODINGS[enc]
    big = msg.get("is_bigendian", 0)
    if big not in (0, 1, True, False):
        raise MalformedMessage(f"image.is_bigendian {big!r} is not 0 or 1")
    step = _int(msg, "step", w * size, w * size * 16, where)
    raw = _bytes(msg.get("data"), where)
    if len(raw) != step * h:
        raise MalformedMessage(f"image.data has {len(raw)} bytes, not step × height = {step} × {h} = {step * h}")
    dtype = np.dtype((">" if big else "<") + ("f4" if enc == "32FC1" else "u2"))
    rows = np.frombuffer(raw, dtype=np.uint8).reshape(h, step)[:, :w * size]
    px = rows.copy().view(dtype).reshape(h, w)
    if enc == "16UC1":
        depth = px.astype(np.float64) / 1000.0  # mm; 0 stays 0 (no return)
    else:
        depth = px.astype(np.float64)
        bad = ~np.isfinite(depth)
        if bad.any():
            if nonfinite == "refuse":
                raise MalformedMessage(f"image has {int(bad.sum())} NaN or infinite pixels (nonfinite: refuse)")
            depth[bad] = 0.0  # REP 118: NaN no return, +Inf too far, -Inf too near
        if np.any(depth < 0):
            raise MalformedMessage(f"image has negative depths (min {float(depth.min()):.4g} m)")
    if depth.size and float(depth.max()) > max_depth:
        raise MalformedMessage(f"image has depths up to {float(depth.max()):.4g} m, beyond max_depth_m = {max_depth:g}")
    return depth.astype(np.float32)


def intrinsics_from_info(msg: Any):
    """Intrinsics from a sensor_msgs/CameraInfo dict (K of ROS 1 or k of ROS 2); MalformedMessage when not sane."""
    from softlab_plugins.grasp_planning.camera import Intrinsics

    if not isinstance(msg, dict):
        raise MalformedMessage("the camera_info message is not an object")
    h = _int(msg, "height", 1, MAX_PIXELS, "camera_info")
    w = _int(msg, "width", 1, MAX_PIXELS, "camera_info")
    K = msg.get("K", msg.get("k"))
    if not isinstance(K, list) or len(K) != 9:
        raise MalformedMessage("camera_info has no K (nine numbers)")
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in K):
        raise MalformedMessage(f"camera_info.K has a number that is not finite: {K}")
    fx, skew, cx, _, fy, cy, a, b, c = (float(v) for v in K)
    if fx <= 0 or fy <= 0:
        raise MalformedMessage(f"camera_info.K has focal lengths fx = {fx:g}, fy = {fy:g} (must be > 0)")
    if abs(skew) > 1e-9 or abs(a) > 1e-9 or abs(b) > 1e-9 or abs(c - 1.0) > 1e-9:
        raise MalformedMessage(f"camera_info.K is not a pinhole matrix without skew: {K}")
    if not (-w <= cx <= 2 * w and -h <= cy <= 2 * h):
        raise MalformedMessage(f"camera_info.K's principal point ({cx:g}, {cy:g}) is far outside the {w}×{h} image")
    try:
        return Intrinsics(w, h, fx, fy, cx, cy)
    except SoftlabError as exc:
        raise MalformedMessage(str(exc)) from None


# -- the real backend ---------------------------------------------------------------------------------
class RosbridgeDepthOptions(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    url: str = Field("ws://localhost:9090", description="rosbridge v2 websocket URL (ws:// or wss://)")
    image_topic: str = Field("/camera/depth/image_raw", description="sensor_msgs/Image, 32FC1 (m) or 16UC1 (mm)")
    info_topic: str = Field("/camera/depth/camera_info", description="sensor_msgs/CameraInfo (K)")
    position: tuple[float, float, float] = Field((0.0, 0.0, 0.6), description="m, the camera in the table's frame")
    quaternion: tuple[float, float, float, float] = Field((0.0, 1.0, 0.0, 0.0), description=(
        "w x y z of the camera (OpenCV frame) in the table's frame; the default looks straight down"))
    max_depth_m: float = Field(10.0, gt=0, le=100, description="a pixel beyond this refuses the image")
    nonfinite: Literal["no_return", "refuse"] = Field("no_return", description=(
        "32FC1 NaN/Inf pixels: 0 (REP 118: no return) or refuse the image"))
    connect_timeout_s: float = Field(3.0, gt=0, le=60)
    stale_timeout_s: float = Field(1.0, gt=0, le=60, description="s without an image before capture() faults")

    _url = field_validator("url")(classmethod(lambda cls, v: check_ws_url(v)))
    _topics = field_validator("image_topic", "info_topic")(classmethod(lambda cls, v: check_ros_name(v)))

    @field_validator("position")
    @classmethod
    def _near(cls, v):
        if max(abs(x) for x in v) > 10:
            raise ValueError("the camera must be within 10 m of the table's origin")
        return v

    @field_validator("quaternion")
    @classmethod
    def _unit(cls, v):
        n = math.sqrt(sum(x * x for x in v))
        if not 0.95 <= n <= 1.05:
            raise ValueError(f"not a unit quaternion (norm {n:.3g})")
        return v

    def pose(self) -> np.ndarray:
        from softlab_plugins.worlds.tabletop.objects import quat_to_mat

        T = np.eye(4)
        T[:3, :3] = quat_to_mat(self.quaternion)
        T[:3, 3] = self.position
        return T


class RosbridgeDepthCamera:
    """The latest depth image and camera info on two rosbridge topics; every message checked before it counts."""

    QUERIES = ("capture",)  # a read: the limit guard passes it (softlab.hardware.limits)

    def __init__(self, options: RosbridgeDepthOptions, role: str = "camera"):
        self.o = options
        self.role = role
        self.camera_pose = options.pose()
        self._connect = connect(options.url, options.connect_timeout_s, role)
        self.ws = self._connect.__enter__()
        self._lock = threading.Lock()
        self._depth: np.ndarray | None = None
        self._K = None
        self._stamp: float | None = None
        self._bad_topic: dict[str, str] = {}  # topic -> why its latest message was refused
        self._stop = threading.Event()
        self.received = 0
        self.malformed = 0
        self.error: str | None = None
        for topic, kind in ((options.image_topic, "sensor_msgs/Image"), (options.info_topic, "sensor_msgs/CameraInfo")):
            self.ws.send(json.dumps({"op": "subscribe", "topic": topic, "type": kind}))
        self._thread = threading.Thread(target=self._loop, name="rosbridge-depth", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        ended = receive_loop(self.ws, self._stop, self.on_message)
        if ended is not None:
            self.error = ended

    def on_message(self, raw: Any) -> None:
        try:
            try:
                msg = parse_op(raw)
                if msg["op"] != "publish":
                    return
                topic = msg.get("topic")
            except MalformedMessage as exc:
                self.malformed += 1
                with self._lock:
                    self._bad_topic["link"] = str(exc)
                return
            try:
                if topic == self.o.image_topic:
                    depth = depth_from_image(msg.get("msg"), max_depth=self.o.max_depth_m, nonfinite=self.o.nonfinite)
                    with self._lock:
                        self._depth, self._stamp = depth, time.monotonic()
                        self._bad_topic.pop(topic, None)
                        self._bad_topic.pop("link", None)
                elif topic == self.o.info_topic:
                    K = intrinsics_from_info(msg.get("msg"))
                    with self._lock:
                        self._K = K
                        self._bad_topic.pop(topic, None)
            except MalformedMessage as exc:
                self.malformed += 1
                with self._lock:
                    self._bad_topic[topic] = str(exc)
        finally:  # counted once taken, so whoever waits on it sees its effect
            self.received += 1

    @property
    def _bad(self) -> str | None:
        """Why the latest message on a topic was refused (None when every topic's latest was valid)."""
        return "; ".join(self._bad_topic.values()) or None

    def _check_link(self) -> None:
        if self.error:
            raise DeviceFault(f"rosbridge connection lost: {self.error}", device=self.role, kind="connection")

    @property
    def intrinsics(self):
        self._check_link()
        with self._lock:
            K, bad = self._K, self._bad
        if bad is not None:
            raise DeviceFault(f"the depth camera sent a message that is not one: {bad}", device=self.role,
                              kind="reading")
        if K is None:
            raise DeviceFault(f"no camera info on {self.o.info_topic} since connecting", device=self.role, kind="stale")
        return K

    def capture(self) -> np.ndarray:
        self._check_link()
        with self._lock:
            depth, stamp, bad, K = self._depth, self._stamp, self._bad, self._K
        if bad is not None:
            raise DeviceFault(f"the depth camera sent a message that is not one: {bad}", device=self.role,
                              kind="reading")
        now = time.monotonic()
        if depth is None or stamp is None or now - stamp > self.o.stale_timeout_s:
            since = "since connecting" if stamp is None else f"for {now - stamp:.3g} s"
            raise DeviceFault(f"no depth image on {self.o.image_topic} {since} (limit {self.o.stale_timeout_s:g} s)",
                              device=self.role, kind="stale")
        if K is None:
            raise DeviceFault(f"no camera info on {self.o.info_topic} since connecting", device=self.role, kind="stale")
        if depth.shape != (K.height, K.width):
            raise DeviceFault(f"the depth image is {depth.shape[1]}×{depth.shape[0]} but the camera info says "
                              f"{K.width}×{K.height}", device=self.role, kind="reading")
        return depth.copy()

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        close_link(self.ws, self._stop, self._thread,
                   [{"op": "unsubscribe", "topic": t} for t in (self.o.image_topic, self.o.info_topic)])


class DepthCameraOptions(BaseModel):
    """Options of the depth_camera device (the sim camera's own are the world's: resolution, fov, height, noise)."""

    model_config = ConfigDict(extra="forbid")
    real: RosbridgeDepthOptions = Field(default_factory=RosbridgeDepthOptions, description="real backend (rosbridge)")


class DepthCamera(DevicePlugin):
    """Overhead depth camera: the sim world's ray-cast image, or sensor_msgs/Image + CameraInfo over rosbridge."""

    kind = "sensor"
    name = "depth_camera"
    summary = "Depth camera: the sim world's ray-cast image, or a ROS depth image (32FC1/16UC1) over rosbridge"
    Options = DepthCameraOptions
    backends = ("sim", "real")

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        opts = cls.options_from(options)
        if backend == "sim":
            return SimDepthCamera(need_sim(world, cls.name))
        if backend == "real":
            return RosbridgeDepthCamera(opts.real, role)
        raise SoftlabError(f"depth_camera has no backend '{backend}'", hint="use sim or real")

    @classmethod
    def endpoints(cls, options: BaseModel) -> list[Endpoint]:
        from urllib.parse import urlsplit

        u = urlsplit(cls.options_from(options).real.url)
        return [Endpoint("tcp", u.hostname or "", u.port or (443 if u.scheme == "wss" else 80), "rosbridge websocket")]
