"""Benchmark: the ch. 2 guidance simulation (RBO Hand 2 in MuJoCo, dipole wrenches each step) against real time.

Run: ``python benchmarks/bench_ch2_guidance.py [--reps N]``. Prints, best of
N, the simulated and wall time of (a) the physics alone, the guided finger
stepped with its two magnets' wrenches recomputed before every 1 ms step,
beside the same scene with no magnets (the wrenches' cost, side by side);
and (b) whole trials of ``protocols/ch2_guidance.yaml`` (guidance with the
current on) through the engine, from the trial's recorded clock time. Ratios
above 1 are faster than real time.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def physics(reps: int, seconds: float = 3.0) -> None:
    import numpy as np

    from softlab_plugins.methods.magnetic_actuation.sim import Dipole, MagneticHandSim, SceneSpec

    def scene(magnets: bool) -> MagneticHandSim:
        dip = [Dipole("em", "index_seg5", (0, 0, -0.065436), site="index_tip"),
               Dipole("pm", "target", (-0.2, 0, -0.24))] if magnets else []
        return MagneticHandSim(SceneSpec(lateral_fingers=("index",), target=(0.14, 0.04, -0.05), dipoles=dip))

    print(f"(a) physics, {seconds:g} s simulated in 10 ms calls of 10 x 1 ms steps, best of {reps}")
    walls = {}
    for magnets in (False, True):
        best = np.inf
        for _ in range(reps):
            sim = scene(magnets)
            sim.set_pressure({"index": 10})
            t0 = time.perf_counter()
            for _ in range(int(seconds / 0.01)):
                sim.step(0.01)
            best = min(best, time.perf_counter() - t0)
        walls[magnets] = best
        label = "with the dipole wrenches" if magnets else "no magnets (mj_step1/2 only)"
        print(f"  {label:30s} wall {best * 1e3:7.1f} ms  {seconds / best:6.1f}x real time"
              f"  ({best / (seconds / 1e-3) * 1e6:5.1f} us per step)")
    print(f"  the wrenches cost {walls[True] / walls[False]:.2f}x the bare steps")


def trials(reps: int) -> None:
    from softlab.engine.campaign import apply_overrides
    from softlab.engine.runner import run_protocol
    from softlab.store.read import read_store

    text = apply_overrides((ROOT / "protocols/ch2_guidance.yaml").read_text(),
                           {"variables.scenario.levels": ["guidance"], "variables.current.levels": [0.41]})
    print(f"(b) guidance trials through the engine (settle 1.5 s + guided 3 s simulated), best of {reps}")
    best = None
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "g.yaml"
        p.write_text(text)
        for i in range(reps):
            t0 = time.perf_counter()
            run_id = run_protocol(p, store=Path(tmp) / "s.sqlite")
            wall = time.perf_counter() - t0
            with read_store(Path(tmp) / "s.sqlite") as r:
                row = r.trial_rows(run_id)[0]
            sim = float(row["t_stop"] - row["t_start"])
            if best is None or wall < best[0]:
                best = (wall, sim)
    wall, sim = best
    print(f"  one trial: sim {sim:.2f} s  wall {wall * 1e3:7.1f} ms (run start to end)  {sim / wall:5.1f}x real time")


def main(reps: int) -> None:
    physics(reps)
    trials(reps)


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=3, help="repetitions (the best is printed)")
    main(ap.parse_args().reps)
