"""Loopback rehearsal servers for the ch. 4 real backends: a Net F/T (RDT over UDP + netftapi2.xml) and rosbridge v2.

A lab rehearses a real session on a laptop with ``softlab sim rosbridge`` and
``softlab sim netft`` (:mod:`.sim_cli`) and ``softlab run ... --backend real``
against them; the tests use the same classes on ephemeral ports.

The bytes are the public formats, written here from the specifications and
checked by tests that build them by hand:

- RDT (ATI Net F/T manual): request ``!HHI`` = (0x1234, command, count);
  command 2 (real-time) or 3 (buffered) streams ``count`` records (0: endless),
  0 stops, 0x42 sets the sensor's bias. Record ``!3I6i`` = rdt_sequence,
  ft_sequence, status, Fx Fy Fz Tx Ty Tz in counts (force × counts per force).
- ``GET /netftapi2.xml`` gives ``<netft><cfgcpf>…</cfgcpf><cfgcpt>…</cfgcpt></netft>``.
- rosbridge v2 (JSON over a websocket): ``advertise`` {topic, type},
  ``publish`` {topic, msg}, ``subscribe`` {topic, type}, ``unsubscribe`` and
  ``unadvertise`` {topic}; each may carry an ``id``. An op the server cannot
  take is answered with a ``status`` op (level "error").

The rehearsal's physics is deliberately small (its assumptions, also in
docs/ch4_cooperative_grasping.md):

- the arm (:class:`ArmModel`) integrates the latest commanded twist exactly
  (piecewise constant, rotation by the exponential map) and stops when no
  twist came for ``command_timeout_s`` (MoveIt Servo's incoming-command
  timeout); no joint limits, no dynamics, no lag;
- the contact (:class:`ContactRehearsal`) is a box face as a kinematic point
  held by the operator: normal force ``k_n`` × penetration along the plate
  normal, tangential drag ``k_t`` × the tangential offset of the box from the
  plate centre, capped at ``mu`` × the normal force; no moments (a point
  contact at the plate centre), white noise on the forces;
- the operator waits for contact (normal force above ``start_force`` for
  ``grip_s``), then carries the box by one fixed ``displacement`` along a
  minimum-jerk path at ``speed`` on average, holds it there, and lets go when
  the rig rests (the stream-stop command the Net F/T receives between
  trials); the next stream request puts the box ``gap`` ahead of the plate
  again. One displacement per server: trials of another task time out.
"""

from __future__ import annotations

import http.server
import json
import math
import socket
import struct
import threading
import time
from typing import Any, Callable

import numpy as np

RDT_HEADER = 0x1234
RDT_STOP, RDT_STREAM, RDT_BUFFERED, RDT_BIAS = 0, 2, 3, 0x42
_INT32 = (-(2**31), 2**31 - 1)


def calibration_xml(cpf: float, cpt: float) -> bytes:
    """The part of netftapi2.xml a client needs: counts per force and per torque."""
    return f"<netft><cfgcpf>{cpf:.10g}</cfgcpf><cfgcpt>{cpt:.10g}</cfgcpt></netft>".encode()


