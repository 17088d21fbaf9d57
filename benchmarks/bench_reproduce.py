"""``softlab reproduce thesis``: the whole thesis (every built chapter) against the 10-minute goal, and its reuse.

Three measurements, each a ``softlab reproduce thesis`` subprocess into a
fresh store in a scratch folder, side by side:

- the executor asked for (``--executor``, default ``process``, ``--workers``
  default 2: the goal's 2 cores), from nothing: the wall seconds and their
  ratio to the goal (600 s; below 1 meets it);
- the same command again: every run reused, only the report is written
  (the ratio of its cost to the first);
- with ``--serial``, the ``inprocess`` executor from nothing as well (one run
  after the other), and the speed-up of the pool over it.

``--quick`` measures the chapters' reduced protocols instead (what the suite
exercises), ``--chapters`` a subset. It prints each chapter's verdict counts.

    python benchmarks/bench_reproduce.py                    # the goal: all built chapters, 2 workers
    python benchmarks/bench_reproduce.py --quick --serial   # the reduced protocols, pool against serial
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOAL_S = 600.0


def reproduce(folder: Path, executor: str, workers: int, quick: bool, chapters: str | None) -> tuple[float, int, dict]:
    """One ``softlab reproduce thesis`` into ``folder``: (wall s, exit code, reproduce.json)."""
    cmd = [sys.executable, "-m", "softlab", "reproduce", "thesis", "--store", str(folder / "s.sqlite"),
           "--out", str(folder / "out"), "--executor", executor, "--workers", str(workers),
           "--protocols", str(ROOT / "protocols")]
    if quick:
        cmd.append("--quick")
    if chapters:
        cmd += ["--chapters", chapters]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=folder)
    wall = time.perf_counter() - t0
    if p.returncode not in (0, 1):
        sys.exit(f"softlab reproduce failed ({p.returncode}):\n{p.stderr[-3000:]}")
    doc = json.loads((folder / "out" / "reproduce.json").read_text())
    return wall, p.returncode, doc


def verdicts(doc: dict) -> str:
    lines = []
    for ch in sorted({r["chapter"] for r in doc["rows"]}):
        c = Counter(r["verdict"] for r in doc["rows"] if r["chapter"] == ch)
        lines.append(f"  ch{ch}: " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))
    runs = Counter(o["how"] for o in doc["runs"])
    lines.append("  protocols: " + ", ".join(f"{k} {v}" for k, v in sorted(runs.items())))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--executor", default="process", help="executor of the measured run (default process)")
    ap.add_argument("--workers", type=int, default=2, help="parallel runs (default 2: the goal's 2 cores)")
    ap.add_argument("--quick", action="store_true", help="the chapters' reduced protocols")
    ap.add_argument("--chapters", default=None, help="a subset, e.g. 2,5 (default: every chapter)")
    ap.add_argument("--serial", action="store_true", help="also run the inprocess executor, for the speed-up")
    a = ap.parse_args(argv)
    what = "reduced protocols (--quick)" if a.quick else "full protocols"
    with tempfile.TemporaryDirectory(prefix="bench-reproduce-") as d:
        first = Path(d) / "pool"
        first.mkdir()
        wall, code, doc = reproduce(first, a.executor, a.workers, a.quick, a.chapters)
        again, _, _ = reproduce(first, a.executor, a.workers, a.quick, a.chapters)
        print(f"softlab reproduce thesis, {what}, chapters {a.chapters or 'all'}, executor {a.executor} "
              f"x{a.workers} (exit {code}):")
        print(verdicts(doc))
        print(f"  from nothing: {wall:7.1f} s   ratio to the {GOAL_S:.0f} s goal: {wall / GOAL_S:.2f}"
              f" ({'met' if wall <= GOAL_S else 'missed'})")
        print(f"  again (all reused, report only): {again:7.1f} s   ratio to the first: {again / wall:.3f}")
        if a.serial:
            serial = Path(d) / "serial"
            serial.mkdir()
            s_wall, _, _ = reproduce(serial, "inprocess", 1, a.quick, a.chapters)
            print(f"  inprocess (serial) from nothing: {s_wall:7.1f} s   {a.executor} x{a.workers} speed-up: "
                  f"{s_wall / wall:.2f}")


if __name__ == "__main__":
    main()
