"""One simulated ch. 1 heavy-wrap trial (thesis §1.3.2, MuJoCo) against real time, and where its time goes.

Runs ``--n`` single-trial runs of ``protocols/ch1_exp1_softhand.yaml`` (one
object, default the cuboid box) through the engine, each a run of its own in
a scratch store, and prints the simulated seconds (approach, descent,
closure, the 6 s lift), the wall seconds and their ratio, the real-time
factor (above 1: faster than real time). Beside it, the same trial's stages
timed inside one process (capture, plan, the rest) from the trial's own
record: the planner's share is what a faster physics could not remove.

    python benchmarks/bench_ch1_trial.py --n 3 [--object chips_can]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def trial_times(n: int, obj: str) -> list[tuple[float, float, float]]:
    """(simulated s, wall s, planner s) of ``n`` single-trial runs of Exp. 1 with ``obj``."""
    from softlab.engine.campaign import apply_overrides
    from softlab.engine.runner import run_protocol
    from softlab.store.read import read_store

    text = apply_overrides((ROOT / "protocols/ch1_exp1_softhand.yaml").read_text(),
                           {"phases.0.repetitions": 1, "variables.object.levels": [obj]})
    out = []
    for _ in range(n):
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "p.yaml"
            p.write_text(text)
            t0 = time.perf_counter()
            run_id = run_protocol(p, store=Path(d) / "s.sqlite")
            wall = time.perf_counter() - t0
            reader = read_store(Path(d) / "s.sqlite")
            row = reader.trial_rows(run_id)[0]
            plan_s = float(((row.get("data") or {}).get("grasp") or {}).get("info", {}).get("seconds") or 0.0)
            out.append((float(row["metrics"].get("sim_seconds", 0.0)), wall, plan_s))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=3, help="trials (each a run of its own)")
    ap.add_argument("--object", default="cuboid_box", help="the Table 1.1 object (snake_case)")
    a = ap.parse_args(argv)
    if a.n < 1:
        print("error: --n must be at least 1", file=sys.stderr)
        return 2
    from softlab_plugins.methods.closure_signature.library import OBJECTS

    if a.object not in OBJECTS:
        print(f"error: unknown object {a.object!r}; Table 1.1's are {', '.join(OBJECTS)}", file=sys.stderr)
        return 2
    times = trial_times(a.n, a.object)
    sim = statistics.median(s for s, _, _ in times)
    wall = statistics.median(w for _, w, _ in times)
    plan = statistics.median(p for _, _, p in times)
    print(f"heavy-wrap trial ({a.object}, right SoftHand), {a.n} runs: simulated {sim:.2f} s, wall {wall:.2f} s "
          f"(median; range {min(w for _, w, _ in times):.2f}-{max(w for _, w, _ in times):.2f} s, start-up "
          f"included), real-time factor {sim / wall:.2f}")
    print(f"  of the wall time: planner {plan:.2f} s ({plan / wall:.0%}), the rest (start-up, physics, "
          f"control, store) {wall - plan:.2f} s ({(wall - plan) / wall:.0%})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