# -- Net F/T ---------------------------------------------------------------------------
class RdtSimulator:
    """A loopback Net F/T answering RDT requests with records.

    ``counts`` are the six raw values sent when no ``source`` is given;
    ``source()`` returns the wrench in N and N·m (converted with ``cpf``/``cpt``).
    ``skip`` leaves those rdt_sequence numbers out (loss counting);
    ``max_records`` caps the records of the whole life of the simulator (None:
    unbounded); ``pause`` stops the stream without telling the client.
    """

    def __init__(self, counts=None, skip=(), cpf: float = 1e6, cpt: float = 1e6, *, host: str = "127.0.0.1",
                 port: int = 0, max_records: int | None = 200, rate_hz: float = 2000.0,
                 source: Callable[[], Any] | None = None, on_command: Callable[[int], None] | None = None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.counts = list(counts) if counts is not None else [0] * 6
        self.skip = set(skip)
        self.cpf, self.cpt = float(cpf), float(cpt)
        self.source = source
        self.on_command = on_command
        self.max_records = max_records
        self.period = 1.0 / rate_hz
        self.requests: list[bytes] = []
        self.sent = 0
        self.streaming = False
        self.remaining = 0  # records left of a counted request (0: endless)
        self.bias = np.zeros(6)
        self.peer = None
        self.stop = threading.Event()
        self.pause = threading.Event()
        self._seq = 0
        self.thread = threading.Thread(target=self.run, name="rdt-simulator", daemon=True)
        self.thread.start()

    def _wrench_counts(self) -> list[int]:
        if self.source is None:
            raw = np.asarray(self.counts, float)
        else:
            w = np.asarray(self.source(), float) - self.bias
            raw = w * np.array([self.cpf] * 3 + [self.cpt] * 3)
        return [int(min(max(round(v), _INT32[0]), _INT32[1])) for v in raw]

    def handle(self, data: bytes, peer) -> None:
        self.requests.append(data)
        if len(data) != 8:
            return
        header, cmd, count = struct.unpack("!HHI", data)
        if header != RDT_HEADER:
            return
        if cmd in (RDT_STREAM, RDT_BUFFERED):
            if not self.streaming:
                self._seq = 0  # each new stream numbers its records from 1
            self.streaming, self.remaining, self.peer = True, count, peer
        elif cmd == RDT_STOP:
            self.streaming = False
        elif cmd == RDT_BIAS and self.source is not None:
            self.bias = np.asarray(self.source(), float)
        if self.on_command is not None:
            self.on_command(cmd)

    def run(self) -> None:
        next_t = time.monotonic()
        while not self.stop.is_set():
            wait = max(0.0, next_t - time.monotonic()) if self.streaming else 0.05
            self.sock.settimeout(max(wait, 1e-4))
            try:
                data, peer = self.sock.recvfrom(64)
                self.handle(data, peer)
                continue
            except socket.timeout:
                pass
            except OSError:
                if self.stop.is_set():
                    return
                continue
            if not self.streaming or self.pause.is_set():
                next_t = time.monotonic()
                continue
            if self.max_records is not None and self.sent >= self.max_records:
                continue
            self._seq = (self._seq + 1) & 0xFFFFFFFF
            next_t += self.period
            if next_t < time.monotonic():  # fell behind: no burst
                next_t = time.monotonic() + self.period
            if self._seq in self.skip:
                continue
            record = struct.pack("!3I6i", self._seq, (self._seq * 3) & 0xFFFFFFFF, 0, *self._wrench_counts())
            try:
                self.sock.sendto(record, self.peer)
            except OSError:
                continue
            self.sent += 1
            if self.remaining:
                self.remaining -= 1
                if self.remaining == 0:
                    self.streaming = False

    def close(self) -> None:
        self.stop.set()
        self.thread.join(2)
        self.sock.close()


class CalibrationServer:
    """``GET /netftapi2.xml`` on a loopback HTTP port: the calibration's counts per force and torque."""

    def __init__(self, cpf: float = 1e6, cpt: float = 1e6, host: str = "127.0.0.1", port: int = 0):
        body = calibration_xml(cpf, cpt)

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self):
                if self.path != "/netftapi2.xml":
                    self.send_error(404)
                    return
                self.send_response(200)
                self.send_header("Content-Type", "text/xml")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):  # quiet: the rehearsal prints its own lines
                pass

        self.server = http.server.ThreadingHTTPServer((host, port), Handler)
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, name="netft-http", daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(2)


# -- rosbridge -------------------------------------------------------------------------
def _rotation(wdt: np.ndarray) -> np.ndarray:
    """exp([w dt]x): Rodrigues' formula."""
    th = float(np.linalg.norm(wdt))
    if th < 1e-12:
        return np.eye(3)
    k = wdt / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * K @ K


def _quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation matrix (Shepperd's method, the largest pivot)."""
    t = np.trace(R)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        return 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k]) * 2
    q = [0.0, 0.0, 0.0]
    q[i] = 0.25 * s
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    return (R[k, j] - R[j, k]) / s, q[0], q[1], q[2]


