"""Benchmark: free-space closures simulated in MuJoCo against real time.

Run: ``python benchmarks/bench_ch1_closure_sim.py``. For every hand model and
closure, simulates the closure (recording the reference points at 100 Hz,
computing the CS) and prints simulated time, wall time and their ratio
(> 1: faster than real time); then the raw ``mj_step`` rate of each model.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    import mujoco

    from softlab_plugins.methods.closure_signature.simulate import closures, load_model, simulate_closure

    print("Free-space closure simulation (MuJoCo), sim-time / wall-time")
    for hand, side in (("pisa_iit_softhand", "right"), ("rbo_hand2", "right")):
        for name in closures(hand):
            best = None
            for _ in range(3):
                r = simulate_closure(hand, name, side)
                if best is None or r.wall_time < best.wall_time:
                    best = r
            print(f"  {hand:18s} {name:14s} sim {best.sim_time:5.2f} s  wall {best.wall_time * 1e3:7.1f} ms"
                  f"  ratio {best.sim_time / best.wall_time:6.1f}x real time  ({best.steps} steps, {len(best.t)} frames)")
    for hand in ("pisa_iit_softhand", "rbo_hand2"):
        m = load_model(hand)
        d = mujoco.MjData(m)
        d.ctrl[:] = 1.0
        n = 3000
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        dt = time.perf_counter() - t0
        print(f"  {hand:18s} mj_step {dt / n * 1e6:6.1f} us/step (timestep {m.opt.timestep * 1e3:.1f} ms:"
              f" {m.opt.timestep * n / dt:6.1f}x real time, {m.nv} dof)")


if __name__ == "__main__":
    import argparse

    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args()
    main()
