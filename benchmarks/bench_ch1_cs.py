"""Benchmark: the Closure Signature of 7 points × 1000 frames, against naive reference implementations.

Run: ``python benchmarks/bench_ch1_cs.py [--frames 1000] [--points 7]``.
Measures, side by side in one run:

1. one CS (initial → final fit, o_h over all frames): softlab's
   ``closure_signature`` (P X = F least squares, vectorised mean) vs the
   naive reference — Eq. 1.3 literally (M built row by row, pseudo-inverse),
   o_h accumulated by a Python loop over frames and points;
2. the CS evolution (the CS from frame 0 to every frame k, 999 fits):
   ``cs_evolution`` (one pseudo-inverse, batched SVD polar) vs a per-frame
   loop of the naive reference, and vs a per-frame loop of
   ``closure_signature``.

Prints times, ratios and the largest disagreement between the paths.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402


def _best(fn, repeat: int = 3) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def synthetic_closure(n_frames: int, n_points: int, seed: int = 0) -> np.ndarray:
    """Points shrinking along one direction while rotating, with 0.2 mm tracking noise (m)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    r0 = rng.normal(scale=0.04, size=(n_points, 3)) + [0.1, 0.0, 0.0]
    Q = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    out = np.empty((n_frames, n_points, 3))
    for k, s in enumerate(np.linspace(0, 1, n_frames)):
        U = Q @ np.diag([1 - 0.6 * s, 1 - 0.1 * s, 1.0]) @ Q.T
        R = Rotation.from_rotvec([0, 0, 0.4 * s]).as_matrix()
        out[k] = r0 @ (R @ U).T + [0.01 * s, 0, 0]
    return out + rng.normal(scale=2e-4, size=out.shape)


def naive_cs(traj: np.ndarray, last: int) -> tuple[np.ndarray, np.ndarray]:
    """Reference: Eq. 1.3 with an explicit M, scipy polar, eigh; o_h by loops. Returns (v_cs, o_h)."""
    from scipy.linalg import polar

    from softlab_plugins.methods.closure_signature.model import canonical_sign, fit_affine_eq13

    T = fit_affine_eq13(traj[0], traj[last])
    _, U = polar(T[:3, :3], side="right")
    w, V = np.linalg.eigh(0.5 * (U + U.T))
    acc, n = np.zeros(3), 0
    for k in range(last + 1):
        for j in range(traj.shape[1]):
            acc += traj[k, j]
            n += 1
    return canonical_sign(V[:, 0]), acc / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--points", type=int, default=7)
    args = ap.parse_args()

    from softlab_plugins.methods.closure_signature.model import closure_signature, cs_evolution, line_angle

    traj = synthetic_closure(args.frames, args.points)
    last = args.frames - 1
    print(f"Closure Signature benchmark: {args.points} points x {args.frames} frames")

    t_fast, cs = _best(lambda: closure_signature(traj), repeat=5)
    t_naive, (v_ref, o_ref) = _best(lambda: naive_cs(traj, last), repeat=3)
    dv = np.degrees(line_angle(cs.v_cs, v_ref))
    do = np.abs(cs.o_h - o_ref).max()
    print(f"  one CS:      closure_signature {t_fast * 1e3:8.3f} ms | naive Eq. 1.3 + loops {t_naive * 1e3:8.3f} ms"
          f" | ratio {t_naive / t_fast:6.1f}x  (agree: {dv:.2e} deg, {do:.1e} m)")

    t_evo, ev = _best(lambda: cs_evolution(traj), repeat=3)
    frames = range(1, args.frames)

    def loop_naive():
        return [naive_cs(traj, k)[0] for k in frames]

    def loop_fast():
        return [closure_signature(traj, window=(0, k)).v_cs for k in frames]

    t_loop_naive, v_naive = _best(loop_naive, repeat=1)
    t_loop_fast, v_fast = _best(loop_fast, repeat=1)
    worst = max(np.degrees(line_angle(a, b)) for a, b in zip(ev["v_cs"], v_naive))
    print(f"  evolution:   cs_evolution {t_evo * 1e3:8.2f} ms | per-frame naive loop {t_loop_naive * 1e3:9.1f} ms"
          f" | ratio {t_loop_naive / t_evo:6.1f}x")
    print(f"               per-frame closure_signature loop {t_loop_fast * 1e3:9.1f} ms"
          f" | ratio {t_loop_fast / t_evo:6.1f}x  (largest disagreement {worst:.2e} deg)")


if __name__ == "__main__":
    main()
