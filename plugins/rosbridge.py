"""The rosbridge v2 link (JSON over a websocket): the checks of its options and of every message from the robot.

Shared by the devices that talk to ROS through rosbridge: the velocity arm
(``softlab_plugins.arms.velocity_arm``) and the motion-capture pose sensor
(``softlab_plugins.sensors.mocap``), and by the rehearsal servers that stand in
for them on loopback. A message is checked field by field: a missing field,
a wrong type, a non-finite number or a pose out of range is a
:class:`MalformedMessage`, never a value.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

from softlab.lazyimport import module

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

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


def check_ros_name(name: str) -> str:
    if not isinstance(name, str) or len(name) > 256 or not _ROS_NAME.fullmatch(name):
        raise ValueError(f"{name!r} is not a ROS name (letters, digits, _ and /, e.g. /servo_node/delta_twist_cmds)")
    return name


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


def count_malformed(dev: Any, exc: Exception, limit: int, link: str) -> str | None:
    """Count a malformed message on a device's link (``dev.malformed``, and ``dev._malformed_run`` in a row,
    which the device resets on a good one); log the first; the link's failure message once ``limit`` come in
    a row (else None): a robot that keeps sending garbage is a dead link, one bad message is not."""
    dev.malformed += 1
    dev._malformed_run += 1
    dev.last_malformed = str(exc)
    if dev.malformed == 1:
        import logging

        logging.getLogger(type(dev).__module__).warning("%s: malformed message: %s", link, exc)
    if dev._malformed_run >= limit:
        return f"{dev._malformed_run} malformed messages in a row from the robot (last: {dev.last_malformed})"
    return None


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


def connect(url: str, timeout: float, device: str) -> Any:
    """An open websocket to rosbridge (websockets' sync client, kept open for the device's life);
    DeviceFault(kind="connection") when it cannot be reached."""
    from softlab.errors import DeviceFault
    from websockets.sync.client import connect as ws_connect

    try:
        return ws_connect(url, open_timeout=timeout)
    except Exception as exc:  # connection refused, bad URL, timeout
        raise DeviceFault(f"cannot reach rosbridge at {url}: {exc}", device=device, kind="connection") from exc


def parse_op(raw: Any) -> dict:
    """One websocket message from rosbridge as its op: an object with a string 'op'; MalformedMessage otherwise."""
    if not isinstance(raw, str):
        raise MalformedMessage("a binary frame (softlab asks for JSON, no compression)")
    try:
        msg = json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise MalformedMessage(f"not JSON ({exc})") from None
    if not isinstance(msg, dict) or not isinstance(msg.get("op"), str):
        raise MalformedMessage("not a rosbridge op (an object with a string 'op')")
    return msg


def receive_loop(ws: Any, stop: Any, on_message: Any) -> str | None:
    """A subscriber's receiving thread: every message to ``on_message`` until ``stop`` is set.

    Returns what ended the link (one line) when anything but ``stop`` did, so that the device
    reports a dead link instead of going silent; None when it was stopped.
    """
    try:
        while not stop.is_set():
            try:
                raw = ws.recv(timeout=0.1)
            except TimeoutError:
                continue
            on_message(raw)
    except BaseException as exc:  # anything that ends the thread is a dead link, never a silent one
        if not stop.is_set():
            return f"{type(exc).__name__}: {exc}"
    return None


def close_link(ws: Any, stop: Any, thread: Any, ops: Any = (), send: Any = None) -> None:
    """Close a device's rosbridge link: stop and join its thread, send the teardown ops (unsubscribe,
    unadvertise), then close the socket. Each op is tried on its own: at closing, a socket that is
    already dead is no error (the device has reported the lost link when it happened)."""
    stop.set()
    if thread is not None:
        thread.join(timeout=2.0)
    send = send or (lambda op: ws.send(json.dumps(op)))
    for op in ops:
        try:
            send(op)
        except Exception:
            pass
    try:
        ws.close()
    except Exception:
        pass
