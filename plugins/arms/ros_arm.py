"""The real backends' common part: a rosbridge v2 link to a ROS 1 arm, its joint states checked, the interface.

:class:`RosChainArm` connects (:func:`softlab_plugins.rosbridge.connect`),
subscribes to the arm's ``sensor_msgs/JointState`` topic and runs one thread
that receives every message and, for arms that stream commands, calls
:meth:`RosChainArm._tick` at ``publish_rate_hz``. A joint-state message is
checked field by field (:func:`joints_from_message`): names and positions
lists of equal length, every position finite and within the joint limits
(plus a 0.1 rad margin); a message naming none of the arm's joints (a
gripper's, the head's) is ignored; anything else wrong is counted as
malformed and the last good state kept; ``max_malformed`` in a row make the
link a fault. No valid joint state for ``joint_timeout_s`` is a
``DeviceFault(kind="stale")`` at the next call; a dead socket or thread is a
``DeviceFault(kind="connection")``.

The pose is the arm's own forward kinematics of the measured joints (the
same chain as the sim: what the plan checked is what the robot reports).
:meth:`move_to` checks the goal and the straight path with the arm's own IK
from the measured joints before anything is sent; the subclass then sends it
(the Sawyer streams joint positions, the iiwa asks MoveIt).
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

from softlab.lazyimport import module
from softlab.errors import DeviceFault
from softlab_plugins.arms.cartesian import CartesianMove, check_path
from softlab_plugins.arms.chain import Chain, check_pose, transform
from softlab_plugins.arms.chain_arm import COMMANDS, QUERIES, check_speed
from softlab_plugins.rosbridge import MalformedMessage, check_ws_url, close_link, connect, count_malformed, parse_op

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

#: a measured joint this far (rad) beyond its limit is a broken message (or another robot), not a state
LIMIT_MARGIN = 0.1


class RosLinkOptions(BaseModel):
    """The rosbridge link both real arms share."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    url: str = Field("ws://localhost:9090", description="rosbridge v2 websocket URL (ws:// or wss://)")
    connect_timeout_s: float = Field(3.0, gt=0, le=60)
    joint_timeout_s: float = Field(0.5, gt=0, le=60, description="s without a valid joint state -> stale fault")
    max_malformed: int = Field(10, ge=1, le=10**6,
                               description="malformed messages in a row from the robot before the link is a fault")

    _url = field_validator("url")(classmethod(lambda cls, v: check_ws_url(v)))


def joints_from_message(msg: Any, names: list[str], lower: np.ndarray, upper: np.ndarray) -> np.ndarray | None:
    """The arm's joint positions (rad, in ``names`` order) from a sensor_msgs/JointState; None when it names none
    of them; MalformedMessage when it is not a sound state of this arm."""
    if not isinstance(msg, dict):
        raise MalformedMessage("the joint state is not an object")
    got, pos = msg.get("name"), msg.get("position")
    if not isinstance(got, list) or not all(isinstance(n, str) for n in got):
        raise MalformedMessage("joint state: 'name' is not a list of strings")
    if not isinstance(pos, list) or len(pos) != len(got):
        raise MalformedMessage(f"joint state: 'position' is not a list of {len(got)} numbers")
    index = {n: i for i, n in enumerate(got)}
    if not any(n in index for n in names):
        return None
    missing = [n for n in names if n not in index]
    if missing:
        raise MalformedMessage(f"joint state without {', '.join(missing)}")
    q = np.empty(len(names))
    for k, n in enumerate(names):
        v = pos[index[n]]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise MalformedMessage(f"joint state: position of {n} is not a number ({type(v).__name__})")
        q[k] = float(v)
    if not np.isfinite(q).all():
        raise MalformedMessage(f"joint state: a position is not finite ({q.tolist()})")
    bad = (q < lower - LIMIT_MARGIN) | (q > upper + LIMIT_MARGIN)
    if bad.any():
        n = names[int(np.argmax(bad))]
        raise MalformedMessage(f"joint state: {n} at {q[int(np.argmax(bad))]:.3f} rad is outside its limits")
    return q


def pose_message(T: np.ndarray, frame_id: str) -> dict:
    from softlab_plugins.arms.chain import mat_to_quat

    w, x, y, z = (float(v) for v in mat_to_quat(T[:3, :3]))
    p = [float(v) for v in T[:3, 3]]
    return {"position": {"x": p[0], "y": p[1], "z": p[2]}, "orientation": {"w": w, "x": x, "y": y, "z": z}}


def stamp(t: float) -> dict:
    secs = int(t)
    return {"secs": secs, "nsecs": int(round((t - secs) * 1e9)) % 1_000_000_000}


