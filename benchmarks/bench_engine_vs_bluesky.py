"""Benchmark: softlab against Bluesky, event documents on both sides, both durable, interleaved.

The unit is the same on both sides: one event document, made durable.

- softlab: a simulated run whose method calls ``ctx.event("reading", "",
  value=v)`` once per control-loop tick: the whole engine (document, bus,
  store buffer), one events row each in the SQLite store (WAL), each trial's
  rows committed with its result under ``synchronous=FULL`` (fsync) before
  the next trial starts. The whole run is timed.
- Bluesky: ``RunEngine(count([ophyd.sim.det], num=N))`` with a JSON-lines
  writer subscribed: every document (start, descriptor, each event, stop) is
  written and flushed as it comes, and the file is fsynced at the stop
  document. Timed around the RunEngine call, in its own interpreter.
- Bluesky twice: stock, and with its per-message stack capture disabled
  (``bluesky.utils.Plan.__init__`` records ``traceback.format_stack()`` for a
  "plan was never iterated" warning; the patched run skips only that, found
  by reading the installed version's source: when it is not there the
  script says so and runs stock only).

Throughput: events per second (median and range over ``--reps`` interleaved
repetitions: softlab, stock, patched, softlab, ...) and the per-repetition
ratios softlab ÷ Bluesky. Per trial: a trial of ``--trial-events`` events
forced to disk (softlab: a trial committed with fsync; Bluesky: one run of
that many events, fsynced at its stop), wall and CPU milliseconds each (CPU:
``time.process_time``, all threads of the process).

Bluesky is a benchmark-only dependency (softlab's ``bench`` extra, never
installed by ``scripts/setup.sh``): ``pip install -e ".[bench]"``, or an
interpreter of its own::

    python -m venv /path/to/bs && /path/to/bs/bin/pip install bluesky ophyd
    python benchmarks/bench_engine_vs_bluesky.py --bluesky-python /path/to/bs/bin/python
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

from softlab.api import Method, TrialResult
from softlab.hardware.interfaces import DevicePlugin
from softlab.hookspecs import hookimpl

BLUESKY = r"""
import json, os, sys, tempfile, time
mode, runs, num = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
import bluesky.utils
from bluesky import RunEngine
from bluesky.plans import count
from ophyd.sim import det

patched = None
if mode == "patched":
    import inspect
    Plan = getattr(bluesky.utils, "Plan", None)
    src = inspect.getsource(Plan.__init__) if Plan is not None else ""
    if "format_stack" in src:
        def __init__(self, f, *args, **kwargs):  # the same, without the stack capture for the warning
            self._iter = f(*args, **kwargs)
            self._stack = None
        Plan.__init__ = __init__
        patched = "bluesky.utils.Plan.__init__ without traceback.format_stack"
    else:
        print(json.dumps({"unsupported": "no traceback.format_stack in bluesky.utils.Plan.__init__"}))
        sys.exit(0)

out = open(os.path.join(tempfile.mkdtemp(prefix="bs-bench-"), "docs.jsonl"), "w")
seen = {"event": 0}
def writer(name, doc):  # a durable JSON-lines writer: every document flushed, fsync at stop
    out.write(json.dumps([name, doc], default=repr))
    out.write("\n")
    out.flush()
    if name == "event":
        seen["event"] += 1
    elif name == "stop":
        os.fsync(out.fileno())
RE = RunEngine({})
RE.subscribe(writer)
RE(count([det], num=20))  # warm-up
seen["event"] = 0
t0, c0 = time.perf_counter(), time.process_time()
for _ in range(runs):
    RE(count([det], num=num))
dt, dc = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"events": seen["event"], "runs": runs, "seconds": dt, "cpu": dc, "patched": patched,
                  "version": bluesky.__version__}))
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
    """One run of ``trials`` trials × ``ticks`` rows or events into a fresh store under tmp (a folder)."""
    from softlab.engine.runner import start_run
    from softlab.plugins import PluginManager
    from softlab.protocol.loader import load_protocol
    from softlab.store.read import read_store

    pm = PluginManager(load_entry_points=False)
    pm.add(_Plugin(), name="bench")
    store = tmp / f"bench-{mode}-{time.monotonic_ns()}.sqlite"
    loaded = load_protocol(None, pm=pm, text=PROTOCOL.format(ticks=ticks, mode=mode, trials=trials))
    t0, c0 = time.perf_counter(), time.process_time()
    h = start_run(loaded, store=store, pm=pm)
    status = h.wait()
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    assert status == "done", h.reason
    with read_store(store) as r:  # count what is really in the file
        if mode == "rows":
            n = len(r.stream(h.run_id, "det"))
        else:
            n = len(r.events(h.run_id, kind="reading"))
    return {"events": n, "seconds": dt, "cpu": dc, "rate": n / dt, "trials": trials}


