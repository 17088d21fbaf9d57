"""Benchmark: four capture pages at 120 Hz each, none of their samples lost; latency from a touch to the store.

Four touchscreen devices (``--backend real``: four capture servers, as four
participants' phones would need) each get one page in one headless Chromium
(Debian's package). A synthetic finger in each page dispatches Pointer
Events at ``--rate`` Hz for ``--seconds`` (circles on the canvas, a lift
every two seconds), through the page's own capture, batching and
WebSocket code; the benchmark polls each device at the method's rate, as
the ``fingerpen_study`` method does, and counts.

Printed, side by side for every page: samples the page made and samples the
device handed over (none lost: equal counts, sequence unbroken), the rate
achieved, refused messages; and three latencies from the touch (the event's
own timestamp, put on the run's clock by the clock probes) measured for the
same samples: to their arrival at the server, to the poll that hands them
to the method, and to the store: each poll's samples are written to a real
store file as the method's ``ctx.record`` has the engine write them (one
``samples`` document to ``softlab.store.writer.Store``, its flusher thread
committing), and a reader on a second connection, as ``softlab show``
would open it, polls the file every ``--read-ms`` for new chunks: a
sample is stored when the chunk holding it is first read back (so the
figure includes up to one read period; the store's code is unchanged).

    python benchmarks/bench_ch5_capture.py [--seconds 60] [--rate 120] [--pages 4] [--poll-hz 10] [--read-ms 5]
                                           [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from pathlib import Path

COLUMNS = ["t", "x", "y", "stroke", "pointer", "pressure", "width", "height"]

FINGER = """
(function (rate, seconds) {
  var c = document.getElementById('task'), r = c.getBoundingClientRect();
  var cx = r.left + r.width / 2, cy = r.top + r.height * 0.6, R = r.width * 0.3;
  var b = window.__bench = {sent: 0, done: false};
  var t0 = performance.now(), id = 41, per = Math.max(2, Math.round(rate * 2)), total = Math.round(rate * seconds);
  function fire(type, k) {
    var a = 2 * Math.PI * k / rate;
    c.dispatchEvent(new PointerEvent(type, {pointerId: id, pointerType: 'touch', isPrimary: true, bubbles: true,
      cancelable: true, clientX: cx + R * Math.cos(a), clientY: cy + R * Math.sin(a) * 0.8,
      pressure: 0.5, width: 9, height: 11}));
    b.sent++;
  }
  var timer = setInterval(function () {
    var due = Math.min(Math.floor((performance.now() - t0) * rate / 1000), total);
    while (b.sent < due) {  // a stroke of two seconds' samples: down, moves, up
      var k = b.sent, j = k % per;
      fire(j === 0 ? 'pointerdown' : (j === per - 1 || k === total - 1) ? 'pointerup' : 'pointermove', k);
    }
    if (b.sent >= total) { clearInterval(timer); b.done = true; }
  }, 1000 / rate);
  return true;
})(%RATE%, %SECONDS%)
"""


def pct(values, q):
    import numpy as np

    return float(np.percentile(np.asarray(values, float), q)) if len(values) else float("nan")


def open_store(path: Path, pages: int):
    """A store file with one run and one running trial per page, its flusher on (as a run has it)."""
    from softlab.store.writer import Store

    store = Store(path)
    store.write({"type": "run-start", "run": "bench", "protocol_name": "bench_ch5_capture", "protocol_text": "",
                 "protocol_hash": "", "backend": "real", "seed": 0, "participant_kind": "human",
                 "participants": [f"P{i + 1}" for i in range(pages)],
                 "schedule": [{"index": i, "phase": "main", "participant": f"P{i + 1}", "seed": 0}
                              for i in range(pages)]})
    for i in range(pages):
        store.write({"type": "trial-start", "run": "bench", "index": i, "attempt": 0, "t": 0.0})
    store.start_flusher()
    return store


class StoreReader(threading.Thread):
    """Reads the store file back on its own connection every ``period`` s: when each sample is first there.

    The chunks keep the samples' touch times on the monotonic clock (the benchmark records ``t_mono``),
    so a chunk read at ``now`` gives each of its samples the latency ``now - t``.
    """

    def __init__(self, path: Path, pages: int, period: float):
        super().__init__(name="bench-store-reader", daemon=True)
        self.path, self.period = path, period
        self.stored: list[list[float]] = [[] for _ in range(pages)]
        self.rows = [0] * pages
        self.stop = threading.Event()
        self.error: BaseException | None = None

    def run(self) -> None:
        import sqlite3

        from softlab.store import codec

        try:
            con = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, check_same_thread=False)
            last = 0
            while True:
                stopping = self.stop.is_set()
                found = con.execute("SELECT rowid, idx, nrows, columns, codec, data FROM chunks WHERE rowid > ? "
                                    "AND stream = 'touch' ORDER BY rowid", (last,)).fetchall()
                now = time.monotonic()
                for rowid, idx, nrows, cols, cdc, blob in found:
                    t = codec.decode(blob, nrows, len(json.loads(cols)), cdc)[:, 0]
                    self.stored[idx].extend((now - t).tolist())
                    self.rows[idx] += nrows
                    last = rowid
                if stopping:
                    break
                time.sleep(self.period)
            con.close()
        except BaseException as exc:  # reported by main
            self.error = exc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="how long each finger moves (s; default the minute)")
    ap.add_argument("--rate", type=float, default=120.0, help="touch events per second per page (Hz)")
    ap.add_argument("--pages", type=int, default=4, help="pages (participants' screens)")
    ap.add_argument("--poll-hz", type=float, default=10.0, help="how often each device is polled (Hz; the method's "
                                                               "rate_hz)")
    ap.add_argument("--read-ms", type=float, default=5.0, help="how often the store is read back (ms)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    import math

    for name, v, lo, hi in (("--seconds", args.seconds, 0.5, 3600), ("--rate", args.rate, 1, 1000),
                            ("--pages", args.pages, 1, 16), ("--poll-hz", args.poll_hz, 1, 1000),
                            ("--read-ms", args.read_ms, 1, 1000)):
        if not (math.isfinite(v) and lo <= v <= hi):
            sys.stderr.write(f"error: {name} {v} is outside [{lo}, {hi}]\n")
            return 2

    from softlab.hardware.clock import WallClock
    from softlab_plugins.sensors.touchscreen.browser import Browser, canvas_geometry, chromium_path
    from softlab_plugins.sensors.touchscreen.plugin import TouchscreenOptions
    from softlab_plugins.sensors.touchscreen.real import RealTouchscreen

    if not chromium_path():
        sys.stderr.write("error: chromium is not installed (Debian: apt-get install chromium)\n")
        return 2
    import tempfile

    import numpy as np

    clock = WallClock()
    devices = [RealTouchscreen(TouchscreenOptions(port=0, announce=False, screen_width_mm=71.5))
               for _ in range(args.pages)]
    rows = []
    tmp = tempfile.TemporaryDirectory(prefix="bench_ch5_capture_")
    store_path = Path(tmp.name) / "bench.sqlite"
    store = open_store(store_path, args.pages)
    reader = StoreReader(store_path, args.pages, args.read_ms / 1000.0)
    reader.start()
    try:
        with Browser() as browser:
            pages = []
            for d in devices:
                p = browser.new_page("phone")
                p.goto(d.url)
                d.present({"figure": "ciao"}, clock)
                p.wait(f"document.body.getAttribute('data-trial') === {json.dumps(d.shown)}")
                canvas_geometry(p)
                pages.append(p)
            script = FINGER.replace("%RATE%", repr(args.rate)).replace("%SECONDS%", repr(args.seconds))
            for p in pages:  # started one after the other: each page's own clock times its finger
                p.eval(script)
            got = [[] for _ in devices]
            arrival = [[] for _ in devices]
            handed = [[] for _ in devices]
            period = 1.0 / args.poll_hz
            nxt = time.monotonic()
            end = time.monotonic() + args.seconds + 30.0
            finished = [False] * len(pages)
            sent = [0] * len(pages)
            check = time.monotonic() + 1.0
            while time.monotonic() < end:
                for i, d in enumerate(devices):
                    rows_i = d.server.take()  # what RealTouchscreen.poll hands the method (before its clock shift)
                    now = time.monotonic()
                    for r in rows_i:
                        arrival[i].append(r["recv"] - r["t_mono"])
                        handed[i].append(now - r["t_mono"])
                    got[i].extend(rows_i)
                    if rows_i:  # recorded as the method's ctx.record has the engine write them
                        store.write({"type": "samples", "run": "bench", "index": i, "attempt": 0,
                                     "stream": "touch", "columns": COLUMNS,
                                     "data": np.array([[r["t_mono"], r["x"], r["y"], r["stroke"], r["pointer"],
                                                        r["pressure"], r["width"], r["height"]] for r in rows_i],
                                                      float)})
                if all(finished) and all(len(g) >= s for g, s in zip(got, sent)):
                    break
                nxt += period
                time.sleep(max(0.0, nxt - time.monotonic()))
                if not all(finished) and time.monotonic() >= check:  # the pages' counters, once a second
                    check = time.monotonic() + 1.0
                    state = [p.eval("window.__bench && [window.__bench.done, window.__bench.sent]") for p in pages]
                    finished = [bool(s and s[0]) for s in state]
                    sent = [int(s[1]) if s else 0 for s in state]
            store.flush()
            wait_until = time.monotonic() + 30.0
            while reader.rows != [len(g) for g in got] and time.monotonic() < wait_until and reader.is_alive():
                time.sleep(0.05)
            reader.stop.set()
            reader.join(30.0)
            if reader.error is not None:
                raise reader.error
            for i, (d, p) in enumerate(zip(devices, pages)):
                strokes = {r["stroke"] for r in got[i]}
                ts = [r["t_mono"] for r in got[i]]
                span = (ts[-1] - ts[0]) if len(ts) > 1 else float("nan")
                rows.append({"page": i + 1, "sent": sent[i], "stored": len(got[i]), "lost": sent[i] - len(got[i]),
                             "strokes": len(strokes), "rate_hz": (len(ts) - 1) / span if span > 0 else float("nan"),
                             "refused": d.server.refused, "in_order": all(a <= b for a, b in zip(ts, ts[1:])),
                             "arrival_p50_ms": 1e3 * pct(arrival[i], 50), "arrival_p99_ms": 1e3 * pct(arrival[i], 99),
                             "handed_p50_ms": 1e3 * pct(handed[i], 50), "handed_p99_ms": 1e3 * pct(handed[i], 99),
                             "in_store": reader.rows[i],
                             "stored_p50_ms": 1e3 * pct(reader.stored[i], 50),
                             "stored_p99_ms": 1e3 * pct(reader.stored[i], 99)})
                p.close()
    finally:
        reader.stop.set()
        for d in devices:
            d.close()
        store.close()
        tmp.cleanup()
    summary = {"pages": args.pages, "rate_hz": args.rate, "seconds": args.seconds, "poll_hz": args.poll_hz,
               "read_ms": args.read_ms, "sent": sum(r["sent"] for r in rows), "stored": sum(r["stored"] for r in rows),
               "in_store": sum(r["in_store"] for r in rows),
               "lost": sum(r["lost"] for r in rows) + sum(r["stored"] - r["in_store"] for r in rows), "rows": rows}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{args.pages} pages × {args.rate:g} Hz × {args.seconds:g} s, polled at {args.poll_hz:g} Hz "
              f"(period {1e3 / args.poll_hz:.0f} ms), the store read back every {args.read_ms:g} ms")
        print(f"{'page':>4} {'sent':>7} {'handed':>7} {'in store':>8} {'lost':>5} {'strokes':>7} {'rate Hz':>8} "
              f"{'refused':>7} {'order':>5}  touch→server p50/p99 ms   touch→method p50/p99 ms   "
              f"touch→store p50/p99 ms")
        for r in rows:
            print(f"{r['page']:>4} {r['sent']:>7} {r['stored']:>7} {r['in_store']:>8} {r['lost']:>5} "
                  f"{r['strokes']:>7} {r['rate_hz']:>8.1f} {r['refused']:>7} {'yes' if r['in_order'] else 'NO':>5}  "
                  f"{r['arrival_p50_ms']:>9.1f} / {r['arrival_p99_ms']:<9.1f}  "
                  f"{r['handed_p50_ms']:>9.1f} / {r['handed_p99_ms']:<9.1f}  "
                  f"{r['stored_p50_ms']:>9.1f} / {r['stored_p99_ms']:<9.1f}")
        print(f"all: {summary['sent']} sent, {summary['stored']} handed to the method, {summary['in_store']} "
              f"read back from the store, {summary['lost']} lost")
    return 0 if summary["lost"] == 0 and all(r["refused"] == 0 and r["in_order"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
