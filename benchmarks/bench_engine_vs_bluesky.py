"""Benchmark: softlab's cost per recorded event with durable SQLite recording, side by side with Bluesky.

What an "event" is here:

- softlab, "sample row": one row (t + one detector value) recorded by a
  method with ``ctx.record(stream, {...})`` once per control-loop tick, in a
  simulated run on the virtual clock; it goes through the engine (document,
  bus, store buffer), is flushed to the SQLite store (WAL) and is durable
  once its trial's result is committed with ``synchronous=FULL`` (fsync),
  which happens before the next trial starts. The time measured is the whole
  run: start to run-stop, every commit included.
- softlab, "event document": one ``ctx.event(...)`` per tick instead (an
  event document stored as one row of the events table), same durability.
- Bluesky: one Event document of ``RunEngine(count([det], num=N))`` with
  ``ophyd.sim.det``, timed around the RunEngine call, with one subscriber
  counting documents and no storage at all (Bluesky's own fastest case).

Bluesky is not a softlab dependency. Install it into a separate environment
and point the script at that interpreter::

    python -m venv /path/to/bs && /path/to/bs/bin/pip install bluesky ophyd
    python benchmarks/bench_engine_vs_bluesky.py --bluesky-python /path/to/bs/bin/python

The goal is softlab ≥ 20× Bluesky's events per second; the script prints the
measured ratios (softlab ÷ Bluesky) and whether the goal is met.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

from softlab.api import Method, TrialResult
from softlab.hardware.interfaces import DevicePlugin
from softlab.hookspecs import hookimpl

GOAL = 20.0

BLUESKY = r"""
import json, sys, time
from bluesky import RunEngine
from bluesky.plans import count
from ophyd.sim import det
n = int(sys.argv[1])
RE = RunEngine({})
seen = {"event": 0}
def cb(name, doc):
    if name == "event":
        seen["event"] += 1
RE.subscribe(cb)
RE(count([det], num=20))  # warm-up
seen["event"] = 0
t0 = time.perf_counter()
RE(count([det], num=n))
dt = time.perf_counter() - t0
print(json.dumps({"events": seen["event"], "seconds": dt}))
"""


class _Opts(BaseModel):
    model_config = ConfigDict(extra="forbid")


class BenchDetector:
    """A simulated detector: a value that changes every reading (like ophyd.sim.det)."""

    def __init__(self):
        self.k = 0

    def poll(self):
        self.k += 1
        return [{"t": 0.0, "value": float(self.k % 97)}]

    def safe_state(self):
        pass

    def close(self):
        pass


class BenchSensor(DevicePlugin):
    kind = "sensor"
    name = "bench_detector"
    summary = "benchmark detector"

    @classmethod
    def build(cls, options, backend, world, role):
        return BenchDetector()


class BenchMethod(Method):
    name = "bench_method"
    summary = "records one row (or one event) per tick"
    roles = {"det": "PointSource"}

    class Options(_Opts):
        ticks: int = Field(10000, description="ticks (events) per trial")
        mode: str = Field("rows", description="rows or events")

    def run_trial(self, ctx):
        det = ctx.devices["det"]
        o = ctx.options
        record, event = ctx.record, ctx.event

        if o.mode == "rows":
            def step(tick):
                record("det", {"value": det.poll()[0]["value"]})
        else:
            def step(tick):
                event("reading", "", value=det.poll()[0]["value"])

        ctx.control_loop(step, 1000.0, max_ticks=o.ticks)
        return TrialResult(success=True)


class _Plugin:
    @hookimpl
    def register_sensors(self, register):
        register(BenchSensor)

    @hookimpl
    def register_methods(self, register):
        register(BenchMethod)


PROTOCOL = """\
format: 1
name: bench
rig:
  devices:
    det: {{plugin: bench_detector}}
method: {{plugin: bench_method, options: {{ticks: {ticks}, mode: {mode}}}}}
phases:
  - name: main
    repetitions: {trials}