def bluesky_rate(python: str, mode: str, runs: int, num: int) -> dict | None:
    """``runs`` RunEngine counts of ``num`` events each, durable JSON lines, in a fresh interpreter."""
    out = subprocess.run([python, "-c", BLUESKY, mode, str(runs), str(num)], capture_output=True, text=True,
                         timeout=900)
    if out.returncode != 0:
        sys.stderr.write(out.stderr[-2000:])
        return None
    d = json.loads(out.stdout.strip().splitlines()[-1])
    if "unsupported" in d:
        return d
    d["rate"] = d["events"] / d["seconds"]
    return d


def spread(xs: list[float], fmt: str) -> str:
    return f"median {format(statistics.median(xs), fmt)} (range {format(min(xs), fmt)}–{format(max(xs), fmt)})"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bluesky-python", default=os.environ.get("BLUESKY_PYTHON"),
                    help="interpreter that has bluesky and ophyd installed (default: this one, if it has them)")
    ap.add_argument("--reps", type=int, default=3, help="interleaved repetitions of each side")
    ap.add_argument("--trials", type=int, default=10, help="trials per softlab run (throughput)")
    ap.add_argument("--ticks", type=int, default=10000, help="events per softlab trial (throughput)")
    ap.add_argument("--bluesky-events", type=int, default=2000, help="events per Bluesky count (throughput)")
    ap.add_argument("--trial-events", type=int, default=10, help="events in one trial / one Bluesky run (per trial)")
    ap.add_argument("--per-trial", type=int, default=50, help="trials (softlab) and runs (Bluesky) per-trial timing")
    a = ap.parse_args(argv)
    python = a.bluesky_python
    if python is None:
        try:
            import bluesky  # noqa: F401
            import ophyd  # noqa: F401

            python = sys.executable
        except ImportError:
            python = None
    sides = ["softlab"] + (["stock", "patched"] if python else [])
    thr: dict[str, list[dict]] = {k: [] for k in sides}
    per: dict[str, list[dict]] = {k: [] for k in sides}
    tmp = Path(tempfile.mkdtemp(prefix="softlab-bench-"))
    try:
        softlab_rate("events", 2, 500, tmp)  # imports and caches out of the timing
        for _ in range(a.reps):  # interleaved: softlab, stock, patched, softlab, ... so drift hits all alike
            for side in sides:
                if side == "softlab":
                    thr[side].append(softlab_rate("events", a.trials, a.ticks, tmp))
                    per[side].append(softlab_rate("events", a.per_trial, a.trial_events, tmp))
                    continue
                big = bluesky_rate(python, side, 1, a.bluesky_events)
                small = bluesky_rate(python, side, a.per_trial, a.trial_events)
                if big is None or small is None:
                    print("Bluesky half failed (see stderr)")
                    return 1
                if "unsupported" in big:
                    print(f"Bluesky patched run skipped: {big['unsupported']}")
                    sides.remove(side)
                    break
                thr[side].append(big)
                per[side].append(small)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    version = thr["stock"][0]["version"] if "stock" in thr and thr["stock"] else None
    print(f"unit: one event document made durable; {a.reps} interleaved repetitions, median (range)")
    print("softlab: ctx.event per control-loop tick through the whole engine into the SQLite store (WAL), "
          "each trial committed with fsync (synchronous=FULL) before the next")
    if python:
        print(f"bluesky {version}: RunEngine(count([ophyd.sim.det])) with a JSON-lines writer that flushes every "
              "document and fsyncs at stop; 'patched' = Plan.__init__ without traceback.format_stack")
    else:
        print("Bluesky half skipped: pass --bluesky-python PATH (an interpreter with `pip install bluesky ophyd`)")
    labels = {"softlab": "softlab event documents", "stock": "bluesky, stock", "patched": "bluesky, no stack capture"}
    print("throughput:")
    for side in sides:
        rates = [d["rate"] for d in thr[side]]
        print(f"  {labels[side]:<28} {spread(rates, ',.0f')} events/s "
              f"({1e6 / statistics.median(rates):.1f} µs/event)")
    for side in sides[1:]:
        ratios = [s["rate"] / b["rate"] for s, b in zip(thr["softlab"], thr[side])]
        print(f"  {'softlab / ' + labels[side]:<38} {spread(ratios, '.1f')}×")
    print(f"per trial ({a.trial_events} events, forced to disk; {a.per_trial} trials or runs per measurement):")
    for side in sides:
        n = a.per_trial
        wall = [1e3 * d["seconds"] / n for d in per[side]]
        cpu = [1e3 * d["cpu"] / n for d in per[side]]
        unit = "trial" if side == "softlab" else "run"
        print(f"  {labels[side]:<28} wall {spread(wall, '.2f')} ms, CPU {spread(cpu, '.2f')} ms per {unit}")
    for side in sides[1:]:
        ratios = [b["cpu"] / s["cpu"] for s, b in zip(per["softlab"], per[side])]
        print(f"  CPU per trial, {labels[side]} / softlab: {spread(ratios, '.1f')}×")
    return 0


if __name__ == "__main__":
    sys.exit(main())
