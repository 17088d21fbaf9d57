"""Benchmark: four capture pages at 120 Hz each, none of their samples lost; latency from a touch to the run.

Four touchscreen devices (``--backend real``: four capture servers, as four
participants' phones would need) each get one page in one headless Chromium
(Debian's package). A synthetic finger in each page dispatches Pointer
Events at ``--rate`` Hz for ``--seconds`` (circles on the canvas, a lift
every two seconds), through the page's own capture, batching and
WebSocket code; the benchmark polls each device at the method's rate, as
the ``fingerpen_study`` method does, and counts.

Printed, side by side for every page: samples the page made and samples the
device handed over (none lost: equal counts, sequence unbroken), the rate
achieved, refused messages; and two latencies from the touch (the event's
own timestamp, put on the run's clock by the clock probes) measured for the
same samples: to their arrival at the server, and to the poll that hands
them to the method (which records them at once: ``ctx.record``), with the
poll's period beside it. The store then commits them within its flush
interval (half a second, softlab.store), not measured here.

    python benchmarks/bench_ch5_capture.py [--seconds 60] [--rate 120] [--pages 4] [--poll-hz 10] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="how long each finger moves (s; default the minute)")
    ap.add_argument("--rate", type=float, default=120.0, help="touch events per second per page (Hz)")
    ap.add_argument("--pages", type=int, default=4, help="pages (participants' screens)")
    ap.add_argument("--poll-hz", type=float, default=10.0, help="how often each device is polled (Hz; the method's "
                                                               "rate_hz)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    import math

    for name, v, lo, hi in (("--seconds", args.seconds, 0.5, 3600), ("--rate", args.rate, 1, 1000),
                            ("--pages", args.pages, 1, 16), ("--poll-hz", args.poll_hz, 1, 1000)):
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
    clock = WallClock()
    devices = [RealTouchscreen(TouchscreenOptions(port=0, announce=False)) for _ in range(args.pages)]
    rows = []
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
                if all(finished) and all(len(g) >= s for g, s in zip(got, sent)):
                    break
                nxt += period
                time.sleep(max(0.0, nxt - time.monotonic()))
                if not all(finished) and time.monotonic() >= check:  # the pages' counters, once a second
                    check = time.monotonic() + 1.0
                    state = [p.eval("window.__bench && [window.__bench.done, window.__bench.sent]") for p in pages]
                    finished = [bool(s and s[0]) for s in state]
                    sent = [int(s[1]) if s else 0 for s in state]
            for i, (d, p) in enumerate(zip(devices, pages)):
                strokes = {r["stroke"] for r in got[i]}
                ts = [r["t_mono"] for r in got[i]]
                span = (ts[-1] - ts[0]) if len(ts) > 1 else float("nan")
                rows.append({"page": i + 1, "sent": sent[i], "stored": len(got[i]), "lost": sent[i] - len(got[i]),
                             "strokes": len(strokes), "rate_hz": (len(ts) - 1) / span if span > 0 else float("nan"),
                             "refused": d.server.refused, "in_order": all(a <= b for a, b in zip(ts, ts[1:])),
                             "arrival_p50_ms": 1e3 * pct(arrival[i], 50), "arrival_p99_ms": 1e3 * pct(arrival[i], 99),
                             "handed_p50_ms": 1e3 * pct(handed[i], 50), "handed_p99_ms": 1e3 * pct(handed[i], 99)})
                p.close()
    finally:
        for d in devices:
            d.close()
    summary = {"pages": args.pages, "rate_hz": args.rate, "seconds": args.seconds, "poll_hz": args.poll_hz,
               "sent": sum(r["sent"] for r in rows), "stored": sum(r["stored"] for r in rows),
               "lost": sum(r["lost"] for r in rows), "rows": rows}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{args.pages} pages × {args.rate:g} Hz × {args.seconds:g} s, polled at {args.poll_hz:g} Hz "
              f"(period {1e3 / args.poll_hz:.0f} ms)")
        print(f"{'page':>4} {'sent':>7} {'stored':>7} {'lost':>5} {'strokes':>7} {'rate Hz':>8} {'refused':>7} "
              f"{'order':>5}  touch→server p50/p99 ms   touch→method p50/p99 ms")
        for r in rows:
            print(f"{r['page']:>4} {r['sent']:>7} {r['stored']:>7} {r['lost']:>5} {r['strokes']:>7} "
                  f"{r['rate_hz']:>8.1f} {r['refused']:>7} {'yes' if r['in_order'] else 'NO':>5}  "
                  f"{r['arrival_p50_ms']:>9.1f} / {r['arrival_p99_ms']:<9.1f}  "
                  f"{r['handed_p50_ms']:>9.1f} / {r['handed_p99_ms']:<9.1f}")
        print(f"all: {summary['sent']} sent, {summary['stored']} stored, {summary['lost']} lost")
    return 0 if summary["lost"] == 0 and all(r["refused"] == 0 and r["in_order"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
