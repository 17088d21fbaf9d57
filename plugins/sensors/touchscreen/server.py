"""The capture page's server: HTTP for the page's own files and one WebSocket, on its own thread.

Built on `websockets` (asyncio): ``process_request`` serves the few static
files of ``page/`` (an allow-list made from that directory's plain files at
start-up: no path outside it is ever opened) and lets only ``/ws`` through to
the WebSocket handshake. The run's threads talk to it through
:meth:`CaptureServer.show` (a trial's canvas, or the waiting screen),
:meth:`take` (the samples accepted since the last call) and a few readings;
the asyncio loop never blocks them and they never block it.

Security
    By default it binds 127.0.0.1 over plain HTTP (a secure context on the
    same machine). With ``token`` set (``--lan``) every request, the page and
    the WebSocket alike, must carry ``?token=...`` (compared in constant time)
    or gets 403; with ``ssl`` it serves HTTPS/WSS. Every request's ``Host``
    must name the bound address (no DNS rebinding) and a WebSocket's
    ``Origin``, when sent, the page's own. Frames longer than
    ``messages.MAX_MESSAGE`` close that connection (1009), not the run; every
    other refusal (``messages.Refused``) is answered and counted and the
    connection stays. A newer page replaces an older one (a phone that lost
    its network and came back); the older, told so (4001), stays away until
    reloaded (else two open pages would replace each other for ever). The
    page has no operator's controls: the server offers none.

Timing
    On every connection the server probes the page's clock five times
    (``sync``) and keeps the probe with the shortest round trip: page ms →
    ``time.monotonic()`` s, as NTP does, to within half that round trip. A
    trial keeps the offset it started with, so its times stay monotonic
    across a reconnection; the next trial takes the offset of the page now
    connected (another device's clock is not the last one's).
"""

from __future__ import annotations

import asyncio
import hmac
import json
import secrets
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

from softlab_plugins.sensors.touchscreen import messages as M

PAGE_DIR = Path(__file__).with_name("page")
TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
         ".css": "text/css; charset=utf-8", ".svg": "image/svg+xml", ".png": "image/png"}
SYNC_PROBES = 5
#: s a sample's time may lie before its trial was shown or after it arrived, on the run's clock: generous
#: (the probed offset is good to half a round trip; a reloaded page reads the phone's wall clock again)
#: but it keeps a page's clock that is not the touch's (0, the year 5000) out of the run's times
TIME_SLACK_S = 30.0
#: a connection that keeps sending refused messages is closed after this many
MAX_REFUSALS = 200
CSP = ("default-src 'none'; script-src 'self'; style-src 'self'; connect-src 'self'; img-src 'self' data:; "
       "base-uri 'none'; form-action 'none'; frame-ancestors 'none'")


def assets(page_dir: Path = PAGE_DIR) -> dict[str, Path]:
    """URL path → file: the page directory's plain files with a known type (``/`` is index.html)."""
    out = {}
    for p in sorted(page_dir.iterdir()):
        if p.is_file() and not p.is_symlink() and p.suffix in TYPES:
            out["/" + p.name] = p
    if "/index.html" in out:
        out["/"] = out["/index.html"]
    return out


