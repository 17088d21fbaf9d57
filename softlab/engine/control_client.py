"""The client half of the control socket (softlab.engine.control): where a run's socket is, and a connection to it.

``softlab control`` and ``softlab monitor`` import only this module (no
server code). :class:`ControlClient` has the EngineControl methods the
monitor calls, each one request and its reply; see softlab.engine.control
for the protocol, the security model and where the socket is.
"""

from __future__ import annotations

import errno
import getpass
import json
import os
import socket
import stat
import struct
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

from softlab.errors import SoftlabError

#: seconds a client waits for a reply before it gives up
CLIENT_TIMEOUT = 5.0
#: the longest line either side sends, in bytes (a questionnaire's answers fit many times over)
MAX_LINE = 64 * 1024
#: the first line of a pointer file (an entry beside the store that names a socket elsewhere)
POINTER_MAGIC = "softlab-control-socket 1"


class ControlUnavailable(SoftlabError):
    """The run has no usable control socket: it is not running (or runs elsewhere)."""


class ControlRefused(SoftlabError):
    """The running engine refused a request (the reply's error says why)."""


def entry_path(store_path: str | Path, run_id: str) -> Path:
    """``<store>.<run id>.ctl`` beside the store (absolute): the socket itself, or a pointer to it."""
    from softlab.store.lock import lock_path

    return lock_path(Path(os.path.abspath(store_path)), run_id).with_suffix(".ctl")


def max_socket_path() -> int:
    """The longest path (in bytes) a UNIX socket can be bound to here: sun_path less its NUL."""
    return 107 if sys.platform.startswith("linux") else 103


def runtime_dir() -> Path:
    """A directory only this user can enter: $XDG_RUNTIME_DIR/softlab, else <tmp>/softlab-<uid> (mode 0700)."""
    base = os.environ.get("XDG_RUNTIME_DIR")
    uid = os.getuid()
    if base and os.path.isabs(base) and os.path.isdir(base):
        d = Path(base) / "softlab"
    else:
        d = Path(tempfile.gettempdir()) / f"softlab-{uid}"
    try:
        os.mkdir(d, 0o700)
    except FileExistsError:
        pass
    except OSError as exc:
        raise SoftlabError(f"cannot create the control socket's directory {d}: {exc.strerror}",
                           hint="set XDG_RUNTIME_DIR or TMPDIR to a writable directory") from None
    st = os.lstat(d)
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != uid or st.st_mode & 0o077:
        raise SoftlabError(f"{d} is not a private directory of this user (a link, another owner, or open to "
                           "others): no control socket there", hint=f"remove {d}, or set XDG_RUNTIME_DIR")
    return d


def read_pointer(entry: Path) -> Path:
    """The socket a pointer file names (its second line, an absolute path); ControlUnavailable if it is none."""
    with open(entry, "rb") as fh:
        text = fh.read(4096).decode("utf-8", errors="replace").splitlines()
    if len(text) < 2 or text[0].strip() != POINTER_MAGIC or not os.path.isabs(text[1].strip()):
        raise ControlUnavailable(f"{entry} is not a softlab control socket nor a pointer to one",
                                 hint="remove it if no run uses it")
    return Path(text[1].strip())


def peer_credentials(sock: socket.socket) -> tuple[int | None, int | None]:
    """(pid, uid) of the process at the other end of a connected UNIX socket, or (None, None) where the
    platform cannot say (no SO_PEERCRED): the socket's mode 0600 alone guards it there."""
    opt = getattr(socket, "SO_PEERCRED", None)
    if opt is None:
        return None, None
    try:
        raw = sock.getsockopt(socket.SOL_SOCKET, opt, struct.calcsize("3i"))
    except OSError:
        return None, None
    pid, uid, _gid = struct.unpack("3i", raw)
    return pid, uid


# -- the client ----------------------------------------------------------------------------------------
def default_who(tool: str = "softlab control") -> str:
    try:
        user = getpass.getuser()
    except Exception:
        user = f"uid {os.getuid()}"
    return f"{user}@{socket.gethostname()} via {tool}"


