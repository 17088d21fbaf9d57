"""The whole ch. 1 tabletop suite (thesis §1.3: Exps. 1-3, 225 trials) through a campaign executor, timed.

The four protocols (``ch1_exp1_softhand``, ``ch1_exp2_rbo_cs_vs_s``,
``ch1_exp3_pinch_precision``, ``ch1_exp3_precision_iiwa``) are split into
one job per object (20 jobs, so that two workers stay busy to the end) and
run by the ``process`` executor (a spawn pool) with ``--workers`` workers
into one scratch store. Printed: the wall time against the goal of 10
minutes (their ratio), trials per second, and each protocol's table of
successes per object (the method's ``softlab show`` table), which
docs/ch1_tabletop.md quotes. ``--repetitions N`` runs N attempts per cell
instead of the protocols' own (the reduced suite); ``--keep DIR`` keeps the
store.

    python benchmarks/bench_ch1_suite.py --workers 2
    python benchmarks/bench_ch1_suite.py --workers 2 --repetitions 1
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROTOCOLS = ("ch1_exp1_softhand", "ch1_exp2_rbo_cs_vs_s", "ch1_exp3_pinch_precision", "ch1_exp3_precision_iiwa")
GOAL_S = 600.0


def jobs(repetitions: int | None, store: Path, protocols=PROTOCOLS) -> list:
    """One campaign job per protocol and object."""
    import yaml

    from softlab.engine.campaign import CampaignJob

    out = []
    for name in protocols:
        path = ROOT / "protocols" / f"{name}.yaml"
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
        for obj in data["variables"]["object"]["levels"]:
            over = {"variables.object.levels": [obj]}
            if repetitions is not None:
                over["phases.0.repetitions"] = repetitions
            out.append(CampaignJob(path, store=store, overrides=over, label=f"{name}:{obj}"))
    return out


def tables(store: Path, run_ids: list[str], labels: list[str]) -> dict[str, list[dict]]:
    """protocol -> the method's rows of grasps per object, over all its runs."""
    import pandas as pd

    from softlab.store.read import read_store
    from softlab_plugins.methods.tabletop_grasp.tables import TITLE, summarize

    reader = read_store(store)
    by: dict[str, list] = {}
    for run_id, label in zip(run_ids, labels):
        by.setdefault(label.split(":")[0], []).append(reader.trials(run_id))
    return {name: summarize(pd.concat(frames, ignore_index=True)) for name, frames in by.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2, help="worker processes")
    ap.add_argument("--repetitions", type=int, default=None, help="attempts per cell (default: the protocols')")
    ap.add_argument("--executor", default="process", help="campaign executor (process, thread, inprocess, dask)")
    ap.add_argument("--keep", default=None, help="keep the store in this directory")
    ap.add_argument("--protocols", default=",".join(PROTOCOLS), help="comma-separated subset of the four")
    a = ap.parse_args(argv)
    if a.workers < 1 or (a.repetitions is not None and a.repetitions < 1):
        print("error: --workers and --repetitions must be at least 1", file=sys.stderr)
        return 2
    chosen = [p.strip() for p in a.protocols.split(",") if p.strip()]
    bad = [p for p in chosen if p not in PROTOCOLS]
    if bad or not chosen:
        print(f"error: --protocols: unknown {', '.join(bad) or '(none given)'}; choose from {', '.join(PROTOCOLS)}",
              file=sys.stderr)
        return 2
    from softlab.engine.campaign import run_campaign

    with tempfile.TemporaryDirectory() as tmp:
        where = Path(a.keep) if a.keep else Path(tmp)
        where.mkdir(parents=True, exist_ok=True)
        store = where / "ch1_suite.sqlite"
        js = jobs(a.repetitions, store, chosen)

        def progress(done, total, job, outcome):
            print(f"  [{done}/{total}] {job.label}: {'ok' if isinstance(outcome, str) else outcome}",
                  file=sys.stderr, flush=True)

        t0 = time.perf_counter()
        run_ids = run_campaign(js, executor=a.executor, max_workers=a.workers, progress=progress, store=store)
        wall = time.perf_counter() - t0
        result = tables(store, run_ids, [j.label for j in js])
    n = sum(int(t["total"].split("/")[1]) for t in result.values())
    print(f"ch. 1 suite: {n} trials in {len(js)} jobs on {a.workers} {a.executor} worker(s): {wall:.0f} s wall "
          f"({wall / 60:.1f} min; goal {GOAL_S / 60:.0f} min: {wall / GOAL_S:.2f} of it), {n / wall:.2f} trials/s")
    from softlab_plugins.methods.tabletop_grasp.tables import TITLE

    for name, t in result.items():
        print(f"\n{name}: {t['total']} held during the lift")
        for row in t[TITLE]:
            labels = ", ".join(f"{k} {v}" for k, v in row.items()
                               if k not in ("object", "alignment", "closure", "successes", "rate") and v)
            cell = " ".join(str(row[k]) for k in ("object", "alignment", "closure") if k in row)
            print(f"  {cell:<32} {row['successes']:>6}   {labels}")
        for row in t.get("per alignment") or []:
            if len(t.get("per alignment")) > 1:
                print(f"  alignment {row['alignment']}: {row['successes']} ({row['rate']:.1%})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