class RosChainArm:
    """A real arm over rosbridge: joint states in, the subclass's commands out (see the module docstring)."""

    COMMANDS = COMMANDS
    QUERIES = QUERIES
    #: Hz at which _tick runs (None: the arm streams nothing)
    rate_hz: float | None = None

    def __init__(self, chain: Chain, options: Any, link: RosLinkOptions, joint_topic: str, joint_names: list[str],
                 device: str):
        self.chain, self.o, self.link, self.device = chain, options, link, device
        self.joint_topic, self.names = joint_topic, list(joint_names)
        self._conn = connect(link.url, link.connect_timeout_s, device)
        self.ws = self._conn.__enter__()  # the connection lives as long as the device, not a with-block
        self._lock = threading.RLock()
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self._t_open = time.monotonic()
        self._q: np.ndarray | None = None
        self._q_stamp: float | None = None
        self.received = self.malformed = self._malformed_run = 0
        self.last_malformed: str | None = None
        self.error: tuple[str, str] | None = None  # (message, DeviceFault kind)
        self.send({"op": "subscribe", "topic": joint_topic, "type": "sensor_msgs/JointState"})
        self._setup()
        self._thread = threading.Thread(target=self._loop, name=f"rosbridge-{device}", daemon=True)
        self._thread.start()

    # -- the link ---------------------------------------------------------------------------------
    def send(self, op: dict) -> None:
        """Send one op; a closed or failing socket is a DeviceFault(kind="connection")."""
        try:
            with self._send_lock:
                self.ws.send(json.dumps(op, allow_nan=False))
        except (TypeError, ValueError):
            raise  # a bug here (a NaN in a message is refused by allow_nan=False), not the link
        except Exception as exc:
            raise DeviceFault(f"{self.device}: rosbridge connection lost: {type(exc).__name__}: {exc}",
                              device=self.device, kind="connection") from exc

    def _setup(self) -> None:
        """Advertise the subclass's topics (before the thread starts)."""

    def _teardown(self) -> list[dict]:
        """The ops that undo _setup."""
        return []

    def _tick(self, now: float) -> None:
        """Called at rate_hz from the link's thread (streaming arms)."""

    def _on_op(self, msg: dict) -> None:
        """A message other than a joint state (subclasses: service responses, action results)."""

    def _fail(self, message: str, kind: str = "connection") -> None:
        if self.error is None:
            self.error = (message, kind)

    def _loop(self) -> None:
        try:
            period = 1.0 / self.rate_hz if self.rate_hz else None
            next_t = time.monotonic()
            while not self._stop.is_set():
                now = time.monotonic()
                if period is not None and now >= next_t:
                    self._tick(now)
                    next_t = max(next_t + period, now)  # fell behind: do not burst
                wait = (next_t - time.monotonic()) if period is not None else 0.05
                try:
                    raw = self.ws.recv(timeout=max(0.0, wait))
                except TimeoutError:
                    continue
                self.on_message(raw)
        except BaseException as exc:  # anything that ends the thread is a dead link, never a silent one
            if not self._stop.is_set():
                self._fail(f"the rosbridge thread died: {type(exc).__name__}: {exc}")

    def on_message(self, raw: Any) -> None:
        try:
            try:
                msg = parse_op(raw)
                if msg["op"] == "publish" and msg.get("topic") == self.joint_topic:
                    q = joints_from_message(msg.get("msg"), self.names, self.chain.lower, self.chain.upper)
                    if q is not None:
                        with self._lock:
                            self._q, self._q_stamp = q, time.monotonic()
                else:
                    self._on_op(msg)
                self._malformed_run = 0
            except MalformedMessage as exc:
                dead = count_malformed(self, exc, self.link.max_malformed, f"{self.device} over rosbridge {self.link.url}")
                if dead:
                    self._fail(dead)
        finally:  # counted once taken, so whoever waits on it sees its effect
            self.received += 1

    def _check(self) -> None:
        if self.error is not None:
            msg, kind = self.error
            raise DeviceFault(f"{self.device}: {msg}" if kind != "connection" else
                              f"{self.device}: rosbridge connection lost: {msg}", device=self.device, kind=kind)
        if not self._thread.is_alive() and not self._stop.is_set():
            raise DeviceFault(f"{self.device}: rosbridge connection lost: the link's thread is not running",
                              device=self.device, kind="connection")

    def fresh(self, now: float | None = None) -> bool:
        now = time.monotonic() if now is None else now
        return self._q_stamp is not None and now - self._q_stamp <= self.link.joint_timeout_s

    def measured(self) -> np.ndarray:
        """The latest valid joint state (waits for the first one up to joint_timeout_s); stale -> DeviceFault."""
        limit = self.link.joint_timeout_s
        while True:
            self._check()
            with self._lock:
                q, st = self._q, self._q_stamp
            now = time.monotonic()
            if st is not None and now - st <= limit:
                return q.copy()
            if st is not None or now - self._t_open > limit:
                bad = f" ({self.malformed} malformed, last: {self.last_malformed})" if self.malformed else ""
                raise DeviceFault(f"{self.device}: no valid joint state on {self.joint_topic} for {limit:g} s{bad}",
                                  device=self.device, kind="stale")
            time.sleep(0.002)

    # -- the interface ----------------------------------------------------------------------------
    def joints(self) -> np.ndarray:
        return self.measured()

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.chain.pose(self.measured())

    def reachable(self, pos: Any, quat: Any) -> str | None:
        return self.chain.reachable(pos, quat, seed=self.measured())

    def plan(self, pos: Any, quat: Any, speed: Any, q_start: np.ndarray | None = None
             ) -> tuple[CartesianMove | None, Any, str | None]:
        """(move, (joint samples, phases), None) from ``q_start`` (default: the measured joints), or
        (None, None, reason)."""
        p, q = check_pose(pos, quat, self.device)
        v = check_speed(speed, self.device)
        q_now = self.measured() if q_start is None else q_start
        why = self.chain.ik(transform(p, q), q_now)[1]
        if why is not None:
            return None, None, f"unreachable: {why}"
        p0, q0 = self.chain.pose(q_now)
        move = CartesianMove(p0, q0, p, q, self.o.limits(), v)
        qs, us, why = check_path(self.chain, move, q_now, step_m=self.o.path_step)
        if why is not None:
            return None, None, why
        return move, (qs, us), None

    def safe_state(self) -> None:
        try:
            self.stop()
        except Exception:  # never raises: the way to safety must not fail
            pass

    def stop(self) -> None:
        raise NotImplementedError

    def close(self) -> None:
        self.safe_state()
        close_link(self.ws, self._stop, self._thread,
                   [{"op": "unsubscribe", "topic": self.joint_topic}, *self._teardown()], send=self.send)