"""


def softlab_rate(mode: str, trials: int, ticks: int, tmp: Path) -> dict:
    from softlab.engine.runner import start_run
    from softlab.plugins import PluginManager
    from softlab.protocol.loader import load_protocol
    from softlab.store.read import read_store

    pm = PluginManager(load_entry_points=False)
    pm.add(_Plugin(), name="bench")
    store = tmp / f"bench-{mode}.sqlite"
    loaded = load_protocol(None, pm=pm, text=PROTOCOL.format(ticks=ticks, mode=mode, trials=trials))
    t0 = time.perf_counter()
    h = start_run(loaded, store=store, pm=pm)
    status = h.wait()
    dt = time.perf_counter() - t0
    assert status == "done", h.reason
    with read_store(store) as r:  # count what is really in the file
        if mode == "rows":
            n = len(r.stream(h.run_id, "det"))
        else:
            n = len(r.events(h.run_id, kind="reading"))
    return {"events": n, "seconds": dt, "rate": n / dt}


def bluesky_rate(python: str, n: int) -> dict | None:
    out = subprocess.run([python, "-c", BLUESKY, str(n)], capture_output=True, text=True, timeout=600)
    if out.returncode != 0:
        sys.stderr.write(out.stderr[-2000:])
        return None
    d = json.loads(out.stdout.strip().splitlines()[-1])
    d["rate"] = d["events"] / d["seconds"]
    return d


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bluesky-python", default=os.environ.get("BLUESKY_PYTHON"),
                    help="interpreter that has bluesky and ophyd installed")
    ap.add_argument("--trials", type=int, default=10, help="trials per softlab run")
    ap.add_argument("--ticks", type=int, default=10000, help="events per trial")
    ap.add_argument("--bluesky-events", type=int, default=3000, help="events in Bluesky's count")
    a = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="softlab-bench-"))
    try:
        rows = softlab_rate("rows", a.trials, a.ticks, tmp)
        events = softlab_rate("events", a.trials, a.ticks, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("event (softlab): one sample row recorded with ctx.record (or one event document with ctx.event) in a "
          "control-loop tick of a simulated run, written to the SQLite store (WAL) and fsynced with its trial's "
          "result (synchronous=FULL) before the next trial; the whole run is timed, every commit included")
    print("event (bluesky): one Event document of RunEngine(count([ophyd.sim.det])), no storage")
    print(f"softlab, sample rows (ctx.record per tick, durable in SQLite WAL): {rows['events']} in "
          f"{rows['seconds']:.3f} s = {rows['rate']:,.0f} events/s ({1e6 / rows['rate']:.1f} µs/event)")
    print(f"softlab, event documents (ctx.event per tick, durable in SQLite WAL): {events['events']} in "
          f"{events['seconds']:.3f} s = {events['rate']:,.0f} events/s ({1e6 / events['rate']:.1f} µs/event)")
    python = a.bluesky_python
    if python is None:
        try:
            import bluesky  # noqa: F401
            import ophyd  # noqa: F401

            python = sys.executable
        except ImportError:
            print("Bluesky half skipped: pass --bluesky-python PATH (an interpreter with `pip install bluesky "
                  "ophyd`)")
            return 0
    bs = bluesky_rate(python, a.bluesky_events)
    if bs is None:
        print("Bluesky half failed (see stderr)")
        return 1
    print(f"bluesky RunEngine count([ophyd.sim.det]), no storage: {bs['events']} in {bs['seconds']:.3f} s = "
          f"{bs['rate']:,.0f} events/s ({1e6 / bs['rate']:.1f} µs/event)")
    for label, d in (("sample rows", rows), ("event documents", events)):
        ratio = d["rate"] / bs["rate"]
        verdict = "met" if ratio >= GOAL else "NOT met"
        print(f"ratio softlab ({label}) / bluesky = {ratio:.1f}x  (goal {GOAL:.0f}x: {verdict})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
