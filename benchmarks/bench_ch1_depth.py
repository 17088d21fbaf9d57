"""The ch. 1 tabletop's depth camera and physics: what one image and one step cost.

Three measurements, side by side in interleaved rounds:

- a depth image (160 × 120 by default) of the tabletop with the chips can, by the vectorised
  ``mj_multiRay`` the world uses, against one ``mj_ray`` call per pixel from Python (the reference,
  run on every ``--ref-stride``-th pixel and scaled to the whole image); both cast the same rays and
  the benchmark checks they agree;
- the physics of the scene with the hand (the SoftHand or the RBO Hand 2, a 1 ms step): µs per step
  and the real-time factor (simulated s per wall s; above 1 is faster than real time), the hand open
  in the air and closing on nothing;
- the SoftHand squeezing the pudding box (15 contacts) with the world's 3 noslip passes beside none
  (MuJoCo's default, under which a squeezed object creeps out of the grasp): what the fix costs;
- what the method reads every control tick (``wrist_wrench``, ``contacts``, the object's lowest
  point) beside the physics step.

    python benchmarks/bench_ch1_depth.py --rounds 5
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np


def make_sim(hand: str, width: int, height: int):
    from softlab_plugins.worlds.tabletop.scene import TabletopSim
    from softlab_plugins.worlds.tabletop.world import TabletopOptions

    sim = TabletopSim(TabletopOptions(hand=hand, image_width=width, image_height=height, settle_s=0.2))
    sim.reset("chips_can", np.random.default_rng(0))
    return sim


def multiray_ms(sim, n: int) -> tuple[float, float]:
    """(wall ms, CPU ms) per image."""
    cam = sim.depth_camera
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        cam.capture()
    return (time.perf_counter() - t0) / n * 1e3, (time.process_time() - c0) / n * 1e3


def per_pixel_ms(sim, stride: int) -> tuple[float, float, float]:
    """(wall ms, CPU ms) of the whole image by mj_ray per pixel (scaled from every stride-th pixel), and the
    largest |difference| (m) from multiRay."""
    import mujoco

    cam = sim.depth_camera
    dirs = cam._dirs.reshape(-1, 3)
    pick = np.arange(0, len(dirs), stride)
    g = np.zeros(1, dtype=np.int32)
    out = np.empty(len(pick))
    t0, c0 = time.perf_counter(), time.process_time()
    for i, k in enumerate(pick):
        out[i] = mujoco.mj_ray(sim.model, sim.data, cam._origin, dirs[k], None, 1, -1, g)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    fast, _ = cam.cast()
    diff = float(np.max(np.abs(fast.reshape(-1)[pick] - out)))
    scale = len(dirs) / len(pick) * 1e3
    return wall * scale, cpu * scale, diff


def step_us(sim, steps: int, closing: bool) -> float:
    sim.set_closure(1.0 if closing else 0.0)
    h = sim.model.opt.timestep
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step(h)
    return (time.perf_counter() - t0) / steps * 1e6


def squeeze(noslip: int):
    """The SoftHand closed on the pudding box lying under its palm (the contacts of a grasp)."""
    from softlab_plugins.worlds.tabletop.scene import TabletopSim
    from softlab_plugins.worlds.tabletop.world import TabletopOptions

    sim = TabletopSim(TabletopOptions(object="pudding_box", noslip_iterations=noslip, settle_s=0.0))
    sim.reset("pudding_box", np.random.default_rng(0))
    sim.set_object_pose([0.05, 0.0, 0.0175], [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])
    level = [1.0, 0.0, 0.0, 0.0]
    sim.teleport_wrist([0.0, 0.0, 0.1], level)
    z = 0.1
    goal = 0.035 - sim.hand_lowest_point("palm") + 0.1 - 0.0005
    while z > goal:
        z -= 0.0001
        sim.set_wrist_target([0.0, 0.0, z], level)
        sim.step(0.002)
    sim.set_closure(1.0)
    sim.step(1.0)
    return sim


def cpu_us(fn, n: int) -> float:
    c0 = time.process_time()
    for _ in range(n):
        fn()
    return (time.process_time() - c0) / n * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    ap.add_argument("--images", type=int, default=20, help="images per round (multiRay)")
    ap.add_argument("--ref-stride", type=int, default=4, help="the per-pixel reference casts every n-th pixel")
    ap.add_argument("--steps", type=int, default=2000, help="physics steps per round and case")
    a = ap.parse_args(argv)
    sims = {h: make_sim(h, a.width, a.height) for h in ("pisa_iit_softhand", "rbo_hand2")}
    fast, slow, fast_cpu, slow_cpu, diffs = [], [], [], [], []
    steps: dict[tuple[str, bool], list[float]] = {(h, c): [] for h in sims for c in (False, True)}
    for _ in range(a.rounds):
        s = sims["pisa_iit_softhand"]
        ms, cpu = multiray_ms(s, a.images)
        fast.append(ms)
        fast_cpu.append(cpu)
        ms, cpu, diff = per_pixel_ms(s, a.ref_stride)
        slow.append(ms)
        slow_cpu.append(cpu)
        diffs.append(diff)
        for h, sim in sims.items():
            for closing in (False, True):
                steps[(h, closing)].append(step_us(sim, a.steps, closing))
    grips = {ns: squeeze(ns) for ns in (3, 0)}
    grip = {ns: [] for ns in grips}
    ticks: list[float] = []
    for _ in range(a.rounds):
        for ns, sim in grips.items():
            h = sim.model.opt.timestep
            grip[ns].append(cpu_us(lambda: sim.step(h), a.steps))
        g = grips[3]
        ticks.append(cpu_us(lambda: (g.wrist_wrench(), g.contacts(), g.object_height_above_table()), a.steps // 4))
    med = statistics.median
    print(f"depth image {a.width}×{a.height} (chips can on the table), median of {a.rounds} rounds (wall, CPU):")
    print(f"  mj_multiRay (the world's camera)  {med(fast):8.2f} ms  {med(fast_cpu):8.2f} ms CPU")
    print(f"  mj_ray per pixel (Python loop)    {med(slow):8.2f} ms  {med(slow_cpu):8.2f} ms CPU"
          f"   (every {a.ref_stride}th pixel, scaled)")
    print(f"  ratio per-pixel / multiRay        {med(slow) / med(fast):8.1f} ×  "
          f"{med(slow_cpu) / med(fast_cpu):8.1f} × CPU"
          f"   (max |difference| {max(diffs):.1e} m)")
    h = next(iter(sims.values())).model.opt.timestep
    print(f"physics step ({h * 1e3:g} ms) of the scene with the hand, median of {a.rounds} rounds:")
    base = med(steps[("pisa_iit_softhand", False)])
    for (hand, closing), v in steps.items():
        us = med(v)
        print(f"  {hand:18s} {'closing' if closing else 'open   '}  {us:8.1f} µs/step   real-time factor "
              f"{h * 1e6 / us:6.1f}   ratio to the open SoftHand {us / base:5.2f}")
    ncon = grips[3].data.ncon
    print(f"the SoftHand squeezing the pudding box ({ncon} contacts), CPU per 1 ms step, median of {a.rounds} rounds:")
    print(f"  3 noslip passes (the world's)     {med(grip[3]):8.1f} µs/step   real-time factor "
          f"{h * 1e6 / med(grip[3]):6.1f}")
    print(f"  none (MuJoCo's default)           {med(grip[0]):8.1f} µs/step   ratio {med(grip[3]) / med(grip[0]):5.2f}")
    print(f"  per-tick queries (wrench, contacts, lowest point)  {med(ticks):6.1f} µs CPU"
          f"   ratio to the step {med(ticks) / med(grip[3]):5.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
