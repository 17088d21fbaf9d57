"""Devices of the ch. 4 rig: a velocity-controlled arm and an ATI Net F/T sensor, each with sim and real backends.

``velocity_arm``
    sim: the transport world's end-effector (its contact frame C follows the
    commanded twist through the world's first-order lag).
    real: MoveIt Servo over rosbridge v2 (JSON over a websocket): advertises
    ``geometry_msgs/TwistStamped`` on ``/servo_node/delta_twist_cmds`` and
    republishes the latest command continuously at ``publish_rate_hz`` (Servo
    and Sawyer's velocity mode stop the arm when commands stop coming); a
    command older than ``command_timeout_s`` is replaced by a zero twist (a
    dead man's switch). The pose comes from a ``geometry_msgs/PoseStamped``
    topic when one is given. Safe state: zero twist.

``ati_netft``
    sim: the world's patch wrench (the load on the plate, at C, plate frame)
    plus a constant bias and white noise; ``stall_at_s`` freezes it (stale
    data) for fault tests.
    real: Raw Data Transfer over UDP (port 49152, big-endian): request
    ``!HHI`` = (0x1234, command, count); command 2 starts an endless stream
    (count 0), 0 stops it, 0x42 sets the sensor's bias; records ``!3I6i`` =
    rdt_sequence, ft_sequence, status, Fx Fy Fz Tx Ty Tz in counts, divided by
    counts-per-force/torque (options, or cfgcpf/cfgcpt from
    ``http://<host>/netftapi2.xml`` when ``fetch_calibration``). Lost packets
    are counted with the signed 32-bit difference of rdt_sequence. The
    wrench is moved from the sensor origin to C (``contact_offset`` along the
    sensor's z). Safe state: stop the stream.

Size: over 600 lines because both devices keep their sim and real backends
and the checks of every message and option that crosses a real link side by
side; the real links are shared with the ch. 1 tabletop rig and are to move
into ``arms/`` and ``sensors/`` (one module each) with it.
"""

from __future__ import annotations

import json
import math
import re
import socket
import struct
import threading
import time
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from softlab.errors import DeviceFault, SoftlabError
from softlab.hardware.interfaces import DevicePlugin, Endpoint

RDT_REQUEST = struct.Struct("!HHI")
RDT_RECORD = struct.Struct("!3I6i")
RDT_HEADER = 0x1234
CMD_STOP, CMD_STREAM, CMD_BIAS = 0, 2, 0x42


def _need_world(world: Any, name: str) -> Any:
    sim = getattr(world, "sim", None)
    if sim is None:
        raise SoftlabError(
            f"the sim backend of '{name}' needs the cooperative_transport_world",
            hint="add `world: {plugin: cooperative_transport_world}` to the protocol",
        )
    return sim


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


# ROS graph resource names: a leading slash, then letters, digits, underscores and slashes
_ROS_NAME = re.compile(r"/?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*")


def check_ws_url(url: str) -> str:
    """A rosbridge URL: ws:// or wss://, a host, an optional port in 1..65535 and path; ValueError otherwise.

    The host is not restricted (a lab names its robot's computer); the scheme
    and the form are, so that an option cannot become another kind of link.
    """
    from urllib.parse import urlsplit

    if not isinstance(url, str) or len(url) > 512 or any(c.isspace() or ord(c) < 32 for c in url):
        raise ValueError(f"{url!r} is not a websocket URL such as ws://robot-pc:9090")
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as exc:
        raise ValueError(f"{url!r} is not a websocket URL ({exc}); e.g. ws://robot-pc:9090") from None
    if parts.scheme not in ("ws", "wss"):
        raise ValueError(f"{url!r}: rosbridge is reached over ws:// or wss://, not {parts.scheme or 'no scheme'}://")
    if not parts.hostname or parts.username is not None or parts.password is not None:
        raise ValueError(f"{url!r} names no host (or carries a user name): use ws://HOST:PORT")
    if port is not None and port == 0:
        raise ValueError(f"{url!r}: port 0 is not a port")
    if parts.fragment:
        raise ValueError(f"{url!r}: a websocket URL has no #fragment")
    return url


