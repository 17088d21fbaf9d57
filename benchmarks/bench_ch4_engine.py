"""Benchmark: the ch. 4 characterization job through the engine and its store, batched cycles against one a call.

Runs ``softlab run protocols/ch4_characterization.yaml --headless`` (30
trials: 3 tasks x SP/EP x 5, the cooperative_transport method on the sim rig,
every stream written to a fresh store in a temporary folder) as a separate
process, with the trial's cycles batched in C (``SOFTLAB_CH4_BATCH=1``, the
default) and one cycle a Python call (``SOFTLAB_CH4_BATCH=0``), interleaved,
``--repeat`` times. It prints, for each, the wall time and the CPU time of the
run's process (user + system, from the children's resource usage: the figure
that depends least on what else the machine runs), the simulated seconds per
wall and per CPU second, the batched-to-per-cycle ratios, and whether both
runs stored the same trials (outcomes and metrics, compared exactly: the
batched trial is the per-cycle trial bit for bit). ``--fixed`` also runs the
same trials cut to 50 ms each (the process's start-up, the imports, each
trial's set-up, metrics and store) and prints the CPU per simulated 1 ms
cycle beyond that. Run:

    python benchmarks/bench_ch4_engine.py [--repeat N] [--protocol FILE] [--fixed]
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODES = {"batched": "1", "per-cycle": "0"}


def run_once(protocol: Path, mode: str, folder: Path) -> tuple[float, float, list, float]:
    """One headless run in a child process: (wall s, CPU s, the stored trials, simulated s)."""
    from softlab.store.read import read_store

    store = folder / f"{mode}-{time.monotonic_ns()}.sqlite"
    env = dict(os.environ, SOFTLAB_CH4_BATCH=MODES[mode], SOFTLAB_STORE=str(store))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "softlab", "run", str(protocol), "--headless", "--store", str(store)],
                          env=env, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"softlab run failed ({proc.returncode}): {proc.stderr.strip()[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    reader = read_store(store)
    rid = reader.runs()[0]["id"]
    trials = [(r["index"], r["attempt"], r["status"], r["outcome"], r["metrics"]) for r in reader.trial_rows(rid)]
    sim_s = sum(float(r[4].get("completion_time", 0.0)) for r in trials)
    ticks = [e["data"].get("ticks", 0) for e in reader.events(rid, kind="loop")]
    reader.close()
    return wall, cpu, trials, (sum(ticks) / 1000.0 if ticks else sim_s)


def short_protocol(protocol: Path, folder: Path) -> Path:
    """The same protocol with every trial cut to 50 ms (timeout_s), its rig by absolute path."""
    import yaml

    data = yaml.safe_load(protocol.read_text())
    rig = data.get("rig")
    named = ROOT / "devices" / "rigs" / f"{rig}.yaml"
    if isinstance(rig, str) and not rig.endswith((".yaml", ".yml")) and named.is_file():
        data["rig"] = str(named)
    data.setdefault("method", {}).setdefault("options", {})["timeout_s"] = 0.05
    out = folder / "short.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def _span(xs: list[float], fmt: str = "6.2f") -> str:
    return f"{statistics.median(xs):{fmt}} ({min(xs):{fmt}}-{max(xs):{fmt}})" if len(xs) > 1 else f"{xs[0]:{fmt}}"


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=1, help="interleaved repetitions of each mode (default 1)")
    ap.add_argument("--protocol", type=Path, default=ROOT / "protocols" / "ch4_characterization.yaml",
                    help="the protocol to run (default protocols/ch4_characterization.yaml)")
    ap.add_argument("--fixed", action="store_true", help="also time the same trials cut to 50 ms (fixed costs)")
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error("--repeat must be at least 1")
    wall: dict = {m: [] for m in MODES}
    cpu: dict = {m: [] for m in MODES}
    stored: dict = {}
    sim_s = short_s = 0.0
    fixed: dict = {m: [] for m in MODES}
    with tempfile.TemporaryDirectory() as tmp:
        short = short_protocol(args.protocol, Path(tmp)) if args.fixed else None
        for _ in range(args.repeat):
            for mode in MODES:
                w, c, trials, sim_s = run_once(args.protocol, mode, Path(tmp))
                wall[mode].append(w)
                cpu[mode].append(c)
                stored.setdefault(mode, trials)
                if short is not None:
                    _, c, _, short_s = run_once(short, mode, Path(tmp))
                    fixed[mode].append(c)
    n = len(stored["batched"])
    print(f"softlab run {args.protocol.name} --headless: {n} trials, {sim_s:.1f} s simulated, into a fresh store; "
          f"median (range) of {args.repeat} interleaved run(s) per mode, the whole process (start-up included)")
    for mode in MODES:
        print(f"  {mode:9s}: {_span(wall[mode])} s wall, {_span(cpu[mode])} s CPU; "
              f"{_span([sim_s / w for w in wall[mode]], '6.1f')}x real time by the wall clock, "
              f"{_span([sim_s / c for c in cpu[mode]], '6.1f')}x by CPU time")
    if args.fixed:
        for mode in MODES:
            per = [(c - f) / ((sim_s - short_s) * 1000.0) * 1e6 for c, f in zip(cpu[mode], fixed[mode])]
            print(f"  {mode:9s}: the same trials cut to 50 ms ({short_s:.2f} s simulated) take {_span(fixed[mode])} s "
                  f"CPU; beyond that {_span(per, '5.1f')} us CPU per simulated 1 ms cycle")
    ratio_cpu = [p / b for p, b in zip(cpu["per-cycle"], cpu["batched"])]
    ratio_wall = [p / b for p, b in zip(wall["per-cycle"], wall["batched"])]
    same = stored["batched"] == stored["per-cycle"]
    print(f"  batched / per-cycle: {_span(ratio_cpu, '4.2f')}x faster by CPU time, {_span(ratio_wall, '4.2f')}x by the "
          f"wall clock; same trials (outcomes, metrics): {'yes' if same else 'NO'}; load average now "
          f"{os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
