"""The ``mocap_pose`` device: the pose of one tracked body, as motion capture measures it.

sim: the world's pose of the named body (``world.body_pose(body)``, a 4x4
array, m), exactly: a world offers the bodies it tracks in ``world.bodies``
(the cooperative_transport_world: ``box``).

real: a ``geometry_msgs/PoseStamped`` topic over rosbridge v2 (as
``mocap_optitrack``, ``vrpn_client_ros`` or ``natnet_ros`` publish a rigid
body), with the link checks of :mod:`softlab_plugins.rosbridge`. A receiving
thread keeps the latest message. A message that is not a pose (a missing
field, a non-finite number, a position more than 100 m from the origin, a
quaternion whose norm is not within 5 % of 1) is refused at the boundary:
the next ``pose()`` raises ``DeviceFault(kind="reading")`` naming it, until a
valid pose comes. No pose for ``stale_timeout_s`` is ``DeviceFault(kind="stale")``;
a closed link ``DeviceFault(kind="connection")``. Safe state: nothing to do
(a sensor); ``close`` unsubscribes.
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

from softlab.lazyimport import module
from softlab.errors import DeviceFault, SoftlabError
from softlab.hardware.interfaces import DevicePlugin, Endpoint
from softlab_plugins.rosbridge import (
    MalformedMessage, check_ros_name, check_ws_url, connect, parse_op, close_link, pose_from_message, receive_loop,
)

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy


class SimMocap:
    """The world's pose of one body: what a perfect motion-capture system would report."""

    def __init__(self, world: Any, body: str):
        self._pose_of = world.body_pose
        self.body = body

    def pose(self) -> np.ndarray:
        return self._pose_of(self.body)

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        pass


class RosbridgeMocapOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    url: str = Field("ws://localhost:9090", description="rosbridge v2 websocket URL (ws:// or wss://)")
    topic: str = Field("/mocap/box/pose", description="geometry_msgs/PoseStamped of the tracked body")
    connect_timeout_s: float = Field(3.0, gt=0, le=60)
    stale_timeout_s: float = Field(0.5, gt=0, le=60, description="s without a pose before pose() faults")

    _url = field_validator("url")(classmethod(lambda cls, v: check_ws_url(v)))
    _topic = field_validator("topic")(classmethod(lambda cls, v: check_ros_name(v)))


class RosbridgeMocap:
    """The latest pose on a rosbridge PoseStamped topic; every message checked before it counts."""

    def __init__(self, options: RosbridgeMocapOptions, role: str = "mocap"):
        self.o = options
        self.role = role
        # entered by hand: the connection lives as long as the device, not a with-block
        self._connect = connect(options.url, options.connect_timeout_s, role)
        self.ws = self._connect.__enter__()
        self._lock = threading.Lock()
        self._pose: np.ndarray | None = None
        self._stamp: float | None = None
        self._bad: str | None = None  # why the latest message on the topic was refused
        self._stop = threading.Event()
        self._t_open = time.monotonic()
        self.received = 0
        self.malformed = 0
        self.error: str | None = None
        self.ws.send(json.dumps({"op": "subscribe", "topic": options.topic, "type": "geometry_msgs/PoseStamped"}))
        self._thread = threading.Thread(target=self._loop, name="rosbridge-mocap", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        ended = receive_loop(self.ws, self._stop, self.on_message)
        if ended is not None:
            self.error = ended

    def on_message(self, raw: Any) -> None:
        """Take one websocket message: a pose on the topic becomes the latest, a malformed one is refused."""
        try:
            try:
                msg = parse_op(raw)
                if msg["op"] != "publish" or msg.get("topic") != self.o.topic:
                    return  # status replies, other topics: not ours
                T = pose_from_message(msg.get("msg"))
            except MalformedMessage as exc:
                self.malformed += 1
                with self._lock:
                    self._bad = str(exc)
                return
            with self._lock:
                self._pose, self._stamp, self._bad = T, time.monotonic(), None
        finally:  # counted once taken, so whoever waits on it sees its effect
            self.received += 1

    def pose(self) -> np.ndarray:
        if self.error:
            raise DeviceFault(f"rosbridge connection lost: {self.error}", device=self.role, kind="connection")
        with self._lock:
            T, stamp, bad = self._pose, self._stamp, self._bad
        if bad is not None:
            raise DeviceFault(f"motion capture on {self.o.topic} sent a pose that is not one: {bad}",
                              device=self.role, kind="reading")
        now = time.monotonic()
        if stamp is None or now - stamp > self.o.stale_timeout_s:
            since = "since connecting" if stamp is None else f"for {now - stamp:.3g} s"
            raise DeviceFault(f"no pose on {self.o.topic} {since} (limit {self.o.stale_timeout_s:g} s)",
                              device=self.role, kind="stale")
        return T.copy()

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        close_link(self.ws, self._stop, self._thread, [{"op": "unsubscribe", "topic": self.o.topic}])


class MocapOptions(BaseModel):
    """Options of the mocap_pose device."""

    model_config = ConfigDict(extra="forbid")
    body: str = Field("box", min_length=1, max_length=64, description="sim: the world's body to report")
    real: RosbridgeMocapOptions = Field(default_factory=RosbridgeMocapOptions, description="real backend (rosbridge)")


class MocapPose(DevicePlugin):
    """The pose of a tracked body: the world's (sim) or a motion-capture PoseStamped topic over rosbridge (real)."""

    kind = "sensor"
    name = "mocap_pose"
    summary = "Motion capture of one body: the sim world's pose, or a PoseStamped topic over rosbridge"
    Options = MocapOptions
    backends = ("sim", "real")

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        opts = cls.options_from(options)
        if backend == "sim":
            bodies = tuple(getattr(world, "bodies", ()) or ())
            if not callable(getattr(world, "body_pose", None)) or not bodies:
                raise SoftlabError(f"the sim backend of '{cls.name}' needs a world that tracks bodies",
                                   hint="the cooperative_transport_world tracks its box; use it as the protocol's world")
            if opts.body not in bodies:
                from softlab.errors import did_you_mean

                raise SoftlabError(f"the world tracks no body '{opts.body}' (it tracks: {', '.join(bodies)})",
                                   hint=did_you_mean(opts.body, bodies) or f"set devices.{role}.options.body")
            return SimMocap(world, opts.body)
        if backend == "real":
            return RosbridgeMocap(opts.real, role)
        raise SoftlabError(f"mocap_pose has no backend '{backend}'", hint="use sim or real")

    @classmethod
    def endpoints(cls, options: BaseModel) -> list[Endpoint]:
        from urllib.parse import urlsplit

        u = urlsplit(cls.options_from(options).real.url)
        return [Endpoint("tcp", u.hostname or "", u.port or (443 if u.scheme == "wss" else 80), "rosbridge websocket")]
