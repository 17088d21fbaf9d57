"""Soak benchmark: an hour of simulated trials through the real engine and store, watching for leaks.

Runs the ch. 4 characterization protocol (repetitions raised until the run's
simulated clock covers ``--sim-hours``) headless into a fresh SQLite store, in
this process, and samples after every trial: resident memory, open file
descriptors, threads, and the store's size on disk (with its WAL). It prints
the samples at each tenth of the run and the figures the docs quote:

- memory: the growth between the first and the last fifth of the run, in MB
  per 100 trials (flat: about 0; a leak grows with the trials);
- file descriptors and threads: the range over the run (flat: one value);
- store: bytes per simulated second in the first and the second half, and
  their ratio (linear in the data: about 1; the streams have fixed rates, so
  the data grow with the simulated time rather than the trial count).

Not a test (it takes minutes). Run:

    python benchmarks/bench_soak.py [--sim-hours 1] [--quick]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def store_bytes(path: Path) -> int:
    """Bytes the store's pages hold (WAL included, free pages not): the data, not the file's slack."""
    import sqlite3

    if not path.exists():
        return 0
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        size = con.execute("pragma page_size").fetchone()[0]
        pages = con.execute("pragma page_count").fetchone()[0] - con.execute("pragma freelist_count").fetchone()[0]
        return int(size * pages)
    finally:
        con.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sim-hours", type=float, default=1.0, help="simulated time to cover (h)")
    ap.add_argument("--quick", action="store_true", help="12 trials only (a smoke run of this script)")
    args = ap.parse_args()
    if not (args.sim_hours > 0 and args.sim_hours < 100):
        ap.error("--sim-hours must be a number in (0, 100)")

    import yaml

    from softlab.engine.runner import start_run
    from softlab.plugins import get_plugin_manager
    from softlab.protocol.loader import load_protocol

    src = yaml.safe_load((ROOT / "protocols" / "ch4_characterization.yaml").read_text())
    cells = 6  # 3 tasks x 2 controllers
    per_trial_s = 21.0  # rough simulated length of one trial, only to size the run; the clock decides
    reps = 2 if args.quick else max(1, int(round(args.sim_hours * 3600 / per_trial_s / cells)))
    src["name"] = "soak"
    src["rig"] = str(ROOT / "devices" / "rigs" / "ch4_sawyer_ft.yaml")
    src["phases"][0]["repetitions"] = reps
    samples: list[tuple] = []
    t0 = time.perf_counter()

    with tempfile.TemporaryDirectory() as tmp:
        proto = Path(tmp) / "soak.yaml"
        proto.write_text(yaml.safe_dump(src, sort_keys=False))
        store = Path(tmp) / "soak.sqlite"
        pm = get_plugin_manager()
        loaded = load_protocol(proto, pm=pm)

        def observe(d: dict) -> None:
            if d.get("type") == "trial-stop":
                samples.append((len(samples) + 1, d["t"], rss_mb(), open_fds(), threading.active_count(),
                                store_bytes(store), time.perf_counter() - t0))

        h = start_run(loaded, store=store, pm=pm, observers=[observe])
        status = h.wait(None)
        final_bytes = store_bytes(store)
    if status != "done" or len(samples) < 4:
        print(f"run ended {status} after {len(samples)} trials", file=sys.stderr)
        return 1

    n = len(samples)
    print(f"{n} trials, {samples[-1][1] / 3600:.2f} h simulated in {samples[-1][6]:.0f} s wall "
          f"({samples[-1][1] / samples[-1][6]:.1f}x real time)")
    print(f"{'trial':>6} {'sim h':>6} {'RSS MB':>7} {'fds':>4} {'threads':>7} {'store MB':>9}")
    for k in range(10):
        i = min(n - 1, round((k + 1) * n / 10) - 1)
        s = samples[i]
        print(f"{s[0]:>6} {s[1] / 3600:>6.2f} {s[2]:>7.1f} {s[3]:>4} {s[4]:>7} {s[5] / 1e6:>9.2f}")
    fifth = max(1, n // 5)
    first = sum(s[2] for s in samples[:fifth]) / fifth
    last = sum(s[2] for s in samples[-fifth:]) / fifth
    span = (samples[-fifth // 2 - 1][0] - samples[fifth // 2][0]) or 1
    print(f"memory: {last - first:+.1f} MB from the first to the last fifth "
          f"({(last - first) / span * 100:+.2f} MB per 100 trials)")
    fds = [s[3] for s in samples]
    thr = [s[4] for s in samples]
    print(f"file descriptors: {min(fds)}..{max(fds)}; threads: {min(thr)}..{max(thr)}")
    # the streams are recorded at fixed rates, so the data grow with the simulated time, not the trial
    # count (trials of the three tasks differ in length and run in blocks)
    half = n // 2
    t_half, t_end = samples[half - 1][1], samples[-1][1]
    b1 = samples[half - 1][5] / t_half
    b2 = (samples[-1][5] - samples[half - 1][5]) / (t_end - t_half)
    print(f"store: {b1 / 1e3:.1f} kB per simulated second in the first half, {b2 / 1e3:.1f} kB in the second "
          f"(ratio {b2 / b1:.2f}); {samples[half - 1][5] / half / 1e3:.0f} and "
          f"{(samples[-1][5] - samples[half - 1][5]) / (n - half) / 1e3:.0f} kB per trial; "
          f"{final_bytes / 1e6:.1f} MB at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
