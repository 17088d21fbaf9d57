"""A scripted participant: headless Chromium driven over the DevTools protocol (CDP), for the capture page.

Used by the capture tests, ``benchmarks/bench_ch5_capture.py`` and the
docs' screenshots; not by a run. Debian's ``chromium`` is started with
``--remote-debugging-port=0`` (the port it picks is read from its
``DevToolsActivePort`` file), each page is a target opened over HTTP
(``/json/new``) and driven over its own WebSocket with the `websockets`
sync client: no browser download, no Playwright. Touches are
``Input.dispatchTouchEvent``: trusted events, which the page sees as Pointer
Events of type "touch" with their pressure (``force``) and contact size
(``radiusX``/``radiusY``, half the contact's width and height).
"""

from __future__ import annotations

import base64
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any, Iterable

SIZES = {"phone": (390, 844, 3.0), "tablet": (820, 1180, 2.0)}  # CSS px wide, tall, device pixel ratio


def chromium_path() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


class Page:
    """One browser tab over its CDP WebSocket (commands answered in order; events kept for ``wait_event``)."""

    def __init__(self, ws_url: str, target_id: str, browser: "Browser"):
        from websockets.sync.client import connect

        self.id = target_id
        self.browser = browser
        self._ws = connect(ws_url, max_size=64 * 2**20, open_timeout=20).__enter__()  # closed in close()
        self._n = 0
        self.events: list[dict] = []

    def call(self, method: str, timeout: float = 30.0, **params) -> dict:
        self._n += 1
        n = self._n
        self._ws.send(json.dumps({"id": n, "method": method, "params": params}))
        end = time.monotonic() + timeout
        while True:
            msg = json.loads(self._ws.recv(timeout=max(0.01, end - time.monotonic())))
            if msg.get("id") == n:
                if "error" in msg:
                    raise RuntimeError(f"CDP {method}: {msg['error']}")
                return msg.get("result", {})
            if "method" in msg and len(self.events) < 10000:
                self.events.append(msg)

    def eval(self, expr: str) -> Any:
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"page script failed: {r['exceptionDetails'].get('text')}: {expr[:80]}")
        return r.get("result", {}).get("value")

    def wait(self, expr: str, timeout: float = 20.0) -> Any:
        end = time.monotonic() + timeout
        while True:
            try:
                v = self.eval(expr)
            except RuntimeError:  # the page is still loading: its elements are not there yet
                v = None
            if v:
                return v
            if time.monotonic() > end:
                raise TimeoutError(f"the page never satisfied: {expr}")
            time.sleep(0.02)

    def size(self, width: int, height: int, dpr: float, mobile: bool = True) -> None:
        self.viewport = (width, height)
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=dpr,
                  mobile=mobile, screenWidth=width, screenHeight=height)
        self.call("Emulation.setTouchEmulationEnabled", enabled=True, maxTouchPoints=5)

    def goto(self, url: str) -> None:
        self.call("Page.enable")
        self.call("Page.navigate", url=url)

    def touch(self, kind: str, x: float, y: float, *, force: float = 0.5, radius: float = 6.0, ident: int = 0) -> None:
        """One touch event: kind "touchStart", "touchMove" or "touchEnd" at client (x, y) CSS px."""
        pts = [] if kind == "touchEnd" else [{"x": x, "y": y, "radiusX": radius, "radiusY": radius, "force": force,
                                              "id": ident}]
        self.call("Input.dispatchTouchEvent", type=kind, touchPoints=pts)

    def stroke(self, points: Iterable[tuple[float, float]], *, force: float = 0.5, radius: float = 6.0,
               pause_s: float = 0.0) -> int:
        """A finger down at the first point, through the others, up at the last: the number of events sent.

        A move to where the finger already is is left out: it is no pointer event (Chromium fires none).
        """
        pts = [tuple(map(float, p)) for p in points]
        pts = [p for i, p in enumerate(pts) if i == 0 or p != pts[i - 1]]
        self.touch("touchStart", *pts[0], force=force, radius=radius)
        for p in pts[1:]:
            if pause_s:
                time.sleep(pause_s)
            self.touch("touchMove", *p, force=force, radius=radius)
        self.touch("touchEnd", *pts[-1])
        return len(pts) + 1

    def screenshot(self, path: Path) -> Path:
        data = self.call("Page.captureScreenshot", format="png")["data"]
        Path(path).write_bytes(base64.b64decode(data))
        return Path(path)

    def close(self) -> None:
        try:
            self._ws.close()
        finally:
            self.browser._close_target(self.id)


class Browser:
    """A headless Chromium of its own (a temporary profile), closed with ``close`` or a ``with`` block."""

    def __init__(self, exe: str | None = None, *, extra_args: tuple[str, ...] = ()):
        exe = exe or chromium_path()
        if not exe:
            raise FileNotFoundError("chromium is not installed (Debian: apt-get install chromium)")
        self._profile = tempfile.mkdtemp(prefix="softlab-chromium-")
        args = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--no-default-browser-check",
                "--disable-extensions", "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--metrics-recording-only", "--mute-audio", "--hide-scrollbars",
                "--disable-renderer-backgrounding", "--disable-background-timer-throttling",
                "--disable-backgrounding-occluded-windows", f"--user-data-dir={self._profile}",
                "--remote-debugging-port=0", "--remote-debugging-address=127.0.0.1", *extra_args, "about:blank"]
        self._proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        port_file = Path(self._profile) / "DevToolsActivePort"
        end = time.monotonic() + 60
        while not (port_file.is_file() and port_file.read_text().strip()):
            if self._proc.poll() is not None or time.monotonic() > end:
                self.close()
                raise RuntimeError("chromium did not open its DevTools port")
            time.sleep(0.05)
        self.port = int(port_file.read_text().split()[0])
        self.pages: list[Page] = []

    def _http(self, path: str, method: str = "GET") -> Any:
        req = urllib.request.Request(f"http://127.0.0.1:{self.port}{path}", method=method)
        with urllib.request.urlopen(req, timeout=20) as r:
            return json.loads(r.read() or b"null")

    def new_page(self, size: str | tuple = "phone") -> Page:
        w, h, dpr = SIZES[size] if isinstance(size, str) else size
        info = self._http("/json/new?about:blank", method="PUT")
        page = Page(info["webSocketDebuggerUrl"], info["id"], self)
        page.size(w, h, dpr)
        self.pages.append(page)
        return page

    def _close_target(self, target_id: str) -> None:
        try:
            self._http(f"/json/close/{target_id}")
        except (OSError, ValueError):
            pass

    def close(self) -> None:
        for p in list(self.pages):
            try:
                p._ws.close()
            except Exception:  # a page already gone
                pass
        self.pages = []
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait(10)
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> "Browser":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def canvas_geometry(page: Page) -> dict:
    """Where the task canvas is on the page: left, top (client CSS px) and scale (CSS px per figure px)."""
    w, h = page.viewport
    want = 390.0 * min(1.0, w / 390.0, h / 844.0)  # the page's own layout rule (capture.js)
    # once the emulated size has reached the page and its resize handler has laid the canvas out again
    return page.wait("(function(){var c=document.getElementById('task'); var r=c.getBoundingClientRect();"
                     f" return innerWidth=={w} && innerHeight=={h} && Math.abs(r.width-{want})<0.01 && "
                     "{left:r.left, top:r.top, scale:r.width/390};})()")


def to_client(geom: dict, x: float, y: float) -> tuple[float, float]:
    return geom["left"] + x * geom["scale"], geom["top"] + y * geom["scale"]

