"""The ``velocity_arm`` device: a velocity-controlled end-effector, sim (a world's plate) or MoveIt Servo over rosbridge.

sim: the world's end-effector (its contact frame C follows the commanded
twist through the world's first-order lag); the world must have a ``sim``
with ``command_twist`` and ``plate_pose`` (the cooperative_transport_world).

real: MoveIt Servo over rosbridge v2 (JSON over a websocket; the link's
checks are :mod:`softlab_plugins.rosbridge`): advertises
``geometry_msgs/TwistStamped`` on ``/servo_node/delta_twist_cmds`` and
republishes the latest command continuously at ``publish_rate_hz`` (Servo
and Sawyer's velocity mode stop the arm when commands stop coming); a
command older than ``command_timeout_s`` is replaced by a zero twist (a
dead man's switch). The pose comes from a ``geometry_msgs/PoseStamped``
topic when one is given. Safe state: zero twist.

Used by the ch. 4 cooperative-grasping rig and the ch. 1 tabletop.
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
    MalformedMessage, check_ros_name, check_ws_url, close_link, connect, count_malformed, parse_op, pose_from_message,
    twist_message,
)
from softlab_plugins.simworld import need_sim

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy


# -- arm -----------------------------------------------------------------------------
class SimVelocityArm:
    """The world's end-effector as an Arm."""

    def __init__(self, sim: Any):
        self.sim = sim
        # the 1 kHz loop calls these every cycle: bound straight to the world's methods
        self.command_twist = sim.command_twist
        self.pose = sim.plate_pose

    def command_twist(self, twist: Any) -> None:
        self.sim.command_twist(twist)

    def pose(self) -> np.ndarray:
        return self.sim.plate_pose()

    def safe_state(self) -> None:
        self.sim.command_twist(np.zeros(6))

    def close(self) -> None:
        self.safe_state()


class RosbridgeArmOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    url: str = Field("ws://localhost:9090", description="rosbridge v2 websocket URL (ws:// or wss://)")
    twist_topic: str = Field("/servo_node/delta_twist_cmds", description="MoveIt Servo twist input")
    frame_id: str = Field("base", description="frame of the published twists")
    pose_topic: str | None = Field(None, description="geometry_msgs/PoseStamped of the contact frame, if any")
    publish_rate_hz: float = Field(100.0, gt=0, le=1000, description="Hz, republishing rate of the latest command")
    command_timeout_s: float = Field(0.1, gt=0, le=10, description="s, a command older than this is replaced by zero")
    connect_timeout_s: float = Field(3.0, gt=0, le=60)
    pose_timeout_s: float = Field(0.5, gt=0, le=60, description="s without a valid pose (pose_topic set) -> DeviceFault")
    max_malformed: int = Field(10, ge=1, le=10**6,
                               description="malformed messages in a row from the robot before the link is a fault")

    _url = field_validator("url")(classmethod(lambda cls, v: check_ws_url(v)))
    _names = field_validator("twist_topic", "frame_id")(classmethod(lambda cls, v: check_ros_name(v)))
    _pose = field_validator("pose_topic")(classmethod(lambda cls, v: v if v is None else check_ros_name(v)))


