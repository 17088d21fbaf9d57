"""What the live monitor costs the engine: documents per second headless vs with the monitor attached.

Runs the same protocol (the TUI tests' fake method: four states per trial, a 1 kHz force stream recorded
one row per tick, so about 4 documents per simulated millisecond) on the real engine and store, alternately
without and with the monitor (a headless Textual app at 80×24 subscribed to the bus, drawing as it would on
a terminal), several repetitions, side by side in one run. The rate is the engine's: documents on the bus
from run-start to run-stop, divided by the wall time between them, measured by a trivial counting
subscriber present in both cases. The steady-state rate starts when the app is up (its start-up, a
one-off, is reported separately). A shared machine's load makes single rates noisy, so each pair runs
back to back and the median of the pairs' ratios is the figure; the process CPU time per document (all
threads), which load changes far less, is printed beside it. Goal: the monitor costs under 10 %.

    python benchmarks/bench_monitor.py [--reps 3] [--trials-per-cell 2] [--ticks 500]
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "tui"))  # the fake plugin shared with the TUI tests
sys.path.insert(0, str(REPO))

FINAL = ("done", "stopped", "aborted", "failed")


class Counter:
    """Counts bus documents and notes the wall time of the first and the last."""

    def __init__(self) -> None:
        self.n = 0
        self.t0 = None
        self.t1 = None
        self.mark_n = None  # count and time when the monitor was up (steady state from there)
        self.mark_t = None
        self.mark_cpu = None
        self.cpu0 = self.cpu1 = None
        self.engine_ident = None
        self.threads0 = self.threads1 = None
        self.redraws = 0

    def __call__(self, doc: dict) -> None:
        now = time.perf_counter()
        if self.t0 is None:
            self.t0 = now
            self.cpu0 = time.process_time()
        if self.engine_ident is None and doc["type"] == "trial-start":
            # run-start is published on the caller's thread; trials on the engine's
            self.engine_ident = threading.get_ident()
            if self.mark_n is None:
                self.threads0 = self._threads()
        self.t1 = now
        self.n += 1
        if doc["type"] == "run-stop":
            self.cpu1 = time.process_time()
            self.threads1 = self._threads()

    def _threads(self) -> tuple[float, float] | None:
        """CPU seconds of the engine's thread and of the main (UI) thread, where the OS says (Linux)."""
        if self.engine_ident is None:
            return None
        try:
            return tuple(time.clock_gettime(time.pthread_getcpuclockid(i))
                         for i in (self.engine_ident, threading.main_thread().ident))
        except (AttributeError, OSError):
            return None

    def mark(self) -> None:
        self.mark_n, self.mark_t = self.n, time.perf_counter()
        self.mark_cpu = time.process_time()
        self.threads0 = self._threads()

    def thread_cpu_per_doc(self) -> tuple[float, float] | None:
        """(engine thread, main thread) CPU seconds per document from the mark (or the first document)."""
        if not self.threads0 or not self.threads1:
            return None
        n = self.n - (self.mark_n or 0)
        return tuple((b - a) / n for a, b in zip(self.threads0, self.threads1))

    @property
    def cpu_per_doc(self) -> float:
        """Process CPU seconds (every thread: engine, store flusher, UI) per document, from the mark on."""
        if self.mark_n is None:
            return (self.cpu1 - self.cpu0) / self.n
        return (self.cpu1 - self.mark_cpu) / max(1, self.n - self.mark_n)

    @property
    def rate(self) -> float:
        """Documents per second over the whole run."""
        return self.n / (self.t1 - self.t0)

    @property
    def steady_rate(self) -> float:
        """Documents per second from the mark (the monitor up and drawing) to the run's end."""
        if self.mark_n is None or self.mark_t is None or self.t1 <= self.mark_t:
            return self.rate
        return (self.n - self.mark_n) / (self.t1 - self.mark_t)


def _start(loaded, pm, store, counter):
    from softlab.engine.runner import start_run

    return start_run(loaded, store=store, pm=pm, headless=True, observers=[counter])


def run_headless(loaded, pm, store) -> Counter:
    counter = Counter()
    handle = _start(loaded, pm, store, counter)
    assert handle.wait() == "done"
    return counter


