"""Network faults for rehearsals and tests: a UDP and a TCP proxy that sit between a real backend and its peer.

Device-level faults (softlab.hardware.faults) wrap a device object; these
break the link underneath it, so the backend's own protocol handling is what
gets tested (sequence counters, stale timeouts, a dead connection):

- :class:`UdpProxy` forwards datagrams between a client and ``upstream``;
  those coming back from upstream (``direction="down"``, the default: sensor
  records) or going to it (``"up"``) or both are dropped, duplicated,
  reordered (held back and sent after the next one) or delayed, each with its
  probability, drawn from ``random.Random(seed)``: the same seed gives the
  same decisions for the same datagram order. ``blackhole`` drops everything
  from the moment it is set (a cable pulled, a box that stops sending).
- :class:`TcpProxy` forwards TCP connections (a rosbridge websocket, a
  ``socket://`` serial emulator). :meth:`TcpProxy.cut` closes every
  connection mid-stream (with ``refuse``, new ones are closed at once: the
  link stays down); ``mute_down`` swallows what the peer sends from that
  moment while the client's bytes still go through (a robot that stops
  publishing its state).

Both listen on ``127.0.0.1`` on a port the OS picks, run on daemon threads
and are closed with ``close()`` (or as context managers). They are loopback
tools: ``upstream`` must be a loopback address, so a rig file cannot turn them
into a relay to somewhere else.
"""

from __future__ import annotations

import heapq
import ipaddress
import random
import select
import socket
import threading
import time
from typing import Literal


def _loopback(host: str) -> str:
    try:
        addr = ipaddress.ip_address(socket.gethostbyname(host))
    except (OSError, ValueError):
        addr = None
    if addr is None or not addr.is_loopback:
        raise ValueError(f"the fault proxies forward to loopback peers only, not {host!r}")
    return str(addr)