class CaptureServer:
    """Serves the capture page; one participant page at a time; thread-safe."""

    def __init__(self, *, host: str = "127.0.0.1", port: int = 0, token: str | None = None, ssl: Any = None,
                 width_px: float = 390.0, height_px: float = 844.0, page_dir: Path = PAGE_DIR):
        self.host, self.token, self.ssl = host, token, ssl
        self._want_port = int(port)
        self.width_px, self.height_px = float(width_px), float(height_px)
        self._files = {k: v.read_bytes() for k, v in assets(page_dir).items()}
        self._types = {k: TYPES[v.suffix] for k, v in assets(page_dir).items()}
        if token is not None:  # the page's own references carry the token, else its script and style get 403
            self._files = _with_token(self._files, token)
        self._lock = threading.Lock()
        self._samples: deque = deque()
        self._events: deque = deque()
        self._view: dict | None = None  # what the page shows: the current trial's canvas, None = waiting
        self._ledger: M.TrialLedger | None = None
        self._taken: list[list[float]] = []  # the trial's accepted (x, y, stroke): redrawn after a reconnection
        self._trial_offset: float | None = None
        self._shown_at = 0.0  # time.monotonic() when the current trial was shown
        self._told_refusal = False  # the trial's first refusal was handed to the run as an event
        self._offset: tuple[float, float] | None = None  # (round trip s, page ms → monotonic s offset)
        self.screen: dict | None = None
        self.refused = 0
        self.last_refused = ""
        self.connections = 0
        self._conn = None
        self._lost_at: float | None = None
        self._ever = False
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._stop: asyncio.Future | None = None
        self._thread = threading.Thread(target=self._main, name="touchscreen-capture", daemon=True)
        self._thread.start()
        # the thread sets _ready once it listens, or with _error when it cannot: wait for that, not for a fixed
        # time (under load its first imports and the bind took over 10 s, and a server that came up after the
        # constructor gave up was left running); only a thread that died without either ends the wait
        while not self._ready.wait(0.5):
            if not self._thread.is_alive():
                raise OSError("the capture page's server stopped before it listened")
        if self._error is not None:
            raise self._error
        self.url = f"{'https' if ssl else 'http'}://{self._netloc()}/" + (f"?token={token}" if token else "")

    # -- the run's side (any thread) ----------------------------------------------------
    def show(self, view: dict | None) -> str | None:
        """Show a trial's canvas (``view``: kind, strokes, box, offset) or, with None, the waiting screen.

        Returns the new trial's id. The trial's samples start empty; its clock offset is the best one so far.
        """
        with self._lock:
            if view is None:
                self._view, self._ledger = None, None
                tid = None
            else:
                tid = secrets.token_hex(8)
                self._view = {"type": "task", "trial": tid, **view}
                self._ledger = M.TrialLedger(tid, self.width_px, self.height_px, screen=self.screen)
                self._taken = []
                self._told_refusal = False
                self._samples.clear()
                self._trial_offset = self._offset[1] if self._offset else None
                self._shown_at = time.monotonic()
        self._send_view()
        return tid

    def take(self) -> list[dict]:
        """The samples accepted since the last call: {t_mono (s, time.monotonic), x, y, stroke, pointer, ...}."""
        with self._lock:
            out = list(self._samples)
            self._samples.clear()
        return out

    def take_events(self) -> list[tuple[str, str]]:
        """Events since the last call: (kind, message), kind "page-connected", "page-lost" or "page-refused"
        (the first message refused in a trial)."""
        with self._lock:
            out = list(self._events)
            self._events.clear()
        return out

    @property
    def finished(self) -> bool:
        with self._lock:
            return self._ledger is not None and self._ledger.done

    @property
    def connected(self) -> bool:
        return self._conn is not None

    def pages_before(self) -> int:
        """Connections counted before now, the current page's excepted: a later count above it means a
        page was there since (see ``RealTouchscreen.poll``)."""
        with self._lock:
            return self.connections - (1 if self._conn is not None else 0)

    def lost_for(self) -> float:
        """Seconds since the page's connection was lost (0 while one is connected or before the first)."""
        lost = self._lost_at
        return 0.0 if lost is None or self._conn is not None else time.monotonic() - lost

    def drop_connection(self) -> None:
        """Close the page's connection as a lost network would (the page reconnects): for rehearsals and tests."""
        conn = self._conn
        if conn is not None:
            async def _drop():
                conn.transport.abort()  # no closing handshake: as when the Wi-Fi goes
            asyncio.run_coroutine_threadsafe(_drop(), self._loop).result(5.0)

    def close(self) -> None:
        if self._thread.is_alive():
            def _end():
                if self._stop is not None and not self._stop.done():
                    self._stop.set_result(None)
            self._loop.call_soon_threadsafe(_end)
            self._thread.join(10.0)

    # -- the server's thread --------------------------------------------------------------
    def _main(self) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._serve())
        except BaseException as exc:  # reported to the constructor when it fails to start
            self._error = exc
            self._ready.set()
        finally:
            self._loop.close()

    async def _serve(self) -> None:
        from websockets.asyncio.server import serve

        self._stop = self._loop.create_future()
        async with serve(self._handler, self.host, self._want_port, process_request=self._http, ssl=self.ssl,
                         max_size=M.MAX_MESSAGE, max_queue=64, ping_interval=5, ping_timeout=10,
                         server_header=None, logger=_quiet()) as server:
            self.port = server.sockets[0].getsockname()[1]
            self._ready.set()
            await self._stop
            if self._conn is not None:
                await self._conn.close(1001, "the run is over")

    def _netloc(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{host}:{self.port}"

    def _csp(self) -> str:
        # 'self' covers the page's own ws(s):// in CSP 3, but WebKit (Safari, every iOS browser) long matched
        # only the page's scheme (WebKit bug 201591): name the socket's origin too
        ws = "wss" if self.ssl else "ws"
        own = [f"{ws}://{self._netloc()}"] + ([f"{ws}://localhost:{self.port}"] if self.host == "127.0.0.1" else [])
        return CSP.replace("connect-src 'self'", "connect-src 'self' " + " ".join(own))

    def _authorised(self, path: str) -> bool:
        if self.token is None:
            return True
        got = parse_qs(urlsplit(path).query).get("token", [""])[0]
        return hmac.compare_digest(got.encode(), self.token.encode())

    def _http(self, connection, request):
        from websockets.datastructures import MultipleValuesError

        headers = request.headers
        path = urlsplit(request.path).path
        try:  # a header sent twice (two Hosts, two Origins) is a malformed request, not a server error
            host, origin = headers.get("Host"), headers.get("Origin")
        except MultipleValuesError:
            return connection.respond(400, "a header is repeated\n")
        if host not in (self._netloc(), f"localhost:{self.port}" if self.host == "127.0.0.1" else None):
            return connection.respond(421, "wrong host\n")
        if not self._authorised(request.path):
            return connection.respond(403, "this page needs the run's token: use the address softlab printed\n")
        if path == "/ws":
            if origin is not None and urlsplit(origin).netloc not in (self._netloc(), f"localhost:{self.port}"):
                return connection.respond(403, "cross-origin connection refused\n")
            return None  # the WebSocket handshake goes on
        body = self._files.get(path)
        if body is None:
            return connection.respond(404, "not found\n")
        resp = connection.respond(200, "")
        for k in ("Content-Type", "Content-Length"):
            del resp.headers[k]
        resp.headers["Content-Type"] = self._types[path]
        resp.headers["Content-Length"] = str(len(body))
        resp.headers["Cache-Control"] = "no-store"
        resp.headers["Content-Security-Policy"] = self._csp()
        resp.headers["X-Content-Type-Options"] = "nosniff"
        resp.headers["Referrer-Policy"] = "no-referrer"  # the token is in the URL
        resp.body = body
        return resp

    async def _handler(self, conn) -> None:
        with self._lock:  # one step: whoever sees the page connected sees the event and the count too
            self._events.append(("page-connected", "participant's page connected" if not self._ever
                                 else "participant's page connected again"))
            self._ever = True
            self.connections += 1
            old, self._conn = self._conn, conn
            # this page's clock is probed afresh: it may be another device's, or a wall clock set since
            self._offset = None
        if old is not None:
            await old.close(4001, "replaced by a newer page")
        refusals = 0
        probes: dict[int, float] = {}
        try:
            for n in range(SYNC_PROBES):
                probes[n] = time.monotonic()
                await conn.send(json.dumps({"type": "sync", "n": n}))
            async for text in conn:
                recv = time.monotonic()
                try:
                    msg = M.parse(text)
                    reply = self._on_message(msg, recv, probes)
                except M.Refused as exc:
                    refusals += 1
                    with self._lock:
                        self.refused += 1
                        self.last_refused = str(exc)
                        if self._ledger is not None and not self._told_refusal:
                            # once a trial: the operator sees it in the run's events (the rest are counted)
                            self._told_refusal = True
                            self._events.append(("page-refused", f"softlab refused a message from the "
                                                 f"participant's page: {str(exc)[:200]}"))
                        seq = self._ledger.seq if self._ledger else 0
                    await conn.send(json.dumps({"type": "refused", "why": str(exc)[:200], "seq": seq}))
                    if refusals >= MAX_REFUSALS:
                        await conn.close(1008, "too many refused messages")
                        return
                    continue
                if reply is not None:
                    await conn.send(json.dumps(reply))
        except Exception:  # a connection that breaks (ConnectionClosed, a reset) is only that page lost
            pass
        finally:
            with self._lock:  # one step: whoever sees the page gone sees the event and the time too
                if self._conn is conn:
                    self._offset = None  # a trial shown meanwhile takes the clock of the page that comes back
                    self._events.append(("page-lost", "participant's page lost its connection"))
                    self._lost_at = time.monotonic()
                    self._conn = None

    def _on_message(self, msg: dict, recv: float, probes: dict[int, float]) -> dict | None:
        kind = msg["type"]
        if kind == "hello":
            with self._lock:
                self.screen = msg["screen"]
                if self._ledger is not None:  # a turned or resized page: its window bounds the touches now
                    self._ledger.screen = self.screen
            return None
        if kind == "sync":
            sent = probes.pop(msg["n"], None)
            if sent is None:
                raise M.Refused("sync answers no probe")
            rtt = recv - sent
            off = (sent + recv) / 2 - msg["page_ms"] / 1000.0
            with self._lock:
                if self._offset is None or rtt < self._offset[0]:
                    self._offset = (rtt, off)
                if not probes:
                    view = self._resume_view()
                    return view if view is not None else {"type": "wait"}
            return None
        with self._lock:
            led = self._ledger
            if led is None:
                raise M.Refused("no trial is shown")
            if kind == "done":
                led.finish(msg)
                self._view = None
                return {"type": "wait"}
            if self._trial_offset is None:
                if self._offset is None:
                    raise M.Refused("batch before the clock probes were answered")
                self._trial_offset = self._offset[1]
            off = self._trial_offset
            for i, smp in enumerate(msg["samples"]):  # before the ledger takes any: all or nothing
                t = smp[0] / 1000.0 + off
                if not self._shown_at - TIME_SLACK_S <= t <= recv + TIME_SLACK_S:
                    raise M.Refused(f"sample {i}: its time is {t - recv:+.1f} s from now, "
                                    f"{t - self._shown_at:+.1f} s from the trial's start: not this trial's")
            rows = led.accept(msg)
            for r in rows:
                r["t_mono"] = r.pop("t_ms") / 1000.0 + off
                r["recv"] = recv
                self._samples.append(r)
                self._taken.append([r["x"], r["y"], r["stroke"]])
            return {"type": "ack", "trial": led.trial, "seq": led.seq}

    def _resume_view(self) -> dict | None:
        # under the lock: the current trial as it stands (seq taken so far, the trace drawn so far)
        if self._view is None:
            return None
        return {**self._view, "seq": self._ledger.seq if self._ledger else 0, "trace": list(self._taken)}

    def _send_view(self) -> None:
        with self._lock:
            view = self._resume_view() or {"type": "wait"}
        conn = self._conn
        if conn is None:
            return  # sent when the page connects

        async def _send():
            try:
                await conn.send(json.dumps(view))
            except Exception:  # the page is gone: it gets the view when it comes back
                pass
        asyncio.run_coroutine_threadsafe(_send(), self._loop)


def _with_token(files: dict[str, bytes], token: str) -> dict[str, bytes]:
    """The HTML files with each reference to another page file (``src="capture.js"``) given ``?token=``.

    A browser asks for a page's script and style by their relative names, without the page's query; with
    a token required on every request (``--lan``) they would be refused and the page would never start.
    The token is URL-safe base64 (``secrets.token_urlsafe``): nothing in it needs quoting in HTML or a URL.
    """
    names = [k[1:] for k in files if k not in ("/", "/index.html")]
    out = dict(files)
    for path, body in files.items():
        if path.endswith(".html") or path == "/":
            for name in names:
                for q in (b'"', b"'"):
                    body = body.replace(b"=" + q + name.encode() + q, b"=" + q + f"{name}?token={token}".encode() + q)
            out[path] = body
    return out


def _quiet():
    import logging

    log = logging.getLogger("softlab.touchscreen.capture")
    log.propagate = False  # a refused handshake (no token, wrong path) is the page's problem, not a run's message
    log.addHandler(logging.NullHandler())
    return log
