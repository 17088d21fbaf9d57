"""Benchmark: durable event documents through the whole engine against raw SQLite inserts of the same rows.

- softlab: a simulated run whose method calls ``ctx.event("reading", "",
  value=v)`` once per control-loop tick (``benchmarks/bench_engine_vs_bluesky.py``'s
  bench method): document, bus, store buffer, flusher, one events row each,
  and each trial's rows committed with its result under ``synchronous=FULL``
  (fsync) before the next trial starts. The whole run is timed.
- raw SQLite: the same rows (run, idx, attempt, t, wall, kind, message,
  JSON data) into a store file of the same schema and pragmas (WAL), built
  in a plain Python loop (``json.dumps`` of each row's data, the wall-clock
  string taken once per trial, the cheapest way), one ``executemany`` and
  one ``synchronous=FULL`` commit per trial with the trial's row: the same
  commit policy, nothing else.

Both run in one process, interleaved (raw, softlab, raw, softlab, ...), and
the script prints each side's median and range of rows/s and the median and
range of the per-pair ratio softlab ÷ raw (goal ≥ 50 %).
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_engine_vs_bluesky import BenchDetector, softlab_rate  # noqa: E402

GOAL = 0.50


def raw_rate(trials: int, ticks: int, path: Path) -> dict:
    """The same rows and commit policy with nothing but sqlite3 (softlab's schema and pragmas)."""
    from softlab.store.schema import connect
    from softlab.store.writer import wall_now

    det = BenchDetector()
    con = connect(str(path))
    run, dt, dumps = "raw", 1e-3, json.dumps
    t0 = time.perf_counter()
    con.execute("PRAGMA synchronous=FULL")
    con.execute("BEGIN IMMEDIATE")
    con.execute(
        "INSERT INTO runs(id, protocol_name, protocol_text, protocol_hash, versions, backend, seed, status, codes, "
        "wall_start, n_trials) VALUES (?,?,?,?,?,?,?,?,?,?,?)",
        (run, "bench", "", "", "{}", "sim", 0, "running", "{}", wall_now(), trials),
    )
    con.execute("COMMIT")
    con.execute("PRAGMA synchronous=NORMAL")
    for idx in range(trials):
        con.execute("INSERT INTO trials(run, idx, attempt, retry, status, t_start, wall_start) VALUES (?,?,?,?,?,?,?)",
                    (run, idx, 0, 0, "running", 0.0, wall_now()))
        wall = wall_now()
        rows = []
        append = rows.append
        for k in range(ticks):
            append((run, idx, 0, k * dt, wall, "reading", "", dumps({"value": det.poll()[0]["value"]})))
        con.execute("PRAGMA synchronous=FULL")
        con.execute("BEGIN IMMEDIATE")
        con.executemany(
            "INSERT INTO events(run, idx, attempt, t, wall, kind, message, data) VALUES (?,?,?,?,?,?,?,?)", rows)
        con.execute("UPDATE trials SET status='done', success=1, t_stop=?, wall_stop=? WHERE run=? AND idx=? "
                    "AND attempt=0", (ticks * dt, wall_now(), run, idx))
        con.execute("COMMIT")
        con.execute("PRAGMA synchronous=NORMAL")
    dt_s = time.perf_counter() - t0
    n = con.execute("SELECT COUNT(*) FROM events WHERE run=?", (run,)).fetchone()[0]
    con.close()
    return {"events": n, "seconds": dt_s, "rate": n / dt_s}


def spread(xs: list[float], fmt: str) -> str:
    return f"median {format(statistics.median(xs), fmt)} (range {format(min(xs), fmt)}–{format(max(xs), fmt)})"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=10, help="trials per run")
    ap.add_argument("--ticks", type=int, default=10000, help="event documents per trial")
    ap.add_argument("--reps", type=int, default=5, help="interleaved repetitions of each side")
    a = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="softlab-bench-"))
    raw, soft, ratios = [], [], []
    try:
        for sub in ("warm", *(f"soft-{rep}" for rep in range(a.reps))):
            (tmp / sub).mkdir()
        softlab_rate("events", 2, 1000, tmp / "warm")  # imports and caches out of the timing
        for rep in range(a.reps):
            r = raw_rate(a.trials, a.ticks, tmp / f"raw-{rep}.sqlite")
            s = softlab_rate("events", a.trials, a.ticks, tmp / f"soft-{rep}")
            assert r["events"] == s["events"] == a.trials * a.ticks, (r, s)
            raw.append(r["rate"])
            soft.append(s["rate"])
            ratios.append(s["rate"] / r["rate"])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"{a.reps} interleaved repetitions of {a.trials} trials × {a.ticks} rows, fsync per trial")
    print(f"raw SQLite (same rows, same commit policy): {spread(raw, ',.0f')} rows/s")
    print(f"softlab event documents (ctx.event per tick, whole engine): {spread(soft, ',.0f')} events/s")
    print(f"median per-event cost: raw {1e6 / statistics.median(raw):.2f} µs, softlab {1e6 / statistics.median(soft):.2f} µs")
    med = statistics.median(ratios)
    print(f"softlab / raw: {spread([100 * x for x in ratios], '.0f')} %  "
          f"(goal ≥ {100 * GOAL:.0f} %: {'met' if med >= GOAL else 'NOT met'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