def check_host(host: str) -> str:
    """A host name (RFC 1123 labels) or an IPv4 address, nothing else (no scheme, port, path or spaces)."""
    import ipaddress

    if isinstance(host, str) and len(host) <= 253:
        try:
            ipaddress.IPv4Address(host)
            return host
        except ValueError:
            pass
        labels = host.split(".")
        if all(re.fullmatch(r"[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?", lab) for lab in labels) \
                and not labels[-1].isdigit():
            return host
    raise ValueError(f"{host!r} is not a host name or IPv4 address (e.g. 192.168.1.1): no scheme, port or path")


def check_ros_name(name: str) -> str:
    if not isinstance(name, str) or len(name) > 256 or not _ROS_NAME.fullmatch(name):
        raise ValueError(f"{name!r} is not a ROS name (letters, digits, _ and /, e.g. /servo_node/delta_twist_cmds)")
    return name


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


def twist_message(twist: Any, frame_id: str, stamp: float) -> dict:
    """A geometry_msgs/TwistStamped as rosbridge JSON."""
    v = [float(x) for x in twist]
    secs = int(stamp)
    return {
        "header": {"stamp": {"secs": secs, "nsecs": int((stamp - secs) * 1e9)}, "frame_id": frame_id},
        "twist": {"linear": {"x": v[0], "y": v[1], "z": v[2]}, "angular": {"x": v[3], "y": v[4], "z": v[5]}},
    }


class MalformedMessage(ValueError):
    """A message from the robot that is not what its type says (missing field, wrong type, non-finite number)."""


# a pose further than this from the base is not a pose of a lab arm
_MAX_POSITION_M = 100.0


def _number(d: Any, key: str, where: str) -> float:
    if not isinstance(d, dict):
        raise MalformedMessage(f"{where} is not an object")
    if key not in d:
        raise MalformedMessage(f"{where} has no '{key}'")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise MalformedMessage(f"{where}.{key} is not a number ({type(v).__name__})")
    try:
        f = float(v)
    except OverflowError:
        f = math.inf
    if not math.isfinite(f):
        raise MalformedMessage(f"{where}.{key} is not finite ({v!r})")
    return f


def pose_from_message(msg: Any) -> np.ndarray:
    """4x4 pose from a geometry_msgs/PoseStamped (or Pose) message; MalformedMessage unless every field is sane.

    Position: three finite numbers within 100 m. Orientation: a quaternion of
    four finite numbers whose norm is within 5 % of 1 (normalised here; a zero
    quaternion is not "no rotation", it is a broken message).
    """
    if not isinstance(msg, dict):
        raise MalformedMessage("the pose message is not an object")
    pose = msg["pose"] if "pose" in msg else msg
    if not isinstance(pose, dict):
        raise MalformedMessage("pose is not an object")
    for part in ("position", "orientation"):
        if not isinstance(pose.get(part), dict):
            raise MalformedMessage(f"pose has no {part}")
    p = [_number(pose["position"], k, "pose.position") for k in ("x", "y", "z")]
    if max(abs(c) for c in p) > _MAX_POSITION_M:
        raise MalformedMessage(f"pose.position {p} is more than {_MAX_POSITION_M:g} m from the base")
    w, x, y, z = (_number(pose["orientation"], k, "pose.orientation") for k in ("w", "x", "y", "z"))
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not 0.95 <= n <= 1.05:
        raise MalformedMessage(f"pose.orientation is not a unit quaternion (norm {n:.3g})")
    w, x, y, z = w / n, x / n, y / n, z / n
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = p
    return T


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
        from websockets.sync.client import connect

        self.o = options
        try:
            # entered by hand: the connection lives as long as the device, not a with-block
            self._connect = connect(options.url, open_timeout=options.connect_timeout_s)
            self.ws = self._connect.__enter__()
        except Exception as exc:  # connection refused, bad URL, timeout
            raise DeviceFault(f"cannot reach rosbridge at {options.url}: {exc}", device="velocity_arm",
                              kind="connection") from exc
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
        self.received += 1
        try:
            if not isinstance(raw, str):
                raise MalformedMessage("a binary frame (softlab asks for JSON, no compression)")
            try:
                msg = json.loads(raw)
            except (ValueError, RecursionError) as exc:
                raise MalformedMessage(f"not JSON ({exc})") from None
            if not isinstance(msg, dict) or not isinstance(msg.get("op"), str):
                raise MalformedMessage("not a rosbridge op (an object with a string 'op')")
            if msg["op"] == "publish" and self.o.pose_topic and msg.get("topic") == self.o.pose_topic:
                T = pose_from_message(msg.get("msg"))
                with self._lock:
                    self._pose = T
                    self._pose_stamp = time.monotonic()
            self._malformed_run = 0
        except MalformedMessage as exc:
            self.malformed += 1
            self._malformed_run += 1
            self.last_malformed = str(exc)
            if self.malformed == 1:
                import logging

                logging.getLogger(__name__).warning("rosbridge %s: malformed message: %s", self.o.url, exc)
            if self._malformed_run >= self.o.max_malformed:
                self.error = (f"{self._malformed_run} malformed messages in a row from the robot "
                              f"(last: {self.last_malformed})")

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
        self._stop.set()
        self._thread.join(timeout=2.0)
        try:
            if self.o.pose_topic:
                self.ws.send(json.dumps({"op": "unsubscribe", "topic": self.o.pose_topic}))
            self.ws.send(json.dumps({"op": "unadvertise", "topic": self.o.twist_topic}))
        except Exception:
            pass
        try:
            self.ws.close()
        except Exception:
            pass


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
            return SimVelocityArm(_need_world(world, cls.name))
        if backend == "real":
            return RosbridgeVelocityArm(opts.real)
        raise SoftlabError(f"velocity_arm has no backend '{backend}'", hint="use sim or real")

    @classmethod
    def endpoints(cls, options: BaseModel) -> list[Endpoint]:
        from urllib.parse import urlsplit

        u = urlsplit(cls.options_from(options).real.url)
        return [Endpoint("tcp", u.hostname or "", u.port or (443 if u.scheme == "wss" else 80), "rosbridge websocket")]


