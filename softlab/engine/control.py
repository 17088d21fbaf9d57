"""The control socket: a running engine driven from a second terminal (``softlab monitor``, ``softlab control``).

A run started by ``softlab run`` / ``softlab resume`` listens on a local
UNIX domain socket; a second monitor (in another terminal, or over ssh on
the same machine) or a script connects to it to pause, resume, stop, abort
a trial, give verdicts and answers, add notes and trigger the emergency
stop. Every action is recorded as the engine's usual event with an
``origin`` field naming where it came from ("control socket: alice@lab via
softlab control (pid 4242)"); actions without one came from the run's own
process (its monitor, Ctrl-C, a signal).

Where the socket is
    ``<store>.<run id>.ctl`` beside the store, named as the run's lock file
    is (softlab.store.lock: each part bounded). That entry is the socket
    itself when its absolute path fits ``sun_path`` (107 bytes on Linux, 103
    on the BSDs and macOS). A longer path cannot be bound, so the socket then
    lives in a private per-user directory (``$XDG_RUNTIME_DIR/softlab``, else
    ``<tmp>/softlab-<uid>``, mode 0700, owned by the user) and the entry
    beside the store is a pointer file (mode 0600) holding the socket's
    path. Clients only ever look at the entry: a relative bind after a
    ``chdir`` would do without the pointer, but the working directory is the
    whole process's and the engine runs beside other threads.

Security model
    No network port. The socket is created with mode 0600 (the umask is
    0o177 while binding, then the mode is set and verified), so only its
    owner (and root) can connect. As defence in depth every connection's
    peer credentials (``SO_PEERCRED``) are checked: a peer with another uid
    is refused with an error reply; where the platform has no
    ``SO_PEERCRED`` the file mode alone guards it. The client checks the
    server's credentials the same way, so a pointer file planted by someone
    else leads nowhere. Anyone who can connect can do what the operator at
    the run's own terminal can do, the emergency stop included.

Protocol
    One JSON object per line each way. A request is ``{"op": ..., "args":
    {...}, "who": "..."}``; the reply is ``{"ok": true, "state": ...}`` or
    ``{"ok": false, "error": "..."}``. Operations: ``status`` (also
    ``ping``: run id, state, pending prompts and verdicts), ``pause``,
    ``resume``, ``stop`` (``reason``), ``abort`` (the current trial),
    ``estop``, ``ready``, ``note`` (``text``), ``verdict`` (``index``,
    ``success``), ``answer`` (``id``, ``value``). Only a complete line is
    acted on: a client that dies mid-line changes nothing. A line that is not
    JSON, names an unknown operation or carries bad arguments (NaN included)
    gets an error reply and the connection stays open; a line longer than
    :data:`MAX_LINE` bytes gets one and the connection is closed. Each
    client has its own thread, so one slow or stuck client delays no other.

The emergency stop
    ``estop`` calls the engine's ``emergency_stop`` on the connection's own
    thread: the rig's guards latch and its safe state is applied there, at
    once, before the reply is sent (softlab.engine.operator), whatever the
    engine's thread is doing; the engine's thread then sees the flag at its
    next checkpoint. It never waits for the control loop.

Life cycle
    The server starts once the run holds its lock (so no other process runs
    the same run) and replaces whatever entry it finds: a socket nobody
    listens on is a crashed run's stale one. It closes, and removes the
    socket and the pointer, when the run reaches a final state or when
    :meth:`ControlServer.close` is called, whichever comes first.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import socket
import stat
import threading
from pathlib import Path
from typing import Any, Callable

from softlab.engine.control_client import (  # noqa: F401  (the client, re-exported: one module to name)
    CLIENT_TIMEOUT, MAX_LINE, POINTER_MAGIC, ControlClient, ControlRefused, ControlUnavailable, default_who,
    entry_path, max_socket_path, peer_credentials, read_pointer, runtime_dir,
)
from softlab.errors import SoftlabError
from softlab.states import FINAL_STATES

#: clients connected at once; one more is told so and closed
MAX_CLIENTS = 16
#: longest "who" kept in the record, in characters
MAX_WHO = 80
#: longest note, stop reason or answer text, in characters
MAX_TEXT = 2000
#: how often the accept loop checks whether the run has ended, in seconds
POLL_S = 0.2

_UMASK_LOCK = threading.Lock()


def _socket_path(entry: Path) -> Path:
    """Where the socket is bound: the entry itself when it fits, else a short name in the runtime directory."""
    if len(os.fsencode(entry)) <= max_socket_path():
        return entry
    name = hashlib.sha256(os.fsencode(os.path.realpath(entry))).hexdigest()[:24] + ".ctl"
    path = runtime_dir() / name
    if len(os.fsencode(path)) > max_socket_path():
        raise SoftlabError(f"no short path for the control socket ({path} is longer than "
                           f"{max_socket_path()} bytes)", hint="set XDG_RUNTIME_DIR or TMPDIR to a short directory")
    return path


def _probe(path: Path) -> bool:
    """True when a server listens on the socket at path (a connect succeeds)."""
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.settimeout(1.0)
    try:
        s.connect(str(path))
        return True
    except OSError:
        return False
    finally:
        s.close()


# -- the server ------------------------------------------------------------------------------------------
def _reject_constant(name: str):
    raise ValueError(f"{name} is not a number here")


def _text(args: dict, key: str, required: bool = True, limit: int = MAX_TEXT) -> str | None:
    value = args.get(key)
    if value is None and not required:
        return None
    if not isinstance(value, str) or not value.strip():
        raise SoftlabError(f"'{key}' must be a non-empty string")
    if len(value) > limit:
        raise SoftlabError(f"'{key}' is longer than {limit} characters")
    return value


def _index(args: dict) -> int:
    value = args.get("index")
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise SoftlabError("'index' must be a trial index (an integer >= 0)")
    return value


def _answer_value(value: Any) -> Any:
    """An answer: a string, a finite number, or a list or object of those (questionnaire item id -> answer)."""
    if isinstance(value, dict):
        return {str(k): _answer_value(v) for k, v in value.items()}
    if isinstance(value, list):  # an item that takes several choices
        return [_answer_value(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, (int, float)) and math.isfinite(value):
        return value
    raise SoftlabError("'value' must be a string, a finite number, or an object of those")


def _who(value: Any) -> str:
    """The client's own name for itself, as the record keeps it: printable, one line, bounded."""
    if not isinstance(value, str):
        return "unnamed client"
    text = " ".join("".join(c if c.isprintable() else " " for c in value).split())
    return text[:MAX_WHO] or "unnamed client"


