"""Benchmark: one protocol run headless from the command line, as a user types it: wall and CPU time.

    python benchmarks/bench_run_protocol.py PROTOCOL [PROTOCOL ...] [--runs 1]

Each run is ``softlab run PROTOCOL --headless --store TMP`` in a fresh
process (the interpreter that runs this script, so use the project's
``.venv/bin/python``) into a fresh temporary store. Prints, per protocol, the
wall time and the child process's CPU time (user + system) of every run, the
trials recorded and the wall time per trial, and the median over the runs.
The CPU figure depends far less on what else the machine runs than the wall
figure does; on a shared machine quote both.
"""

from __future__ import annotations

import argparse
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def one_run(protocol: Path, store: Path) -> tuple[float, float, int]:
    """(wall s, CPU s of the child, trials recorded) of one headless run."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "softlab", "run", str(protocol), "--headless", "--store", str(store)],
                         capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        sys.stderr.write(out.stderr[-3000:])
        raise SystemExit(f"softlab run {protocol} failed with exit code {out.returncode}")
    m = re.search(r"done: (\d+) trials recorded", out.stdout + out.stderr)
    trials = int(m.group(1)) if m else 0
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, trials


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("protocols", nargs="+", type=Path, help="protocol files (YAML)")
    ap.add_argument("--runs", type=int, default=1, help="runs per protocol (default 1)")
    a = ap.parse_args(argv)
    if a.runs < 1:
        ap.error("--runs must be at least 1")
    for protocol in a.protocols:
        if not protocol.is_file():
            ap.error(f"no protocol file {protocol}")
    tmp = Path(tempfile.mkdtemp(prefix="softlab-bench-run-"))
    try:
        for protocol in a.protocols:
            walls, cpus = [], []
            for k in range(a.runs):
                wall, cpu, trials = one_run(protocol.resolve(), tmp / f"run{k}.sqlite")
                walls.append(wall)
                cpus.append(cpu)
                per = f"{1e3 * wall / trials:.1f} ms wall per trial" if trials else "no trial count"
                print(f"softlab run {protocol} --headless: {trials} trials in {wall:.2f} s wall, {cpu:.2f} s CPU ({per})")
            if a.runs > 1:
                print(f"  median over {a.runs} runs: {statistics.median(walls):.2f} s wall, "
                      f"{statistics.median(cpus):.2f} s CPU (wall {min(walls):.2f}–{max(walls):.2f} s)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