class UdpProxy:
    """Datagrams between one client and ``upstream``, with seeded drops, duplicates, reordering and delay."""

    def __init__(self, upstream: tuple[str, int], *, seed: int = 0, drop: float = 0.0, duplicate: float = 0.0,
                 reorder: float = 0.0, delay_s: float = 0.0, direction: Literal["down", "up", "both"] = "down"):
        for name, p in (("drop", drop), ("duplicate", duplicate), ("reorder", reorder)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} is a probability in [0, 1], got {p}")
        if not 0.0 <= delay_s <= 10.0:
            raise ValueError(f"delay_s must be in [0, 10] s, got {delay_s}")
        self.upstream = (_loopback(upstream[0]), int(upstream[1]))
        self.drop, self.duplicate, self.reorder, self.delay_s = drop, duplicate, reorder, delay_s
        self.direction = direction
        self.blackhole = False
        self.rng = random.Random(seed)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.up = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.up.connect(self.upstream)
        self.client: tuple[str, int] | None = None
        self.seen = self.forwarded = self.dropped = self.duplicated = self.reordered = 0
        self.delivered: list[bytes] = []  # every datagram sent on in the faulted direction, in order
        self._held: dict[str, bytes | None] = {"down": None, "up": None}
        self._later: list[tuple[float, int, str, bytes]] = []
        self._n = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="udp-fault-proxy", daemon=True)
        self._thread.start()

    def _send(self, way: str, data: bytes) -> None:
        try:
            if way == "down":
                if self.client is not None:
                    self.sock.sendto(data, self.client)
            else:
                self.up.send(data)
        except OSError:
            return
        if self.direction in (way, "both"):
            self.delivered.append(data)
            self.forwarded += 1

    def _faulted(self, way: str, data: bytes) -> None:
        if self.direction not in (way, "both"):
            self._send(way, data)
            return
        self.seen += 1
        rng = self.rng
        if self.blackhole or rng.random() < self.drop:
            self.dropped += 1
            return
        if self._held[way] is None and rng.random() < self.reorder:
            self._held[way] = data  # goes out after the next datagram
            self.reordered += 1
            return
        copies = 2 if rng.random() < self.duplicate else 1
        self.duplicated += copies - 1
        out = [data] * copies
        held, self._held[way] = self._held[way], None
        if held is not None:
            out.append(held)
        for d in out:
            if self.delay_s > 0:
                self._n += 1
                heapq.heappush(self._later, (time.monotonic() + self.delay_s, self._n, way, d))
            else:
                self._send(way, d)

    def _run(self) -> None:
        while not self._stop.is_set():
            timeout = 0.02
            if self._later:
                timeout = max(0.0, min(timeout, self._later[0][0] - time.monotonic()))
            try:
                ready, _, _ = select.select([self.sock, self.up], [], [], timeout)
            except (OSError, ValueError):
                return
            for s in ready:
                try:
                    if s is self.sock:
                        data, peer = self.sock.recvfrom(65536)
                        self.client = peer
                        self._faulted("up", data)
                    else:
                        self._faulted("down", self.up.recv(65536))
                except OSError:
                    continue
            now = time.monotonic()
            while self._later and self._later[0][0] <= now:
                _, _, way, d = heapq.heappop(self._later)
                self._send(way, d)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self.sock.close()
        self.up.close()

    def __enter__(self) -> "UdpProxy":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class TcpProxy:
    """TCP connections to ``upstream``, which can be cut mid-stream or muted in the peer's direction."""

    def __init__(self, upstream: tuple[str, int]):
        self.upstream = (_loopback(upstream[0]), int(upstream[1]))
        self.mute_down = False
        self.refuse = False
        self.connections = 0
        self.bytes_up = self.bytes_down = 0
        self._pairs: list[tuple[socket.socket, socket.socket]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.srv.bind(("127.0.0.1", 0))
        self.srv.listen(8)
        self.srv.settimeout(0.05)
        self.port = self.srv.getsockname()[1]
        self._threads: list[threading.Thread] = []
        self._accept = threading.Thread(target=self._serve, name="tcp-fault-proxy", daemon=True)
        self._accept.start()

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                client, _ = self.srv.accept()
            except (socket.timeout, BlockingIOError):
                continue
            except OSError:
                return
            if self.refuse:
                client.close()
                continue
            try:
                peer = socket.create_connection(self.upstream, timeout=2.0)
            except OSError:
                client.close()
                continue
            self.connections += 1
            with self._lock:
                self._pairs.append((client, peer))
            for src, dst, way in ((client, peer, "up"), (peer, client, "down")):
                t = threading.Thread(target=self._pump, args=(src, dst, way), name=f"tcp-fault-proxy-{way}",
                                     daemon=True)
                t.start()
                self._threads.append(t)

    def _pump(self, src: socket.socket, dst: socket.socket, way: str) -> None:
        src.settimeout(0.05)
        while not self._stop.is_set():
            try:
                data = src.recv(65536)
            except socket.timeout:
                continue
            except OSError:
                break
            if not data:
                break
            if way == "down" and self.mute_down:
                continue
            try:
                dst.sendall(data)
            except OSError:
                break
            if way == "up":
                self.bytes_up += len(data)
            else:
                self.bytes_down += len(data)
        for s in (src, dst):
            _close(s)

    def cut(self, refuse: bool = True) -> None:
        """Close every connection now; with ``refuse`` (default) new ones are closed at once too."""
        self.refuse = refuse
        with self._lock:
            pairs, self._pairs = self._pairs, []
        for a, b in pairs:
            _close(a)
            _close(b)

    def close(self) -> None:
        self._stop.set()
        self.cut()
        self._accept.join(2)
        for t in self._threads:
            t.join(1)
        self.srv.close()

    def __enter__(self) -> "TcpProxy":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _close(s: socket.socket) -> None:
    try:
        s.shutdown(socket.SHUT_RDWR)
    except OSError:
        pass
    try:
        s.close()
    except OSError:
        pass
