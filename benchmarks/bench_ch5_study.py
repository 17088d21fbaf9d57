"""Benchmark: the 25-participant virtual FingerPen study from start to `compare`.

Runs protocols/ch5_exp1_workspace.yaml and ch5_exp2_precision.yaml headless
(25 virtual participants each) into a fresh store, then compares every
metric as `softlab compare` does. Prints wall time, per-trial cost, and
side by side in the same run: the engine path's per-trial cost against the
pure writer + metrics path (`simulate_trial`, no engine, no store), and the
simulated session time against the wall time (how much faster than real
time the virtual study runs).

    python benchmarks/bench_ch5_study.py [--participants 25] [--json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def run(name: str, store: Path, n: int) -> tuple[str, float]:
    from softlab.cli.power import apply_overrides
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    path = ROOT / "protocols" / name
    data = apply_overrides(yaml.safe_load(path.read_text()), {"participants.count": n})
    t0 = time.perf_counter()
    handle = start_run(load_protocol(path, text=yaml.safe_dump(data, sort_keys=False)), store=store)
    status = handle.wait()
    assert status == "done", status
    return handle.run_id, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--participants", type=int, default=25)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    from softlab.analysis.stats import compare_trials
    from softlab.store.read import read_store
    from softlab_plugins.methods.fingerpen.writer import WriterModel, simulate_trial

    with tempfile.TemporaryDirectory() as tmp:
        store = Path(tmp) / "bench.sqlite"
        t_all = time.perf_counter()
        cpu0 = time.process_time()
        r1, w1 = run("ch5_exp1_workspace.yaml", store, args.participants)
        r2, w2 = run("ch5_exp2_precision.yaml", store, args.participants)
        t_cmp = time.perf_counter()
        reader = read_store(store)
        results = {}
        trials = 0
        virtual_s = 0.0
        for rid, metrics in ((r1, ("height", "width", "time")), (r2, ("mean_err", "max_err", "std_err", "time"))):
            df = reader.trials(rid)
            trials += len(df)
            virtual_s += float((df["t_stop"] - df["t_start"]).sum())
            for m in metrics:
                results[(rid, m)] = compare_trials(df, m, within="posture", levels=["fingerpen", "freefinger"])
        t_end = time.perf_counter()
        cpu = time.process_time() - cpu0
        wall = t_end - t_all
        # the same trials without engine and store: the writer and the metrics alone
        df2 = reader.trials(r2)
        model = WriterModel()
        sample = df2.head(200)
        t0 = time.perf_counter()
        for _, row in sample.iterrows():
            simulate_trial(model, int(row["seed"]) % 2**31, str(row["level.posture"]), str(row["level.figure"]),
                           trial_seed=int(row["seed"]))
        pure = (time.perf_counter() - t0) / len(sample)
    per_trial = (w1 + w2) / trials
    out = {
        "participants": args.participants, "trials": trials, "wall_s": wall, "run_s": w1 + w2,
        "compare_s": t_end - t_cmp, "cpu_s": cpu, "cpu_per_trial_ms": 1e3 * cpu / trials, "per_trial_ms": 1e3 * per_trial, "pure_per_trial_ms": 1e3 * pure,
        "engine_over_pure": per_trial / pure, "virtual_session_s": virtual_s, "virtual_over_wall": virtual_s / (w1 + w2),
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"virtual FingerPen study, {args.participants} participants: {trials} trials (Exp. 1 + Exp. 2)")
    print(f"  start to compare      {wall:8.2f} s wall  (runs {w1 + w2:.2f} s, compare of 7 metrics {t_end - t_cmp:.2f} s)")
    print(f"  per trial (engine)    {1e3 * per_trial:8.2f} ms wall, {1e3 * cpu / trials:.2f} ms CPU "
          "(the rest waits on the store's per-trial full sync and on other processes)")
    print(f"  per trial (pure)      {1e3 * pure:8.2f} ms  writer + metrics only")
    print(f"  ratio engine / pure   {per_trial / pure:8.2f}")
    print(f"  simulated trial time  {virtual_s:8.1f} s  = {virtual_s / (w1 + w2):.0f}x faster than real time")


if __name__ == "__main__":
    main()
