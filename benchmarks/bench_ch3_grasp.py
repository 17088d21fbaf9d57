"""A Mag-Gripper garment grasp trial (thesis §3.3, MuJoCo) against real time, and what the cloth costs.

Two measurements:

- one trial of ``protocols/ch3_garments.yaml`` (the T-shirt, the 1.8 cm
  plate: approach, descent to the FSR's contact, close, 20 cm lift) run
  through the engine, ``--n`` times: the simulated seconds, the wall
  seconds and their ratio (the real-time factor; above 1 is faster than
  real time);
- the world's physics step (2 ms: the mount, the magnet's pull, MuJoCo, the
  gripper's firmware logic) with a cloth of 3 × 3, 5 × 5 (the default) and
  7 × 7 vertices, in interleaved rounds, as µs per step and the ratios to 3 × 3.

    python benchmarks/bench_ch3_grasp.py --n 3
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def trial_times(n: int) -> list[tuple[float, float]]:
    """(simulated s, wall s) of ``n`` single-trial runs of the garment protocol (T-shirt)."""
    from softlab.engine.campaign import apply_overrides
    from softlab.engine.runner import run_protocol
    from softlab.store.read import read_store

    out = []
    text = apply_overrides((ROOT / "protocols/ch3_garments.yaml").read_text(),
                           {"phases.0.repetitions": 1, "variables.garment.levels": ["tshirt"]})
    for _ in range(n):
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "p.yaml"
            p.write_text(text)
            t0 = time.perf_counter()
            run_id = run_protocol(p, store=Path(d) / "s.sqlite")
            wall = time.perf_counter() - t0
            trials = read_store(Path(d) / "s.sqlite").trials(run_id)
            out.append((float(trials["m.sim_seconds"].iloc[0]), wall))
    return out


def step_costs(rounds: int, steps: int) -> dict[int, list[float]]:
    """µs per physics step of the world (magnet on, jaws open, face above the plate) per cloth size."""
    from softlab_plugins.grippers.mag_gripper.sim import SimMagGripper
    from softlab_plugins.methods.mag_gripper_grasp.world import TIMESTEP, MagGripperTableWorld, WorldOptions

    worlds = {}
    for n in (3, 5, 7):
        w = MagGripperTableWorld(WorldOptions(cloth_n=n))
        g = SimMagGripper()
        w.attach(g)
        g.pre_grasp(0, magnet=True)
        w.step(0.5)
        worlds[n] = w
    res: dict[int, list[float]] = {n: [] for n in worlds}
    for _ in range(rounds):
        for n, w in worlds.items():
            t0 = time.perf_counter()
            for _ in range(steps):
                w.step(TIMESTEP)
            res[n].append((time.perf_counter() - t0) / steps * 1e6)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=3, help="trials (each a run of its own)")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds of the step measurement")
    ap.add_argument("--steps", type=int, default=500, help="physics steps per round")
    a = ap.parse_args(argv)
    if a.n < 1 or a.rounds < 1 or a.steps < 1:
        print("error: --n, --rounds and --steps must be at least 1", file=sys.stderr)
        return 2
    times = trial_times(a.n)
    sim = statistics.median(s for s, _ in times)
    wall = statistics.median(w for _, w in times)
    print(f"grasp trial (T-shirt, 1.8 cm plate), {a.n} runs: simulated {sim:.2f} s, wall {wall:.2f} s "
          f"(median; range {min(w for _, w in times):.2f}-{max(w for _, w in times):.2f} s), "
          f"real-time factor {sim / wall:.2f}")
    costs = step_costs(a.rounds, a.steps)
    base = statistics.median(costs[3])
    for n, c in costs.items():
        m = statistics.median(c)
        print(f"physics step, cloth {n}x{n}: {m:.0f} us (range {min(c):.0f}-{max(c):.0f}), {m / base:.2f}x the 3x3")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