class ArmModel:
    """The rehearsal's arm: the latest twist (base frame) integrated exactly; zero after ``command_timeout_s``."""

    def __init__(self, position=(0.0, 0.0, 0.0), command_timeout_s: float = 0.1):
        self._lock = threading.Lock()
        self.p = np.asarray(position, float).copy()
        self.R = np.eye(3)
        self.twist = np.zeros(6)
        self.timeout = command_timeout_s
        self._t = time.monotonic()
        self._t_cmd = -math.inf
        self.twists = 0

    def _advance(self, now: float) -> None:
        # piecewise constant: the twist holds until its timeout, then the arm stands
        end = min(now, self._t_cmd + self.timeout)
        dt = end - self._t
        if dt > 0:
            v, w = self.twist[:3], self.twist[3:]
            self.p = self.p + v * dt
            self.R = _rotation(w * dt) @ self.R
        self._t = now

    def command(self, twist) -> None:
        now = time.monotonic()
        with self._lock:
            self._advance(now)
            self.twist = np.asarray(twist, float).reshape(6)
            self._t_cmd = now
            self.twists += 1

    def pose(self) -> np.ndarray:
        with self._lock:
            self._advance(time.monotonic())
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = self.R, self.p
            return T

    def pose_message(self, frame_id: str = "base") -> dict:
        T = self.pose()
        w, x, y, z = _quaternion(T[:3, :3])
        stamp = time.time()
        secs = int(stamp)
        return {"header": {"stamp": {"secs": secs, "nsecs": int((stamp - secs) * 1e9)}, "frame_id": frame_id},
                "pose": {"position": {"x": float(T[0, 3]), "y": float(T[1, 3]), "z": float(T[2, 3])},
                         "orientation": {"w": w, "x": x, "y": y, "z": z}}}


def twist_from_message(msg: Any) -> np.ndarray:
    """The six numbers of a geometry_msgs/TwistStamped (or Twist); ValueError unless all are finite numbers."""
    twist = msg.get("twist", msg) if isinstance(msg, dict) else None
    out = []
    for part in ("linear", "angular"):
        d = twist.get(part) if isinstance(twist, dict) else None
        for k in ("x", "y", "z"):
            v = d.get(k) if isinstance(d, dict) else None
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"twist.{part}.{k} is not a finite number")
            out.append(float(v))
    return np.array(out)