def run_with_monitor(loaded, pm, store) -> Counter:
    from softlab.tui.app import SoftlabApp
    from softlab.tui.sources import LiveSource

    counter = Counter()
    handle = _start(loaded, pm, store, counter)
    # headless Textual at 80×24: the app does all its work (documents, model, widgets, compositor),
    # only the bytes to a terminal are left out; it leaves by itself once the run is over
    app = SoftlabApp(LiveSource(handle), participant_view=False, exit_on_finish=True)

    async def ready(pilot) -> None:  # Textual calls this once the app is up; the app then goes on by itself
        # steady state: past mounting, styling and the first full draws (a one-off at start-up)
        while app.redraws < 2 and handle.state not in FINAL:
            await pilot.pause(0.05)
        counter.mark()

    asyncio.run(app.run_async(headless=True, size=(80, 24), auto_pilot=ready))
    assert handle.wait() == "done"
    counter.redraws = app.redraws
    return counter


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=6)
    ap.add_argument("--trials-per-cell", type=int, default=12, help="repetitions per cell (4 cells: 2 participants × 2 levels)")
    ap.add_argument("--ticks", type=int, default=500, help="1 kHz control ticks per state (4 states per trial)")
    args = ap.parse_args()

    import softlab_plugins.criteria.plugin as criteria
    import tuifake
    from softlab.plugins import PluginManager, set_plugin_manager
    from softlab.protocol.loader import load_protocol

    pm = PluginManager(load_entry_points=False)
    pm.add(tuifake, name="tuifake")
    pm.add(criteria, name="criteria")
    set_plugin_manager(pm)
    tmp = Path(tempfile.mkdtemp(prefix="bench-monitor-"))
    path = tmp / "bench.yaml"
    path.write_text(tuifake.protocol_text(ticks=args.ticks, reps=args.trials_per_cell))
    loaded = load_protocol(path, pm=pm)

    run_headless(loaded, pm, tmp / "warm.sqlite")  # warm-up: imports, first store
    run_with_monitor(loaded, pm, tmp / "warm-m.sqlite")
    head, mon, ratios, whole, cpu, threads = [], [], [], [], [], []
    for rep in range(args.reps):
        # back to back, order alternating: a shared machine's load drifts within seconds, so each pair
        # is compared with itself and the median of the pairs' ratios is the figure
        if rep % 2 == 0:
            h = run_headless(loaded, pm, tmp / f"h{rep}.sqlite")
            m = run_with_monitor(loaded, pm, tmp / f"m{rep}.sqlite")
        else:
            m = run_with_monitor(loaded, pm, tmp / f"m{rep}.sqlite")
            h = run_headless(loaded, pm, tmp / f"h{rep}.sqlite")
        head.append(h.rate)
        mon.append(m.steady_rate)
        whole.append(m.rate / h.rate)
        ratios.append(m.steady_rate / h.rate)
        cpu.append(h.cpu_per_doc / m.cpu_per_doc)
        ht, mt = h.thread_cpu_per_doc(), m.thread_cpu_per_doc()
        if ht and mt:
            threads.append((ht[0], mt[0], mt[1]))
        print(f"rep {rep + 1}: headless {h.rate:8.0f} docs/s   with monitor {m.steady_rate:8.0f} docs/s "
              f"(steady; {m.rate:6.0f} whole run)   ratio {ratios[-1]:5.3f}   "
              f"CPU/doc ratio {cpu[-1]:5.3f}   monitor redraws {m.redraws / (m.t1 - m.t0):4.1f}/s")
    ratio = statistics.median(ratios)
    print(f"pair ratios: min {min(ratios):.3f}, max {max(ratios):.3f} (the spread is the shared machine's noise)")
    print(f"{h.n} documents per run ({args.ticks} ticks at 1 kHz × 4 states per trial, one row per document)")
    print(f"median: headless {statistics.median(head):.0f} docs/s, with monitor {statistics.median(mon):.0f} docs/s")
    print(f"CPU per document, headless / with monitor (median of pairs; less sensitive to load): "
          f"{statistics.median(cpu):.3f}")
    if threads:
        eh = statistics.median(t[0] for t in threads) * 1e6
        em = statistics.median(t[1] for t in threads) * 1e6
        ui = statistics.median(t[2] for t in threads) * 1e6
        print(f"CPU per document by thread (median): engine {eh:.1f} µs headless; with monitor engine {em:.1f} µs "
              f"+ UI thread {ui:.1f} µs -> {eh / (em + ui):.3f}")
    print(f"ratio over whole runs, app start-up included (median of pairs): {statistics.median(whole):.3f}")
    print(f"ratio with/without monitor, steady state (median of pairs): {ratio:.3f}  (cost {100 * (1 - ratio):.1f} %; "
          f"goal: under 10 %) -> {'met' if ratio >= 0.9 else 'NOT met'}")


if __name__ == "__main__":
    main()