# -- force/torque sensor ---------------------------------------------------------------
class SimFTOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    noise_force: float = Field(0.05, ge=0, description="N rms white noise per force channel")
    noise_torque: float = Field(0.0025, ge=0, description="N·m rms white noise per torque channel")
    bias: list[float] = Field([0.3, -0.2, 0.5, 0.01, -0.02, 0.005], min_length=6, max_length=6,
                              description="N, N·m: constant offset (the plate's weight, drift), removed by tare")
    stall_at_s: float | None = Field(None, ge=0, description="s: the readings freeze from this time (stale-data test)")
    seed: int = Field(0, ge=0, description="noise seed (combined with the world's)")


class SimNetFT:
    """The world's plate wrench as a ForceTorqueSensor."""

    def __init__(self, sim: Any, o: SimFTOptions, seed: int = 0):
        self.sim = sim
        self.o = o
        self.rng = np.random.default_rng([o.seed, seed, 0x47])
        self.bias = np.asarray(o.bias, float)
        self.offset = np.zeros(6)
        self.sigma = np.array([o.noise_force] * 3 + [o.noise_torque] * 3)
        self._frozen: tuple[np.ndarray, float] | None = None
        self._stall = o.stall_at_s
        self._draw_noise()
        self._bias_minus_offset = (self.bias - self.offset).tolist()

    def _draw_noise(self) -> None:
        """The next 4096 samples of white noise, scaled by the channels' sigma, as rows of Python floats."""
        self._noise = self.rng.standard_normal((4096, 6))
        self._rows = (self._noise * self.sigma).tolist()
        self._k = 0

    def read(self) -> tuple[np.ndarray, float]:
        t = self.sim.t
        if self._stall is not None and t >= self._stall:
            if self._frozen is None:
                self._frozen = self._sample(t)
            return self._frozen
        self._frozen = None
        return self._sample(t)

    def _sample(self, t: float) -> tuple[np.ndarray, float]:
        k = self._k
        if k >= 4096:
            self._draw_noise()
            k = 0
        n0, n1, n2, n3, n4, n5 = self._rows[k]
        self._k = k + 1
        # plain floats: six numbers are cheaper in Python than through numpy's per-call overhead
        w0, w1, w2, w3, w4, w5 = self.sim._wrench
        b0, b1, b2, b3, b4, b5 = self._bias_minus_offset
        return np.array((w0 + b0 + n0, w1 + b1 + n1, w2 + b2 + n2, w3 + b3 + n3, w4 + b4 + n4, w5 + b5 + n5)), t

    def tare(self) -> None:
        # a tare averages many samples: take the noise-free reading
        self.offset = self.sim.wrench_plate + self.bias
        self._bias_minus_offset = (self.bias - self.offset).tolist()
        # the method tares at every trial start: restart the noise from the trial's seed, so that
        # a trial's samples do not depend on how many trials this rig ran before (resume)
        self.rng = np.random.default_rng([self.o.seed, getattr(self.sim, "trial_seed", 0) & 0xFFFFFFFFFFFFFFFF, 0x47])
        self._draw_noise()

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        pass


class NetFTRealOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    host: str = Field("192.168.1.1", description="Net F/T box address (host name or IPv4)")
    port: int = Field(49152, ge=1, le=65535, description="RDT UDP port")
    counts_per_force: float = Field(1000000.0, gt=0, description="counts per N (cfgcpf)")
    counts_per_torque: float = Field(1000000.0, gt=0, description="counts per N·m (cfgcpt)")
    fetch_calibration: bool = Field(False, description="read cfgcpf/cfgcpt from http://<host>/netftapi2.xml")
    http_port: int = Field(80, ge=1, le=65535)
    hardware_bias: bool = Field(False, description="tare with the sensor's bias command (0x42) instead of in software")
    contact_offset: float = Field(0.0, description="m, from the sensor origin to the patch centre C along sensor z")
    stale_timeout_s: float = Field(0.05, gt=0, le=10, description="s without a record before read() faults")

    _host = field_validator("host")(classmethod(lambda cls, v: check_host(v)))


def fetch_counts(host: str, port: int = 80, timeout: float = 2.0) -> tuple[float, float]:
    """(counts per force, counts per torque) from the Net F/T's netftapi2.xml."""
    import urllib.request
    import xml.etree.ElementTree as ET

    url = f"http://{host}:{port}/netftapi2.xml"
    try:
        with urllib.request.urlopen(url, timeout=timeout) as resp:
            root = ET.fromstring(resp.read())
        return float(root.findtext("cfgcpf")), float(root.findtext("cfgcpt"))
    except Exception as exc:
        raise DeviceFault(f"cannot read the Net F/T calibration from {url}: {exc}", device="ati_netft",
                          kind="connection") from exc


def shift_wrench(w: np.ndarray, offset: float) -> np.ndarray:
    """Move a wrench from the sensor origin to a point `offset` m along its z axis: m_C = m_S - r x f."""
    out = w.copy()
    # r = (0, 0, offset): r x f = (-offset fy, offset fx, 0)
    out[3] = w[3] + offset * w[1]
    out[4] = w[4] - offset * w[0]
    return out


def seq_diff(new: int, old: int) -> int:
    """Signed difference of two uint32 sequence numbers (wrap-around safe)."""
    d = (int(new) - int(old)) & 0xFFFFFFFF
    return d - 0x100000000 if d >= 0x80000000 else d


