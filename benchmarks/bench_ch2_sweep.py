"""Benchmark: the ch. 2 design sweep as a campaign on the process pool and on a 2-worker Dask LocalCluster.

Run: ``python benchmarks/bench_ch2_sweep.py [--workers 2] [--samples 32]``.
The sweep of ``protocols/ch2_design_sweep.yaml`` (162 designs) is split into
one job per (current, turns) pair (6 jobs of 27 trials) and run, side by
side, by the campaign executors ``inprocess`` (the baseline: one after the
other), ``process`` (a spawn pool of N workers) and ``dask`` (a LocalCluster
of N single-threaded worker processes; the client writes the store). Each
line prints the wall time (executor start-up included, as a user sees it),
trials/s, and the ratio to ``inprocess``; the results of the three are
checked to be the same numbers.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(workers: int, samples: int) -> None:
    from softlab.engine.campaign import CampaignJob, run_campaign
    from softlab.store.read import read_store

    os.environ.pop("DASK_SCHEDULER_ADDRESS", None)
    proto = ROOT / "protocols/ch2_design_sweep.yaml"
    jobs = [CampaignJob(proto, seed=204, overrides={"variables.current.levels": [c], "variables.turns.levels": [n],
                                                    "method.options.samples": samples})
            for c in (0.1, 0.41, 1.0) for n in (600, 1200)]
    print(f"design sweep: {len(jobs)} jobs x 27 designs, {samples} Monte-Carlo draws each; {os.cpu_count()} CPUs")
    results, rates = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("inprocess", "process", "dask"):
            store = Path(tmp) / f"{name}.sqlite"
            t0 = time.perf_counter()
            ids = run_campaign(jobs, executor=name, max_workers=workers, store=store)
            wall = time.perf_counter() - t0
            with read_store(store) as r:
                frames = [r.trials(i) for i in ids]
            n = sum(len(f) for f in frames)
            results[name] = [f["m.p_success"].tolist() for f in frames]
            rates[name] = n / wall
            ratio = rates[name] / rates["inprocess"]
            label = name if name == "inprocess" else f"{name} ({workers} workers)"
            print(f"  {label:22s} {n:4d} trials in {wall:6.2f} s  {rates[name]:6.1f} trials/s  {ratio:4.2f}x inprocess")
    same = results["process"] == results["inprocess"] == results["dask"]
    print(f"  the same P(success) from all three: {'yes' if same else 'NO'}")
    print(f"  dask / process: {rates['dask'] / rates['process']:.2f}x")


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2, help="worker processes of the pool and of the cluster")
    ap.add_argument("--samples", type=int, default=32, help="Monte-Carlo draws per design")
    a = ap.parse_args()
    main(a.workers, a.samples)
