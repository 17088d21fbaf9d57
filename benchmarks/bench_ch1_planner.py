"""The ch. 1 grasp planner on a 160×120 depth image: a plan in ms, candidates scored per second, and the
vectorised parts side by side with naive references in the same run.

Scene: a 200 × 100 × 40 mm box (Table 1.1's cuboid box) at a 0.5 rad yaw, 0.6 m under a camera with a
45° vertical field of view (``softlab_plugins.grasp_planning.synthetic``); jaw opening 134 mm (the RBO
Hand 2's widest simulated closure aperture). Interleaved rounds, medians:

- ``plan``: the whole CEM plan (250 seeds + 3 × 50 mixture samples, analytic quality, 16 noisy copies
  each): ms per plan and candidates per second;
- ``sampler``: the antipodal pair search, numpy (``antipodal_pairs``) against the Python-loop reference
  (``antipodal_pairs_reference``), with a check that both find the same pairs;
- ``scoring``: the analytic robust quality of the 250 seeds in one batch against one call per candidate;
- with ``--gqcnn``: the same plan scored by a Dex-Net-2.0-sized GQ-CNN (random weights, saved to and
  loaded from a temporary file; torch on the CPU), against the analytic plan.

    python benchmarks/bench_ch1_planner.py --rounds 5 [--gqcnn]
"""

from __future__ import annotations

import argparse
import statistics
import time


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--gqcnn", action="store_true", help="also plan with a Dex-Net-sized GQ-CNN (torch, CPU)")
    a = ap.parse_args(argv)

    import numpy as np

    from softlab_plugins.grasp_planning.planner import plan
    from softlab_plugins.grasp_planning.quality import AnalyticQuality, Batch
    from softlab_plugins.grasp_planning.sampler import (antipodal_pairs, antipodal_pairs_reference, close_jaws,
                                                         pair_grasps, prepare)
    from softlab_plugins.grasp_planning.synthetic import camera, render

    K, pose = camera(160, 120, 45.0)
    depth = render(K, pose, [{"kind": "box", "size": (0.2, 0.1, 0.04), "centre": (0.02, -0.01), "yaw": 0.5}])
    width = 0.134
    scene = prepare(depth, K, pose)
    fast = antipodal_pairs(scene, width=width)
    slow = antipodal_pairs_reference(scene, width=width)
    same = sorted(map(tuple, np.c_[fast].tolist())) == sorted(map(tuple, np.c_[slow].tolist()))
    rng = np.random.default_rng(0)
    pick = rng.choice(len(fast[0]), 250, replace=False)
    u, v, ang = pair_grasps(fast[0][pick], fast[1][pick])
    j = close_jaws(scene, u, v, ang, width=width)
    batch = Batch(u, v, ang, j.z, width)
    quality = AnalyticQuality()
    plan(depth, K, pose, width=width, rng=np.random.default_rng(0))  # warm-up: imports, caches

    net_q = None
    if a.gqcnn:
        import tempfile
        from pathlib import Path

        import torch

        from softlab_plugins.grasp_planning import gqcnn

        torch.manual_seed(0)
        cfg = gqcnn.GQCNNConfig()
        norm = {"im_mean": 0.58, "im_std": 0.02, "pose_mean": 0.58, "pose_std": 0.02}
        with tempfile.TemporaryDirectory() as d:
            net_q = gqcnn.GQCNNQuality.load(gqcnn.save(Path(d) / "gq.pt", gqcnn.build_network(cfg), cfg, norm))
        plan(depth, K, pose, width=width, rng=np.random.default_rng(0), quality=net_q)

    t = {k: [] for k in ("plan", "plan_gqcnn", "sampler_np", "sampler_loop", "score_batch", "score_each")}
    n_eval = 0
    for r in range(a.rounds):
        t0 = time.perf_counter()
        res = plan(depth, K, pose, width=width, rng=np.random.default_rng(r))
        t["plan"].append(time.perf_counter() - t0)
        n_eval = len(res.evaluated)
        if net_q is not None:
            t0 = time.perf_counter()
            plan(depth, K, pose, width=width, rng=np.random.default_rng(r), quality=net_q)
            t["plan_gqcnn"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        sc = prepare(depth, K, pose)
        antipodal_pairs(sc, width=width)
        t["sampler_np"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        sc = prepare(depth, K, pose)
        antipodal_pairs_reference(sc, width=width)
        t["sampler_loop"].append(time.perf_counter() - t0)
        g = np.random.default_rng(r)
        t0 = time.perf_counter()
        quality(scene, batch, g)
        t["score_batch"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for i in range(len(batch)):
            quality(scene, Batch(u[i : i + 1], v[i : i + 1], ang[i : i + 1], j.z[i : i + 1], width), g)
        t["score_each"].append(time.perf_counter() - t0)
    m = {k: statistics.median(x) for k, x in t.items() if x}
    print(f"scene: 160x120 depth image, box 200x100x40 mm, jaw {width * 1000:.0f} mm; {a.rounds} rounds, medians")
    print(f"plan:     {m['plan'] * 1e3:8.1f} ms per plan, {n_eval} candidates scored, "
          f"{n_eval / m['plan']:8.0f} candidates/s (grasp quality {res.grasp.quality:.2f})")
    print(f"sampler:  numpy {m['sampler_np'] * 1e3:8.1f} ms, Python loop {m['sampler_loop'] * 1e3:8.1f} ms, "
          f"ratio loop/numpy {m['sampler_loop'] / m['sampler_np']:6.1f}x; {len(fast[0])} pairs, same pairs: {same}")
    print(f"scoring:  batch {len(batch) / m['score_batch']:8.0f} candidates/s, one call each "
          f"{len(batch) / m['score_each']:8.0f} candidates/s, ratio {m['score_each'] / m['score_batch']:6.1f}x")
    if net_q is not None:
        print(f"gqcnn:    {m['plan_gqcnn'] * 1e3:8.1f} ms per plan (Dex-Net-sized network, CPU), "
              f"{n_eval / m['plan_gqcnn']:8.0f} candidates/s, ratio to the analytic plan "
              f"{m['plan_gqcnn'] / m['plan']:6.1f}x")


if __name__ == "__main__":
    main()