class NetFTReal:
    """ATI Net F/T over RDT/UDP: a receiving thread keeps the latest record."""

    # send() puts a raw RDT command on the wire: a command for the limit guard (refused after the latch)
    COMMANDS = {"send": None}

    def __init__(self, o: NetFTRealOptions):
        self.o = o
        cpf, cpt = (o.counts_per_force, o.counts_per_torque)
        if o.fetch_calibration:
            cpf, cpt = fetch_counts(o.host, o.http_port)
        self.scale = np.array([1.0 / cpf] * 3 + [1.0 / cpt] * 3)
        self.addr = (o.host, o.port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(0.05)
        self.sock.connect(self.addr)
        self._lock = threading.Lock()
        self._latest: np.ndarray | None = None
        self._stamp = 0.0
        self._seq: int | None = None
        self.lost = 0
        self.received = 0
        self.short = 0  # datagrams shorter than a record
        self.status = 0
        self.offset = np.zeros(6)
        self._stop = threading.Event()
        self._t0 = time.monotonic()
        self._thread = threading.Thread(target=self._loop, name="netft-rdt", daemon=True)
        self._thread.start()
        self._streaming = True
        self.send(CMD_STREAM, 0)

    def send(self, command: int, count: int = 0) -> None:
        try:
            self.sock.send(RDT_REQUEST.pack(RDT_HEADER, command, count))
        except OSError as exc:
            raise DeviceFault(f"cannot send to the Net F/T at {self.addr}: {exc}", device="ati_netft",
                              kind="connection") from exc

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(2048)
            except socket.timeout:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                time.sleep(0.01)
                continue
            self.on_datagram(data)

    def on_datagram(self, data: bytes) -> bool:
        """Take one UDP datagram from the box; True when it became the latest reading.

        Shorter than an RDT record: ignored (counted in ``short``); a duplicate or
        reordered record (its rdt_sequence not newer): ignored, the newer one kept.
        """
        if len(data) < RDT_RECORD.size:
            self.short += 1
            return False
        rec = RDT_RECORD.unpack_from(data)
        seq = rec[0]
        with self._lock:
            if self._seq is not None:
                d = seq_diff(seq, self._seq)
                if d <= 0:  # duplicate or reordered: keep the newer one we have
                    return False
                self.lost += d - 1
            self._seq = seq
            self.received += 1
            self.status = rec[2]
            w = np.asarray(rec[3:], float) * self.scale
            self._latest = shift_wrench(w, self.o.contact_offset) if self.o.contact_offset else w
            self._stamp = time.monotonic() - self._t0
        return True

    def read(self) -> tuple[np.ndarray, float]:
        with self._lock:
            latest, stamp = self._latest, self._stamp
        now = time.monotonic() - self._t0
        if latest is None or now - stamp > self.o.stale_timeout_s:
            raise DeviceFault(f"no Net F/T record for {self.o.stale_timeout_s * 1000:.0f} ms", device="ati_netft",
                              kind="stale")
        return latest - self.offset, stamp

    def tare(self) -> None:
        # the rig rests between trials (safe_state stops the stream): a trial starts by taring, so the
        # stream restarts here, and the tare waits for a record that came after the restart
        restarted = not self._streaming
        if restarted:
            with self._lock:
                self._seq = None  # a new stream numbers its records from the start again
            self.send(CMD_STREAM, 0)
            self._streaming = True
        with self._lock:
            received = self.received
        if self.o.hardware_bias:
            self.send(CMD_BIAS, 0)
            self.offset = np.zeros(6)
        deadline = time.monotonic() + max(0.5, 4 * self.o.stale_timeout_s)
        while True:
            with self._lock:
                latest, fresh = self._latest, self.received > received or not restarted
            if latest is not None and fresh:
                if not self.o.hardware_bias:
                    self.offset = latest.copy()
                return
            if time.monotonic() > deadline:
                raise DeviceFault("no Net F/T record to tare with", device="ati_netft", kind="stale")
            time.sleep(0.005)

    def safe_state(self) -> None:
        self._streaming = False
        try:
            self.send(CMD_STOP, 0)
        except Exception:
            pass

    def close(self) -> None:
        self.safe_state()
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.sock.close()


class NetFTOptions(BaseModel):
    """Options of the ati_netft device."""

    model_config = ConfigDict(extra="forbid")
    sim: SimFTOptions = Field(default_factory=SimFTOptions, description="sim backend")
    real: NetFTRealOptions = Field(default_factory=NetFTRealOptions, description="real backend (RDT over UDP)")


class NetFT(DevicePlugin):
    """ATI Net F/T six-axis sensor: the world's plate wrench with noise (sim) or RDT over UDP (real)."""

    kind = "sensor"
    name = "ati_netft"
    summary = "ATI Net F/T: sim plate wrench with bias and noise, or the RDT UDP stream"
    Options = NetFTOptions
    backends = ("sim", "real")

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        opts = cls.options_from(options)
        if backend == "sim":
            return SimNetFT(_need_world(world, cls.name), opts.sim, seed=int(getattr(world, "seed", 0) or 0))
        if backend == "real":
            return NetFTReal(opts.real)
        raise SoftlabError(f"ati_netft has no backend '{backend}'", hint="use sim or real")

    @classmethod
    def endpoints(cls, options: BaseModel) -> list[Endpoint]:
        r = cls.options_from(options).real
        out = [Endpoint("udp", r.host, r.port, "Net F/T RDT stream")]
        if r.fetch_calibration:
            out.append(Endpoint("tcp", r.host, r.http_port, "Net F/T calibration (netftapi2.xml)"))
        return out