class RosbridgeServer:
    """A loopback rosbridge v2 server: records every JSON op; with an ``arm``, a rehearsal robot.

    With an :class:`ArmModel`, twists published on an advertised
    ``geometry_msgs/TwistStamped`` topic drive it, and its pose is published
    at ``pose_rate_hz`` on every ``geometry_msgs/PoseStamped`` topic a client
    subscribed to. :meth:`publish` sends any message to every client (tests).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0, *, arm: ArmModel | None = None,
                 pose_rate_hz: float = 100.0, frame_id: str = "base"):
        from websockets.sync.server import serve

        self.ops: list[dict] = []
        self.clients: list = []
        self.subscriptions: dict[Any, dict[str, str | None]] = {}
        self.advertised: dict[Any, dict[str, str]] = {}
        self.arm = arm
        self.frame_id = frame_id
        self.errors = 0
        self._lock = threading.Lock()
        self.server = serve(self.handler, host, port)
        self.port = self.server.socket.getsockname()[1]
        self.thread = threading.Thread(target=self.server.serve_forever, name="rosbridge-server", daemon=True)
        self.thread.start()
        self._stop = threading.Event()
        self._period = 1.0 / pose_rate_hz
        self._pub_thread = None
        if arm is not None:
            self._pub_thread = threading.Thread(target=self._publish_poses, name="rosbridge-poses", daemon=True)
            self._pub_thread.start()

    def _status(self, ws, msg: str, id_: Any = None) -> None:
        self.errors += 1
        out = {"op": "status", "level": "error", "msg": msg}
        if id_ is not None:
            out["id"] = id_
        try:
            ws.send(json.dumps(out))
        except Exception:
            pass

    def handler(self, ws) -> None:
        with self._lock:
            self.clients.append(ws)
            self.subscriptions[ws] = {}
            self.advertised[ws] = {}
        try:
            for raw in ws:
                try:
                    op = json.loads(raw)
                except ValueError:
                    self._status(ws, "not JSON")
                    continue
                if not isinstance(op, dict):
                    self._status(ws, "not an op")
                    continue
                self.ops.append(op)
                self._take(ws, op)
        except Exception:
            pass
        finally:
            with self._lock:
                if ws in self.clients:
                    self.clients.remove(ws)
                self.subscriptions.pop(ws, None)
                self.advertised.pop(ws, None)

    def _take(self, ws, op: dict) -> None:
        kind, topic, id_ = op.get("op"), op.get("topic"), op.get("id")
        if kind in ("advertise", "publish", "subscribe", "unsubscribe", "unadvertise") and not isinstance(topic, str):
            self._status(ws, f"{kind} needs a topic", id_)
            return
        if kind == "advertise":
            if not isinstance(op.get("type"), str):
                self._status(ws, "advertise needs a type", id_)
                return
            self.advertised[ws][topic] = op["type"]
        elif kind == "unadvertise":
            self.advertised[ws].pop(topic, None)
        elif kind == "subscribe":
            self.subscriptions[ws][topic] = op.get("type")
        elif kind == "unsubscribe":
            self.subscriptions[ws].pop(topic, None)
        elif kind == "publish":
            # rosbridge registers a publisher on the first publish, but must know the topic's type:
            # a topic that no one advertised has none (its error: "cannot infer topic type")
            types = {t[topic] for t in list(self.advertised.values()) if topic in t}
            if not types:
                self._status(ws, f"Cannot infer topic type for topic {topic} as it is not yet advertised", id_)
                return
            if self.arm is not None and "geometry_msgs/TwistStamped" in types:
                try:
                    self.arm.command(twist_from_message(op.get("msg")))
                except ValueError as exc:
                    self._status(ws, str(exc), id_)
        else:
            self._status(ws, f"unknown op {kind!r}", id_)

    def _publish_poses(self) -> None:
        next_t = time.monotonic()
        while not self._stop.wait(max(0.0, next_t - time.monotonic())):
            next_t += self._period
            with self._lock:
                targets = [(ws, t) for ws, subs in self.subscriptions.items()
                           for t, typ in subs.items() if typ in (None, "geometry_msgs/PoseStamped")]
            if not targets:
                continue
            msg = self.arm.pose_message(self.frame_id)
            for ws, topic in targets:
                try:
                    ws.send(json.dumps({"op": "publish", "topic": topic, "msg": msg}))
                except Exception:
                    pass

    def publish(self, topic: str, msg: Any) -> None:
        for ws in list(self.clients):
            ws.send(json.dumps({"op": "publish", "topic": topic, "msg": msg}))

    def send_raw(self, text: str) -> None:
        """Send a websocket text frame as is to every client (malformed-message tests)."""
        for ws in list(self.clients):
            ws.send(text)

    def drop_clients(self) -> None:
        """Close every client connection (a dead link)."""
        for ws in list(self.clients):
            ws.close()

    def publishes(self) -> list[dict]:
        return [o for o in self.ops if o.get("op") == "publish"]

    def close(self) -> None:
        self._stop.set()
        if self._pub_thread is not None:
            self._pub_thread.join(2)
        self.server.shutdown()
        self.thread.join(2)


# -- the rehearsal's contact and operator ------------------------------------------------
class PoseSubscriber:
    """A rosbridge client that keeps the latest valid PoseStamped of one topic (the contact's view of the arm)."""

    def __init__(self, url: str, topic: str, timeout: float = 3.0):
        from websockets.sync.client import connect

        from softlab_plugins.rosbridge import MalformedMessage, pose_from_message

        self._parse, self._bad = pose_from_message, MalformedMessage
        self.ws = connect(url, open_timeout=timeout)
        self.topic = topic
        self.T: np.ndarray | None = None
        self.malformed = 0
        self._stop = threading.Event()
        self.ws.send(json.dumps({"op": "subscribe", "topic": topic, "type": "geometry_msgs/PoseStamped"}))
        self.thread = threading.Thread(target=self._loop, name="rehearsal-pose", daemon=True)
        self.thread.start()

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                raw = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except Exception:
                return
            try:
                msg = json.loads(raw)
                if isinstance(msg, dict) and msg.get("op") == "publish" and msg.get("topic") == self.topic:
                    self.T = self._parse(msg.get("msg"))
            except (ValueError, self._bad):
                self.malformed += 1

    def pose(self) -> np.ndarray | None:
        return self.T

    def close(self) -> None:
        self._stop.set()
        try:
            self.ws.send(json.dumps({"op": "unsubscribe", "topic": self.topic}))
            self.ws.close()
        except Exception:
            pass
        self.thread.join(2)


class ContactRehearsal:
    """The wrench on the plate (load on the plate, plate frame) from the plate's pose and a virtual operator.

    See the module docstring for the model and its assumptions. ``pose()``
    returns the plate's 4x4 pose in the base frame (or None before the first).
    """

    def __init__(self, pose: Callable[[], np.ndarray | None], *, normal=(0.0, 0.0, 1.0),
                 displacement=(0.5, 0.0, 0.0), speed: float = 0.05, k_n: float = 600.0, k_t: float = 1000.0,
                 mu: float = 1.0, gap: float = 0.005, start_force: float = 4.0, grip_s: float = 0.3,
                 noise: float = 0.02, seed: int = 0):
        self.pose = pose
        n = np.asarray(normal, float)
        self.n_plate = n / np.linalg.norm(n)
        self.D = np.asarray(displacement, float)
        self.T_move = max(float(np.linalg.norm(self.D)) / speed, 1e-3)
        self.k_n, self.k_t, self.mu, self.gap = k_n, k_t, mu, gap
        self.start_force, self.grip_s, self.noise = start_force, grip_s, noise
        self.rng = np.random.default_rng(seed)
        self._lock = threading.Lock()
        self.phase = "free"  # free -> wait (box placed, waiting for contact) -> grip -> move -> hold -> free
        self.box: np.ndarray | None = None
        self._t_phase = 0.0
        self._b0 = np.zeros(3)
        self.trials = 0

    def on_command(self, cmd: int) -> None:
        """RDT commands seen by the Net F/T: a stream request places the box, a stop lets it go."""
        with self._lock:
            if cmd in (RDT_STREAM, RDT_BUFFERED) and self.phase == "free":
                T = self.pose()
                if T is not None:
                    n = T[:3, :3] @ self.n_plate
                    self.box = T[:3, 3] + self.gap * n
                    self.phase, self.trials = "wait", self.trials + 1
            elif cmd == RDT_STOP:
                self.phase, self.box = "free", None

    def wrench(self) -> np.ndarray:
        with self._lock:
            T = self.pose()
            if T is None or self.box is None:
                f_plate = np.zeros(3)
            else:
                f_plate = self._contact(T)
        noise = self.rng.normal(0.0, self.noise, 3) if self.noise else np.zeros(3)
        return np.concatenate([f_plate + noise, np.zeros(3)])

    def _contact(self, T: np.ndarray) -> np.ndarray:
        now = time.monotonic()
        R, p = T[:3, :3], T[:3, 3]
        n = R @ self.n_plate
        if self.phase == "move":
            s = min(1.0, (now - self._t_phase) / self.T_move)
            self.box = self._b0 + self.D * (10 * s**3 - 15 * s**4 + 6 * s**5)  # minimum jerk
            if s >= 1.0:
                self.phase = "hold"
        d = self.box - p
        pen = -float(d @ n)  # the plate past the box face, along the normal
        if pen <= 0.0:
            if self.phase == "grip":
                self.phase = "wait"
            return np.zeros(3)
        f_n = self.k_n * pen
        tangential = d - (d @ n) * n
        f_t = self.k_t * tangential
        cap = self.mu * f_n
        mag = float(np.linalg.norm(f_t))
        if mag > cap:  # the box slides on the plate: the drag is friction-limited
            f_t *= cap / mag
        if self.phase == "wait" and f_n >= self.start_force:
            self.phase, self._t_phase = "grip", now
        elif self.phase == "grip" and now - self._t_phase >= self.grip_s:
            self.phase, self._t_phase, self._b0 = "move", now, self.box.copy()
        f_base = -f_n * n + f_t  # the box pushes the plate back along -n and drags it along
        return R.T @ f_base