#: op -> (allowed argument names, what it does)
OPS: dict[str, tuple[tuple[str, ...], str]] = {
    "status": ((), "run id, state and pending prompts/verdicts"),
    "ping": ((), "the same as status"),
    "pause": ((), "pause at the next checkpoint"),
    "resume": ((), "resume a paused run"),
    "stop": (("reason",), "stop the run cleanly (resumable)"),
    "abort": ((), "abort the current trial"),
    "estop": ((), "emergency stop: the rig's safe state, now"),
    "ready": ((), "the participant is ready to leave a gated phase"),
    "note": (("text",), "add a note to the record"),
    "verdict": (("index", "success"), "the operator's verdict on a trial"),
    "answer": (("id", "value"), "answer a pending prompt or questionnaire"),
}


class ControlServer:
    """Serves one running engine on its control socket; see the module's docstring."""

    def __init__(self, handle: Any):
        self.handle = handle
        self.run_id = str(handle.run_id)
        self.entry = entry_path(handle.store_path, self.run_id)
        self.path: Path | None = None  # the socket itself (the entry, or one in the runtime directory)
        self.replaced: str | None = None  # what start() found at the entry: "stale", "live" or None
        self._sock: socket.socket | None = None
        self._ino: tuple[int, int] | None = None
        self._lock = threading.Lock()
        self._conns: set[socket.socket] = set()
        self._closed = False
        self._thread: threading.Thread | None = None

    # -- start and end ----------------------------------------------------------------------
    def start(self) -> "ControlServer":
        """Bind (mode 0600), listen, and serve on a thread of its own; a SoftlabError when it cannot."""
        try:
            self.path = _socket_path(self.entry)
            self.replaced = self._clear_entry()
            if self.path != self.entry:
                self._clear_socket(self.path)
            self._sock = self._bind(self.path)
            if self.path != self.entry:
                self._write_pointer()
        except OSError as exc:
            self._abandon()
            raise SoftlabError(f"cannot open the run's control socket at {self.path or self.entry}: "
                               f"{exc.strerror or exc}", hint="the run goes on; control it from its own terminal") \
                from None
        except SoftlabError:
            self._abandon()
            raise
        self._thread = threading.Thread(target=self._accept_loop, name=f"softlab-control-{self.run_id}",
                                        daemon=True)
        self._thread.start()
        return self

    def _clear_entry(self) -> str | None:
        """Remove what a previous process left at the entry (we hold the run's lock: it is no live run's)."""
        try:
            st = os.lstat(self.entry)
        except FileNotFoundError:
            return None
        if stat.S_ISSOCK(st.st_mode):
            found = "live" if _probe(self.entry) else "stale"
        elif stat.S_ISREG(st.st_mode):
            try:
                target = read_pointer(self.entry)
            except (OSError, ControlUnavailable):
                target = None
            found = "live" if target is not None and _probe(target) else "stale"
            if target is not None:
                self._clear_socket(target)
        else:
            raise SoftlabError(f"{self.entry} is in the way of the run's control socket (neither a socket nor a "
                               "pointer file)", hint="remove it, then resume the run")
        os.unlink(self.entry)
        return found

    @staticmethod
    def _clear_socket(path: Path) -> None:
        """Remove an old socket of ours at path (only a socket owned by this user)."""
        try:
            st = os.lstat(path)
        except FileNotFoundError:
            return
        if stat.S_ISSOCK(st.st_mode) and st.st_uid == os.getuid():
            os.unlink(path)

    def _bind(self, path: Path) -> socket.socket:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            # the umask is the process's: other threads' files made in this instant are 0600 too (never looser)
            with _UMASK_LOCK:
                old = os.umask(0o177)
                try:
                    sock.bind(str(path))
                finally:
                    os.umask(old)
            st = os.lstat(path)
            self._ino = (st.st_dev, st.st_ino)
            os.chmod(path, 0o600)  # where bind ignores the umask
            st = os.lstat(path)
            if not stat.S_ISSOCK(st.st_mode) or st.st_uid != os.getuid() or stat.S_IMODE(st.st_mode) != 0o600 \
                    or (st.st_dev, st.st_ino) != self._ino:
                raise SoftlabError(f"the control socket {path} is not this user's with mode 0600 after binding",
                                   hint="check the directory's permissions")
            sock.listen(MAX_CLIENTS)
            sock.settimeout(POLL_S)
        except BaseException:
            sock.close()
            raise
        return sock

    def _write_pointer(self) -> None:
        tmp = self.entry.with_name(self.entry.name + f".{os.getpid()}.tmp")
        try:
            os.unlink(tmp)  # left by a process of the same pid that crashed here
        except FileNotFoundError:
            pass
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            os.write(fd, f"{POINTER_MAGIC}\n{self.path}\n".encode())
        finally:
            os.close(fd)
        os.replace(tmp, self.entry)

    def _abandon(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        self._remove()

    def _remove(self) -> None:
        """Remove our socket and pointer, and nothing that a later process put there."""
        if self.path is None:
            return
        ours = False
        try:
            st = os.lstat(self.path)
            ours = (st.st_dev, st.st_ino) == self._ino
        except OSError:
            pass
        if ours:
            try:
                os.unlink(self.path)
            except OSError:
                pass
        if self.path != self.entry:
            try:
                if read_pointer(self.entry) == self.path:
                    os.unlink(self.entry)
            except (OSError, ControlUnavailable):
                pass

    def close(self) -> None:
        """Stop serving: no new connections, the open ones closed, the socket (and pointer) removed."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            conns = list(self._conns)
        sock, self._sock = self._sock, None
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            sock.close()
        for conn in conns:
            try:
                conn.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
        self._remove()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2 * POLL_S + 1)

    @property
    def closed(self) -> bool:
        return self._closed

    # -- serving -------------------------------------------------------------------------------
    def _accept_loop(self) -> None:
        while not self._closed:
            if str(getattr(self.handle, "state", "")) in FINAL_STATES:
                self.close()  # the run is over: nothing left to control
                return
            sock = self._sock
            if sock is None:
                return
            try:
                conn, _ = sock.accept()
            except socket.timeout:
                continue
            except OSError:
                return  # closed under us
            conn.settimeout(None)
            with self._lock:
                full = len(self._conns) >= MAX_CLIENTS
                if not full and not self._closed:
                    self._conns.add(conn)
            if full or self._closed:
                self._send(conn, {"ok": False, "error": f"too many control clients (at most {MAX_CLIENTS})"})
                conn.close()
                continue
            threading.Thread(target=self._client, args=(conn,), name="softlab-control-client", daemon=True).start()

    def _client(self, conn: socket.socket) -> None:
        try:
            pid, uid = peer_credentials(conn)
            refused = None
            if uid is not None and uid != os.getuid():  # answered as its first request's reply, then closed
                refused = {"ok": False, "error": f"refused: the client runs as uid {uid}, the run as uid {os.getuid()}"}
            buf = b""
            while not self._closed:
                chunk = conn.recv(65536)
                if not chunk:
                    return  # the client left; a line it did not finish is dropped unread
                buf += chunk
                while b"\n" in buf:
                    line, buf = buf.split(b"\n", 1)
                    if len(line) > MAX_LINE:
                        self._send(conn, self._too_long())
                        return
                    if refused is not None:
                        self._send(conn, refused)
                        return
                    if line.strip():
                        self._send(conn, self.request(line, pid))
                if len(buf) > MAX_LINE:
                    self._send(conn, self._too_long())
                    return
        except OSError:
            return  # a client that vanished: nothing to answer
        finally:
            with self._lock:
                self._conns.discard(conn)
            conn.close()

    @staticmethod
    def _too_long() -> dict:
        return {"ok": False, "error": f"request line longer than {MAX_LINE} bytes: refused, connection closed"}

    @staticmethod
    def _send(conn: socket.socket, reply: dict) -> None:
        try:
            text = json.dumps(reply, default=str, allow_nan=False)
        except ValueError:  # a NaN in pending data: say so instead of sending what JSON cannot hold
            text = json.dumps({"ok": False, "error": "the reply held a non-finite number"})
        try:
            conn.sendall(text.encode() + b"\n")
        except OSError:
            pass

    def request(self, line: bytes, pid: int | None = None) -> dict:
        """One request line -> its reply; never raises (a bad request is an error reply)."""
        try:
            req = json.loads(line.decode("utf-8"), parse_constant=_reject_constant)
        except (UnicodeDecodeError, ValueError) as exc:
            return {"ok": False, "error": f"not a JSON line: {exc}"}
        if not isinstance(req, dict) or not isinstance(req.get("op"), str):
            return {"ok": False, "error": 'a request is a JSON object like {"op": "pause", "args": {}, "who": "..."}'}
        op = req["op"]
        if op not in OPS:
            from softlab.errors import did_you_mean

            hint = did_you_mean(op, list(OPS)) or ("operations: " + ", ".join(OPS))
            return {"ok": False, "error": f"unknown operation '{op[:40]}' ({hint})"}
        args = req.get("args") or {}
        if not isinstance(args, dict):
            return {"ok": False, "error": "'args' must be an object"}
        extra = sorted(set(args) - set(OPS[op][0]))
        if extra:
            return {"ok": False, "error": f"unknown argument '{extra[0]}' for '{op}' (takes: "
                                          f"{', '.join(OPS[op][0]) or 'none'})"}
        who = _who(req.get("who"))
        origin = f"control socket: {who}" + (f" (pid {pid})" if pid else "")
        try:
            reply = self._do(op, args, origin)
        except SoftlabError as exc:
            return {"ok": False, "error": str(exc)}
        except Exception as exc:  # the engine's trouble is the reply's, never the server's nor the run's
            return {"ok": False, "error": f"{op} failed: {type(exc).__name__}: {exc}"}
        return {"ok": True, "state": str(getattr(self.handle, "state", "")), **reply}

    def _do(self, op: str, args: dict, origin: str) -> dict:
        h = self.handle
        if op in ("status", "ping"):
            pending = h.pending() if callable(getattr(h, "pending", None)) else []
            return {"run": self.run_id, "pid": os.getpid(), "pending": pending}
        # a late verdict is still taken, and the emergency stop never refused (softlab.states: after the end
        # it puts the rig in its safe state again); the rest has nothing left to act on
        if str(getattr(h, "state", "")) in FINAL_STATES and op not in ("verdict", "estop"):
            raise SoftlabError(f"run {self.run_id} has ended ({h.state})")
        simple: dict[str, Callable[..., None]] = {"pause": h.pause, "resume": h.resume, "abort": h.abort_trial,
                                                  "estop": h.emergency_stop, "ready": h.ready}
        if op in simple:
            simple[op](origin=origin)
        elif op == "stop":
            reason = _text(args, "reason", required=False)
            from softlab.engine.operator import STOPPED_BY_OPERATOR

            h.stop(reason or f"{STOPPED_BY_OPERATOR} ({origin})", origin=origin)
        elif op == "note":
            h.note(_text(args, "text"), origin=origin)
        elif op == "verdict":
            success = args.get("success")
            if not isinstance(success, bool):
                raise SoftlabError("'success' must be true or false")
            h.verdict(_index(args), success, origin=origin)
        elif op == "answer":
            h.answer(_text(args, "id", limit=200), _answer_value(args.get("value")), origin=origin)
        return {}


def serve(handle: Any) -> ControlServer:
    """Start the control server of a running engine (after it holds its run lock); SoftlabError if it cannot."""
    if not hasattr(socket, "AF_UNIX"):
        raise SoftlabError("this platform has no UNIX domain sockets", hint="control the run from its own terminal")
    return ControlServer(handle).start()


