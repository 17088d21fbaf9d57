"""A page without a browser: the capture page's protocol spoken by the `websockets` sync client."""

import json
import time

from websockets.sync.client import connect


class FakePage:
    def __init__(self, url: str, **kw):
        self.ws = connect(url.split("?")[0].replace("http", "ws", 1).rstrip("/") + "/ws"
                          + (("?" + url.split("?", 1)[1]) if "?" in url else ""), open_timeout=10, **kw).__enter__()
        self.got: list[dict] = []

    def send(self, obj) -> None:
        self.ws.send(obj if isinstance(obj, (str, bytes)) else json.dumps(obj))

    def recv(self, timeout: float = 10.0) -> dict:
        m = json.loads(self.ws.recv(timeout=timeout))
        self.got.append(m)
        return m

    def handshake(self) -> dict:
        """Answer the clock probes; return what the server shows next (a task or "wait")."""
        while True:
            m = self.recv()
            if m["type"] == "sync":
                self.send({"type": "sync", "n": m["n"], "page_ms": time.time() * 1000.0})
            else:
                return m

    def expect(self, kind: str) -> dict:
        while True:
            m = self.recv()
            if m["type"] == kind:
                return m

    def close(self) -> None:
        self.ws.close()


def rows(n: int, t0: float | None = None, x0: float = 100.0, y0: float = 500.0, first: bool = True):
    t0 = time.time() * 1000.0 if t0 is None else t0
    return [[t0 + 8.0 * i, x0 + i, y0 + 0.5 * i, 0.5, 10.0, 10.0, 7, 0 if (first and i == 0) else 1]
            for i in range(n)]