class RosbridgeVelocityArm:
    """MoveIt Servo twist commands over rosbridge v2, republished continuously from a thread.

    Every message from the robot is checked (:func:`pose_from_message`); a
    malformed one is counted (``malformed``, ``last_malformed``), logged once,
    and the last good pose kept; ``max_malformed`` in a row make the link a
    fault. A closed websocket, a failed send or a thread that died for any
    reason is a ``DeviceFault(kind="connection")`` at the next command or pose
    read; no valid pose for ``pose_timeout_s`` (when a pose topic is set) is a
    ``DeviceFault(kind="stale")``.
    """

    def __init__(self, options: RosbridgeArmOptions):
        self.o = options
        # entered by hand: the connection lives as long as the device, not a with-block
        self._connect = connect(options.url, options.connect_timeout_s, "velocity_arm")
        self.ws = self._connect.__enter__()
        self._lock = threading.Lock()
        self._twist = np.zeros(6)
        self._t_cmd = time.monotonic()
        self._t_open = time.monotonic()
        self._pose = np.eye(4)
        self._pose_stamp: float | None = None
        self._stop = threading.Event()
        self.published = 0
        self.received = 0
        self.malformed = 0
        self.last_malformed: str | None = None
        self._malformed_run = 0
        self.error: str | None = None
        self.ws.send(json.dumps({"op": "advertise", "topic": options.twist_topic, "type": "geometry_msgs/TwistStamped"}))
        if options.pose_topic:
            self.ws.send(json.dumps({"op": "subscribe", "topic": options.pose_topic, "type": "geometry_msgs/PoseStamped"}))
        self._thread = threading.Thread(target=self._loop, name="rosbridge-arm", daemon=True)
        self._thread.start()

    def _publish(self, twist: np.ndarray) -> None:
        msg = {"op": "publish", "topic": self.o.twist_topic, "msg": twist_message(twist, self.o.frame_id, time.time())}
        self.ws.send(json.dumps(msg, allow_nan=False))
        self.published += 1

    def _loop(self) -> None:
        try:
            self._run()
        except BaseException as exc:  # anything that ends the thread is a dead link, never a silent one
            if not self._stop.is_set():
                self.error = f"the rosbridge thread died: {type(exc).__name__}: {exc}"

    def _run(self) -> None:
        period = 1.0 / self.o.publish_rate_hz
        next_t = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_t:
                with self._lock:
                    stale = now - self._t_cmd > self.o.command_timeout_s
                    twist = np.zeros(6) if stale else self._twist.copy()
                try:
                    self._publish(twist)
                except Exception as exc:
                    self.error = f"{type(exc).__name__}: {exc}"
                    return
                next_t += period
                if next_t < now:  # fell behind: do not burst
                    next_t = now + period
            try:
                raw = self.ws.recv(timeout=max(0.0, next_t - time.monotonic()))
            except TimeoutError:
                continue
            except Exception as exc:
                if not self._stop.is_set():
                    self.error = f"{type(exc).__name__}: {exc}"
                return
            self.on_message(raw)

    def on_message(self, raw: Any) -> None:
        """Take one websocket message from rosbridge: a pose on the pose topic, or count it malformed."""
        try:
            try:
                msg = parse_op(raw)
                if msg["op"] == "publish" and self.o.pose_topic and msg.get("topic") == self.o.pose_topic:
                    T = pose_from_message(msg.get("msg"))
                    with self._lock:
                        self._pose = T
                        self._pose_stamp = time.monotonic()
                self._malformed_run = 0
            except MalformedMessage as exc:
                dead = count_malformed(self, exc, self.o.max_malformed, f"rosbridge {self.o.url}")
                if dead:
                    self.error = dead
        finally:  # counted once taken, so whoever waits on it sees its effect
            self.received += 1

    def _check(self) -> None:
        if self.error:
            raise DeviceFault(f"rosbridge connection lost: {self.error}", device="velocity_arm", kind="connection")
        if not self._thread.is_alive() and not self._stop.is_set():
            raise DeviceFault("rosbridge connection lost: the publishing thread is not running",
                              device="velocity_arm", kind="connection")

    def command_twist(self, twist: Any) -> None:
        self._check()
        try:
            v = np.asarray(twist, float)
        except (TypeError, ValueError):
            v = None
        if v is None or v.shape != (6,) or not np.isfinite(v).all():
            raise DeviceFault(f"a twist is six finite numbers, got {twist!r}", device="velocity_arm", kind="command")
        with self._lock:
            self._twist = v.copy()
            self._t_cmd = time.monotonic()

    def pose(self) -> np.ndarray:
        self._check()
        if self.o.pose_topic:
            limit = self.o.pose_timeout_s
            while True:
                with self._lock:
                    stamp, T = self._pose_stamp, self._pose
                now = time.monotonic()
                if stamp is not None and now - stamp <= limit:
                    return T.copy()
                if stamp is not None or now - self._t_open > limit:
                    bad = f" ({self.malformed} malformed, last: {self.last_malformed})" if self.malformed else ""
                    raise DeviceFault(f"no valid pose on {self.o.pose_topic} for {limit:g} s{bad}",
                                      device="velocity_arm", kind="stale")
                time.sleep(0.002)  # the first pose after connecting: wait for it, up to pose_timeout_s
                self._check()
        with self._lock:
            return self._pose.copy()

    def safe_state(self) -> None:
        with self._lock:
            self._twist = np.zeros(6)
            self._t_cmd = time.monotonic()
        try:
            for _ in range(3):
                self._publish(np.zeros(6))
        except Exception:
            pass

    def close(self) -> None:
        self.safe_state()
        ops = [{"op": "unsubscribe", "topic": self.o.pose_topic}] if self.o.pose_topic else []
        close_link(self.ws, self._stop, self._thread, [*ops, {"op": "unadvertise", "topic": self.o.twist_topic}])


class VelocityArmOptions(BaseModel):
    """Options of the velocity_arm device."""

    model_config = ConfigDict(extra="forbid")
    real: RosbridgeArmOptions = Field(default_factory=RosbridgeArmOptions, description="real backend (rosbridge)")


class VelocityArm(DevicePlugin):
    """A velocity-controlled arm: the world's end-effector (sim) or MoveIt Servo via rosbridge (real)."""

    kind = "arm"
    name = "velocity_arm"
    summary = "Velocity-controlled end-effector: sim transport world, or MoveIt Servo/Sawyer over rosbridge"
    Options = VelocityArmOptions
    backends = ("sim", "real")

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        opts = cls.options_from(options)
        if backend == "sim":
            return SimVelocityArm(need_sim(world, cls.name))
        if backend == "real":
            return RosbridgeVelocityArm(opts.real)
        raise SoftlabError(f"velocity_arm has no backend '{backend}'", hint="use sim or real")

    @classmethod
    def endpoints(cls, options: BaseModel) -> list[Endpoint]:
        from urllib.parse import urlsplit

        u = urlsplit(cls.options_from(options).real.url)
        return [Endpoint("tcp", u.hostname or "", u.port or (443 if u.scheme == "wss" else 80), "rosbridge websocket")]