class ControlClient:
    """A connection to a running engine's control socket, with the EngineControl methods the monitor calls.

    Each method sends one request and waits for its reply; a refusal raises
    ControlRefused (its message is the engine's), a run that is not live (or
    a lost connection) ControlUnavailable. Thread-safe: one request at a time.
    """

    remote = True  # the monitor leaves without stopping a run it does not own

    def __init__(self, store_path: str | Path | None, run_id: str, who: str | None = None,
                 timeout: float = CLIENT_TIMEOUT):
        from softlab.store.read import store_path as resolve

        self.run_id = run_id
        self.entry = entry_path(resolve(store_path), run_id)
        self.who = who or default_who()
        self.timeout = timeout
        self._sock: socket.socket | None = None
        self._buf = b""
        self._lock = threading.Lock()

    def locate(self) -> Path:
        """The socket's path (through the pointer file when there is one); ControlUnavailable when none."""
        try:
            st = os.lstat(self.entry)
        except FileNotFoundError:
            raise ControlUnavailable(f"run {self.run_id} has no control socket ({self.entry} does not exist): "
                                     "it is not running on this machine", hint="softlab runs; softlab show RUN") \
                from None
        except OSError as exc:
            raise ControlUnavailable(f"cannot reach {self.entry}: {exc.strerror}") from None
        if stat.S_ISSOCK(st.st_mode):
            return self.entry
        if stat.S_ISREG(st.st_mode):
            try:
                return read_pointer(self.entry)
            except OSError as exc:
                raise ControlUnavailable(f"cannot read {self.entry}: {exc.strerror}") from None
        raise ControlUnavailable(f"{self.entry} is not a softlab control socket")

    def connect(self) -> "ControlClient":
        path = self.locate()
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.settimeout(self.timeout)
        try:
            sock.connect(str(path))
        except OSError as exc:
            sock.close()
            if exc.errno in (errno.ECONNREFUSED, errno.ENOENT):
                raise ControlUnavailable(f"run {self.run_id} is not live: its control socket {path} is stale (the "
                                         "process that ran it is gone)", hint=f"softlab resume {self.run_id}") \
                    from None
            if exc.errno in (errno.EACCES, errno.EPERM):
                raise ControlUnavailable(f"no permission to connect to {path}: the run belongs to another user") \
                    from None
            raise ControlUnavailable(f"cannot connect to {path}: {exc.strerror or exc}") from None
        _pid, uid = peer_credentials(sock)
        if uid is not None and uid != os.getuid():
            sock.close()
            raise ControlUnavailable(f"{path} is served by uid {uid}, not by this user: not connecting")
        self._sock, self._buf = sock, b""
        return self

    def close(self) -> None:
        with self._lock:
            self._drop()

    def _drop(self) -> None:
        if self._sock is not None:
            self._sock.close()
        self._sock, self._buf = None, b""

    def __enter__(self) -> "ControlClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def request(self, op: str, **args: Any) -> dict:
        """Send one request; the reply (ok) or ControlRefused / ControlUnavailable."""
        try:
            line = json.dumps({"op": op, "args": args, "who": self.who}, allow_nan=False).encode() + b"\n"
        except ValueError:
            raise SoftlabError(f"{op}: a non-finite number cannot be sent") from None
        with self._lock:
            for first in (True, False):
                if self._sock is None:
                    self.connect()
                try:
                    self._sock.sendall(line)
                    break
                except OSError as exc:  # a connection the server closed meanwhile: nothing was sent
                    self._drop()
                    if not first:
                        raise ControlUnavailable(f"lost the connection to run {self.run_id}: {exc}") from None
            try:
                reply = self._read_reply()
            except (OSError, ValueError) as exc:
                self._drop()
                raise ControlUnavailable(f"no reply from run {self.run_id} ({exc}); it may have ended") from None
        if not isinstance(reply, dict) or not reply.get("ok"):
            error = reply.get("error") if isinstance(reply, dict) else None
            raise ControlRefused(f"run {self.run_id} refused '{op}': {error or 'no reason given'}")
        return reply

    def _read_reply(self) -> Any:
        while b"\n" not in self._buf:
            chunk = self._sock.recv(65536)
            if not chunk:
                raise ValueError("the connection was closed")
            self._buf += chunk
            if len(self._buf) > 16 * MAX_LINE:
                raise ValueError("a reply too long")
        line, self._buf = self._buf.split(b"\n", 1)
        return json.loads(line.decode("utf-8"))

    # -- EngineControl, as the monitor calls it ------------------------------------------------
    @property
    def state(self) -> str:
        return str(self.request("status").get("state", ""))

    def status(self) -> dict:
        return self.request("status")

    def pending(self) -> list[dict]:
        return list(self.request("status").get("pending") or [])

    def pause(self) -> None:
        self.request("pause")

    def resume(self) -> None:
        self.request("resume")

    def abort_trial(self) -> None:
        self.request("abort")

    def stop(self, reason: str | None = None) -> None:
        self.request("stop", **({"reason": reason} if reason else {}))

    def emergency_stop(self) -> None:
        self.request("estop")

    def ready(self) -> None:
        self.request("ready")

    def note(self, text: str) -> None:
        self.request("note", text=str(text))

    def verdict(self, index: int, success: bool) -> None:
        self.request("verdict", index=int(index), success=bool(success))

    def answer(self, prompt_id: str, value: Any) -> None:
        self.request("answer", id=str(prompt_id), value=value)
