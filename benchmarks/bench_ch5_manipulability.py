"""Benchmark: FingerPen J_eq (Eq. 5.1) plus the writing-plane ellipse, batched vs a per-posture loop.

Run: ``python benchmarks/bench_ch5_manipulability.py [--n 200000] [--loop 2000]``.
Measures, side by side in one run, postures per second of

- the per-posture loop (single-configuration numpy: full G̃, H, J̃, Eq. 5.1,
  section ellipse) — the baseline;
- the same loop over the lean algorithm of the fast batch, one posture per call;
- the vectorised numpy batch (lean FK, translation-only identity) — the default,
  in chunks of ``batch.CHUNK`` postures — and the same path as one broadcast;
- the generic numpy batch (full matrices, broadcast);
- the pytorch-kinematics batch (URDF, batched Jacobians; after one warm-up call),
  and the Jacobians alone on both paths (where the torch path's time goes);

and prints each rate, the ratios to the loop, and whether the goal
(≥ 100 000 postures/s on 2 cores) is met. Results of every path are checked
against the loop's on the postures the loop evaluated.
"""

from __future__ import annotations

import argparse
import sys
import timeit
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

GOAL = 100_000.0


def _best(fn, repeat: int = 3) -> float:
    """The fastest of ``repeat`` calls (s): the least disturbed by the rest of the machine."""
    return min(timeit.repeat(fn, number=1, repeat=repeat))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=200_000, help="postures in the batch")
    ap.add_argument("--loop", type=int, default=2_000, help="postures in the per-posture loop")
    ap.add_argument("--no-torch", action="store_true", help="skip the pytorch-kinematics path")
    args = ap.parse_args()

    from softlab_plugins.hands.human_hand import batch, manipulability as m
    from softlab_plugins.hands.human_hand.posture import fingerpen_jacobian, fingerpen_posture, writing_plane

    q0 = fingerpen_posture().q
    q, s = batch.sample_postures(args.n, q0, joint_sd=np.radians(3), scale_sd=0.08, seed=0, per_finger=True)
    P, _ = writing_plane(0.0)
    nl = min(args.loop, args.n)

    loop_out = np.empty((nl, 2))

    def loop():
        for i in range(nl):
            Jeq = fingerpen_jacobian(q[i], s[i])
            loop_out[i] = m.ellipse(m.plane_section(Jeq @ Jeq.T, P))["semi_axes"]

    t_loop = _best(loop, repeat=1)
    rates = {"per-posture loop (numpy, single)": nl / t_loop}

    lean_out = np.empty((nl, 2))

    def lean_loop():
        # the same lean algorithm as the fast batch, one posture at a time: separates
        # what vectorisation gains from what the lean FK gains
        for i in range(nl):
            lean_out[i] = batch.fingerpen_batch(q[i : i + 1], s[i : i + 1])["section_semi_axes"][0]

    t_lean = _best(lean_loop, repeat=1)
    rates["per-posture loop (lean FK)"] = nl / t_lean
    np.testing.assert_allclose(lean_out, loop_out, rtol=1e-9)

    res = {}
    jac = None
    gpu = False
    res["fast"] = batch.fingerpen_batch(q, s)  # warm-up, and the results to check
    t_fast = _best(lambda: batch.fingerpen_batch(q, s))
    rates["batch numpy (vectorised, lean FK)"] = args.n / t_fast

    chunk = batch.CHUNK
    batch.CHUNK = args.n  # the same path as one broadcast over the whole batch (chunks start above CHUNK)
    try:
        t_one = _best(lambda: batch.fingerpen_batch(q, s), repeat=2)
    finally:
        batch.CHUNK = chunk
    rates["batch numpy (one broadcast, no chunks)"] = args.n / t_one

    ng = min(args.n, 50_000)
    res["generic"] = batch.fingerpen_batch(q[:ng], s[:ng], method="generic")
    t_gen = _best(lambda: batch.fingerpen_batch(q[:ng], s[:ng], method="generic"), repeat=1)
    rates["batch numpy (generic G, H, J)"] = ng / t_gen

    if not args.no_torch:
        try:
            import torch  # noqa: F401

            nt = min(args.n, 100_000)
            res["torch"] = batch.fingerpen_batch_torch(q[:nt], s[:nt])  # warm-up builds the chains
            t_torch = _best(lambda: batch.fingerpen_batch_torch(q[:nt], s[:nt]), repeat=2)
            rates["batch pytorch-kinematics"] = nt / t_torch
            # the Jacobians alone, each path's own: where the torch path's time goes
            batch.contact_jacobians_torch(q[:nt])
            t_jt = _best(lambda: batch.contact_jacobians_torch(q[:nt]), repeat=2)
            t_jn = _best(lambda: batch.fingerpen_jeq_fast(q[:nt], s[:nt]), repeat=2)
            jac = (nt / t_jn, nt / t_jt)
            gpu = torch.cuda.is_available()
        except ImportError:
            pass

    for name, r in res.items():
        np.testing.assert_allclose(r["section_semi_axes"][:nl], loop_out, rtol=1e-6, err_msg=name)

    base = rates["per-posture loop (numpy, single)"]
    print(f"FingerPen J_eq + writing-plane section, batch of {args.n} postures (loop over {nl})")
    for name, r in rates.items():
        print(f"  {name:38s} {r:12,.0f} postures/s   x{r / base:8.1f} vs loop")
    fast = rates["batch numpy (vectorised, lean FK)"]
    one = rates["batch numpy (one broadcast, no chunks)"]
    print(f"chunks of {batch.CHUNK} vs one broadcast of {args.n}: x{fast / one:.1f}")
    if "batch pytorch-kinematics" in rates:
        tk = rates["batch pytorch-kinematics"]
        print(f"numpy default / pytorch-kinematics (CPU): x{fast / tk:.1f}; the Jacobians alone: numpy "
              f"{jac[0]:,.0f}/s, pytorch-kinematics {jac[1]:,.0f}/s (x{jac[0] / jac[1]:.1f})")
        print("CUDA GPU: " + ("present, the torch path still ran on the CPU (it builds its tensors there)" if gpu
                              else "none here: the torch path's speed on a GPU is not measured"))
    verdict = "met" if fast >= GOAL else "NOT met"
    print(f"goal >= {GOAL:,.0f} postures/s: {verdict} ({fast:,.0f}/s, ratio batch/loop {fast / base:.1f})")


if __name__ == "__main__":
    main()
