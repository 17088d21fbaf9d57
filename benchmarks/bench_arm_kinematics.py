"""Benchmark: arm kinematics (softlab_plugins.arms.chain) — numpy FK vs pytorch-kinematics, single and batched; IK.

Run: ``python benchmarks/bench_arm_kinematics.py [--arm sawyer|lbr_iiwa14] [--n 1000] [--ik 200]``.
Measures, side by side in one run, on the same seeded random configurations:

- forward kinematics of one configuration: numpy (the 1 kHz path) and
  pytorch-kinematics called with a batch of one;
- forward kinematics of ``--n`` configurations: a numpy loop and one
  pytorch-kinematics batch (after a warm-up call that builds the chain);
- the geometric Jacobian of one configuration (numpy);
- IK: warm-started (the target 1 cm from the seed, what each sample of a
  straight-line check costs) and cold (a random configuration's pose from
  home, with the restarts) and at 95 % of the reach bound (mostly no
  solution: what a refused pose costs), median and mean, and the share solved;
  the cold and the refused cases also without the IK's stall rule;

and prints each cost per configuration and the ratios to numpy single. The
numpy and torch results are checked against each other (1e-6 m) first.
"""

from __future__ import annotations

import argparse
import sys
import time
import timeit
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402


def _best(fn, repeat: int = 3) -> float:
    """The fastest of ``repeat`` calls (s): the least disturbed by the rest of the machine."""
    return min(timeit.repeat(fn, number=1, repeat=repeat))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--arm", default="sawyer", choices=["sawyer", "lbr_iiwa14"])
    ap.add_argument("--n", type=int, default=1000, help="configurations in the batch")
    ap.add_argument("--ik", type=int, default=200, help="IK targets (warm and cold each)")
    args = ap.parse_args()

    import torch

    from softlab_plugins.arms.chain import Chain, _torch_chain, load_spec, transform, urdf_text

    torch.set_num_threads(1)  # a 2-core machine shared with the run: one thread, as a worker would have
    chain = Chain(load_spec(args.arm))
    rng = np.random.default_rng(0)
    Q = rng.uniform(chain.lower, chain.upper, (args.n, chain.n))
    tc = _torch_chain(urdf_text(chain.spec), chain.spec.flange_link)
    Qt = torch.as_tensor(Q)
    tc.forward_kinematics(Qt[:1])  # warm-up

    np_all = np.array([chain.fk(q) for q in Q])
    pk_all = tc.forward_kinematics(Qt).get_matrix().numpy()
    err = float(np.abs(np_all[:, :3, 3] - pk_all[:, :3, 3]).max())
    assert err < 1e-6, f"numpy and pytorch-kinematics disagree by {err} m"

    m = min(args.n, 300)
    rows = {}
    rows["FK single, numpy"] = _best(lambda: [chain.fk(q) for q in Q[:m]]) / m
    rows["FK single, pytorch-kinematics"] = _best(lambda: [tc.forward_kinematics(Qt[i:i + 1]).get_matrix()
                                                          for i in range(m)]) / m
    rows[f"FK loop of {args.n}, numpy"] = _best(lambda: [chain.fk(q) for q in Q]) / args.n
    rows[f"FK batch of {args.n}, pytorch-kinematics"] = _best(lambda: tc.forward_kinematics(Qt).get_matrix()) / args.n
    rows["Jacobian single, numpy"] = _best(lambda: [chain.jacobian(q) for q in Q[:m]]) / m

    k = min(args.ik, args.n)
    warm = []
    for q in Q[:k]:
        T = chain.fk(q)
        T2 = transform(T[:3, 3] + rng.normal(size=3) * (0.01 / np.sqrt(3)), _rot(T))
        warm.append((T2, q))
    cold = [(chain.fk(q), None) for q in Q[:k]]
    # poses inside the reach bound that mostly have no solution: what a refused grasp costs
    shoulder = (chain.base @ chain.spec.joints[0].offset)[:3, 3]
    d = rng.normal(size=(k // 4, 3))
    far = [(transform(shoulder + 0.95 * chain.reach * x / np.linalg.norm(x), _unit(rng.normal(size=4))), None)
           for x in d]
    ik_rows = {}
    import softlab_plugins.arms.chain as chain_module

    stall = chain_module.STALL_ITERS
    for name, cases, rule in (("IK warm (1 cm from the seed)", warm, True),
                              ("IK cold (from home, restarts)", cold, True),
                              ("IK cold, no stall rule", cold, False),
                              ("IK at 95 % of the reach bound", far, True),
                              ("IK at 95 % of the reach bound, no stall rule", far, False)):
        # the stall rule (chain.STALL_RATIO) off: every start runs its 100 iterations or its damping out
        chain_module.STALL_ITERS = stall if rule else 10**9
        times, ok = [], 0
        try:
            for T, seed in cases:
                t0 = time.perf_counter()
                ok += chain.ik(T, seed)[0] is not None
                times.append(time.perf_counter() - t0)
        finally:
            chain_module.STALL_ITERS = stall
        # the median is a solve; the mean carries the few targets that exhaust every restart (no solution)
        rows[name + ", median"] = float(np.median(times))
        rows[name + ", mean"] = float(np.mean(times))
        ik_rows[name] = (ok, len(cases))

    base = rows["FK single, numpy"]
    print(f"arm kinematics of {args.arm} ({chain.n} joints), numpy vs pytorch-kinematics agree to {err:.1e} m")
    print(f"{'':52s} {'per config':>12s} {'vs numpy single':>16s}")
    for name, t in rows.items():
        print(f"{name:52s} {t * 1e6:10.1f} µs {t / base:15.2f}×")
    for name, (ok, n) in ik_rows.items():
        print(f"{name}: solved {ok}/{n}")


def _unit(q):
    return q / np.linalg.norm(q)


def _rot(T):
    from softlab_plugins.arms.chain import mat_to_quat

    return mat_to_quat(T[:3, :3])


if __name__ == "__main__":
    main()
