"""Benchmark: vectorised dipole-dipole forces (Eq. 2.4) over 10⁵ pairs against magpylib, side by side.

Run: ``python benchmarks/bench_magnet_dipole.py [--n 100000] [--repeat 5]``
(magpylib comes with the dev extras).

Every pair has its own random moments (an electromagnet of 0.065436 A·m² and
an N52 cylinder of 0.3125 A·m², facts.md, each in a random orientation) and
its own separation (10-100 mm, a random direction). Measured in one run, best
of ``--repeat`` interleaved rounds, pairs per second of

- ``softlab_plugins.magnetics.physics.dipole_force`` (the checked public
  function: finiteness, shapes, r ≠ 0) and ``dipole_force_kernel`` (the
  arithmetic alone, what a simulation's inner loop calls);
- magpylib's ``getFT`` (source and target Dipoles on paths of n poses; its
  force is a finite difference of its field, step ``eps`` = 1e-7 m);
- magpylib's ``getB`` on a Sensor path with 12 pixels at ±h, ±2h per axis
  around each target, differentiated here (fourth-order central stencil,
  h = 1e-6 m): magpylib's field with an independent gradient.

It prints each rate, the speed ratio of softlab to each magpylib path, the
largest relative difference of the forces (goal: within 1e-9; magpylib's
CODATA mu0 differs from 4 pi 1e-7 by 1.3e-10) and whether the goal of
≥ 10× faster is met.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

GOAL_RATIO = 10.0
GOAL_AGREEMENT = 1e-9


def pairs(n: int, seed: int = 0):
    """n random pairs: rotations of the two moments, separations of 10-100 mm in random directions."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    r = u / np.linalg.norm(u, axis=1, keepdims=True) * rng.uniform(0.01, 0.1, size=(n, 1))
    return Rotation.random(n, random_state=rng), Rotation.random(n, random_state=rng), r


def max_rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(a - b, axis=-1) / np.linalg.norm(b, axis=-1)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=100_000, help="dipole pairs (default 100000)")
    ap.add_argument("--repeat", type=int, default=5, help="interleaved rounds; the best of each is reported")
    args = ap.parse_args()
    if args.n < 1 or args.repeat < 1:
        ap.error("--n and --repeat must be at least 1")

    try:
        import magpylib
    except ImportError:
        sys.exit("bench_magnet_dipole compares against magpylib: pip install 'magpylib>=5.1' (it comes with the dev extras)")

    from softlab_plugins.magnetics import physics as ph

    m1_body = np.array([0.0, 0.0, float(ph.electromagnet_moment(1200, 0.41, 133e-6))])
    m2_body = np.array([0.0, 0.0, float(ph.cylinder_moment(1.0, 10e-3, 5e-3))])
    rot1, rot2, r = pairs(args.n)
    m1, m2 = rot1.apply(m1_body), rot2.apply(m2_body)
    n = args.n

    src = magpylib.misc.Dipole(moment=m1_body, position=np.zeros((n, 3)), orientation=rot1)
    tgt = magpylib.misc.Dipole(moment=m2_body, position=r, orientation=rot2)
    h = 1e-6
    offsets = np.array([s * k * h * e for e in np.eye(3) for k in (1, 2) for s in (1, -1)])  # 12 pixels
    sensor = magpylib.Sensor(position=r, pixel=offsets)

    def softlab_public():
        return ph.dipole_force(m1, m2, r)

    def softlab_kernel():
        return ph.dipole_force_kernel(m1, m2, r)

    def magpylib_getft():
        force, _ = magpylib.getFT(src, tgt, eps=1e-7)
        return force

    def magpylib_getb_gradient():
        b = sensor.getB(src)  # (n, 12, 3): the field at r ± h e_k, r ± 2h e_k
        u = np.einsum("npi,ni->np", b, m2).reshape(n, 3, 2, 2)  # m2·B per axis, step (h, 2h), sign (+, -)
        d1 = u[:, :, 0, 0] - u[:, :, 0, 1]
        d2 = u[:, :, 1, 0] - u[:, :, 1, 1]
        return (8.0 * d1 - d2) / (12.0 * h)  # F = grad(m2·B), fourth order

    paths = {
        "softlab dipole_force (checked)": softlab_public,
        "softlab dipole_force_kernel": softlab_kernel,
        "magpylib getFT": magpylib_getft,
        "magpylib getB + 4th-order gradient": magpylib_getb_gradient,
    }
    results = {name: fn() for name, fn in paths.items()}  # warm-up, and the values compared below
    best = {name: float("inf") for name in paths}
    for _ in range(args.repeat):
        for name, fn in paths.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)

    reference = results["softlab dipole_force (checked)"]
    print(f"{n} dipole pairs (random moments and orientations, 10-100 mm), best of {args.repeat} interleaved rounds")
    for name, seconds in best.items():
        print(f"  {name:38s} {seconds * 1e3:9.2f} ms  {n / seconds:14,.0f} pairs/s  max rel diff {max_rel(results[name], reference):.2e}")
    agreement = max(max_rel(results[k], reference) for k in ("magpylib getFT", "magpylib getB + 4th-order gradient"))
    for mine in ("softlab dipole_force (checked)", "softlab dipole_force_kernel"):
        for theirs in ("magpylib getFT", "magpylib getB + 4th-order gradient"):
            print(f"  {mine} vs {theirs}: {best[theirs] / best[mine]:.1f}x faster")
    ratio = best["magpylib getFT"] / best["softlab dipole_force (checked)"]
    print(f"agreement with magpylib: max rel diff {agreement:.2e} (goal <= {GOAL_AGREEMENT:g}): "
          f"{'met' if agreement <= GOAL_AGREEMENT else 'NOT met'}")
    print(f"checked dipole_force vs getFT: {ratio:.1f}x faster (goal >= {GOAL_RATIO:g}x): {'met' if ratio >= GOAL_RATIO else 'NOT met'}")


if __name__ == "__main__":
    main()
