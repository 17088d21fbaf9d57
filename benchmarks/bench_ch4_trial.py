"""Benchmark: one simulated ch. 4 pick-and-place trial at 1 kHz control, against real time, per world kernel.

Runs the cooperative_transport method (SP and EP) on the transport world with
the ch. 4 rig's sim devices (arm, F/T, box mocap, operator, patch corners)
through softlab.testing's FakeTrialContext (virtual clock, in-memory records:
no store, no limit guards), with the pure-Python reference kernels, with the
compiled ones one cycle a call (``SOFTLAB_CH4_KERNEL=reference`` / ``fast``
with ``SOFTLAB_CH4_BATCH=0``: the world's substep and the operator's hand, the
controller's arithmetic and ruckig's step) and with the compiled ones many
cycles a call (``batched``: ``SOFTLAB_CH4_BATCH=1``, the trial's batch of
whole cycles in C between records and operator plans), interleaved,
``--repeat`` times. It prints simulated seconds per wall second and per CPU
second of this process (the CPU figure is the one that does not depend on
what else the machine runs), the CPU time of one whole 1 ms cycle split into
the world (physics and the virtual operator), the controller and the rest
(method, devices, loop, recording), medians and ranges over the repetitions,
the fast-to-reference and batched-to-fast ratios, whether the kernels gave the same trial (the same
metrics; the batched and fast trials are the same bit for bit, tests/ch4/test_batch.py), and
the one-off build times of the compiled kernel and smoother. (Commit f909324, where the
trial became a state machine, kept the closure method it replaced
importable and timed the two side by side: check it out to rerun that
comparison.) Run:

    python benchmarks/bench_ch4_trial.py [--repeat N] [--profile]
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time

import numpy as np

KERNELS = ("reference", "fast", "batched")
ENV = "SOFTLAB_CH4_KERNEL"
BATCH_ENV = "SOFTLAB_CH4_BATCH"


def _set_kernel(kernel: str) -> str:
    """Set the environment for ``kernel`` (read when the world and the trial are built); the world's kernel."""
    os.environ[ENV] = "fast" if kernel == "batched" else kernel
    os.environ[BATCH_ENV] = "1" if kernel == "batched" else "0"
    return os.environ[ENV]


def build(controller: str, seed: int = 3):
    """The method, its context and the world of one pick-and-place trial (the ch. 4 rig's sim devices)."""
    from softlab.api import ParticipantState, TrialSpec
    from softlab.testing import FakeTrialContext
    from softlab_plugins.methods.cooperative_grasp.devices import sim_devices
    from softlab_plugins.methods.cooperative_grasp.method import CooperativeTransport
    from softlab_plugins.methods.cooperative_grasp.world import CooperativeTransportWorld, WorldOptions

    world = CooperativeTransportWorld(WorldOptions(box={"size": [0.365, 0.34, 0.11], "mass": 0.4}), seed=seed)
    method = CooperativeTransport(CooperativeTransport.Options(task="pick_and_place"))
    devices = sim_devices(world)
    trial = TrialSpec(index=0, phase="test", participant="P01", levels={"controller": controller}, codes={}, seed=seed)
    part = ParticipantState(id="P01", kind="virtual", seed=seed, model={"skill": "naive"}, completed=())
    ctx = FakeTrialContext(trial=trial, devices=devices, world=world, participant=part)
    world.reset(trial, part)  # as the engine does before each trial
    return method, ctx, world


def run_trial(controller: str, kernel: str = "fast") -> tuple[float, float, float, dict, int]:
    want = _set_kernel(kernel)
    method, ctx, world = build(controller)
    assert world.sim.kernel == want, (world.sim.kernel, kernel)
    t0, c0 = time.perf_counter(), time.process_time()
    result = method.run_trial(ctx)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return world.sim.t, wall, cpu, result.metrics, round(world.sim.t * 1000)


def parts(kernel: str = "fast", n: int = 3000) -> dict[str, float]:
    """Microseconds per 1 ms cycle of the world step and of the controller step, measured on their own (CPU time)."""
    from softlab_plugins.methods.cooperative_grasp.controller import ControllerOptions, ForceController

    _set_kernel(kernel)
    method, ctx, world = build("ep")
    from softlab_plugins.methods.cooperative_grasp.operator import TaskPath

    world.reset(ctx.trial, ctx.participant, task=TaskPath((0, 0, 0.055), (0.47, -0.27, 0.0), rotation=0.61),
                start=(0, 0, 0.055))
    ctrl = ForceController(ControllerOptions(), "ep", rate_hz=1000)
    sim = world.sim
    for _ in range(500):
        sim.command_twist(ctrl.step(sim.wrench_plate, (0, 0, 1.0), sim.t))
        world.step(1e-3)
    t0 = time.process_time()
    for _ in range(n):
        world.step(1e-3)
    t_world = (time.process_time() - t0) / n
    w = sim.wrench_plate
    t0 = time.process_time()
    for k in range(n):
        ctrl.step(w, (0, 0, 1.0), k * 1e-3 + 10.0)
    t_ctrl = (time.process_time() - t0) / n
    return {"world_us": t_world * 1e6, "controller_us": t_ctrl * 1e6}


def build_time() -> tuple[float, float]:
    """Seconds to compile the C kernel and the C++ smoother into an empty cache (what the first simulation on a
    machine pays, once), by the wall clock."""
    from softlab_plugins.methods.cooperative_grasp import fast_kernel as fk

    old = os.environ.get("SOFTLAB_CACHE_DIR")
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["SOFTLAB_CACHE_DIR"] = tmp
        try:
            t0 = time.perf_counter()
            fk.build()
            t1 = time.perf_counter()
            fk.build_smoother()
            return t1 - t0, time.perf_counter() - t1
        finally:
            if old is None:
                os.environ.pop("SOFTLAB_CACHE_DIR", None)
            else:
                os.environ["SOFTLAB_CACHE_DIR"] = old


def _span(xs: list[float], fmt: str = "5.1f") -> str:
    return f"{statistics.median(xs):{fmt}} ({min(xs):{fmt}}-{max(xs):{fmt}})" if len(xs) > 1 else f"{xs[0]:{fmt}}"


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="interleaved repetitions of each kernel (default 3)")
    ap.add_argument("--profile", action="store_true", help="profile one EP trial (cProfile, batched kernel) instead")
    args = ap.parse_args()
    if args.profile:
        import cProfile
        import pstats

        path = os.path.join(tempfile.gettempdir(), "bench_ch4.prof")
        cProfile.run("run_trial('ep', 'batched')", path)
        pstats.Stats(path).sort_stats("tottime").print_stats(15)
        return
    if args.repeat < 1:
        ap.error("--repeat must be at least 1")
    print("ch4 pick-and-place trial, 1 kHz control, sim devices, no store; median (range) of "
          f"{args.repeat} interleaved run(s) per kernel")
    # warm up: the first trial would otherwise pay for importing the controller's and metrics' libraries
    from softlab_plugins.methods.cooperative_grasp.controller import ControllerOptions, ForceController
    from softlab_plugins.methods.cooperative_grasp.metrics import transport_metrics

    compile_s = build_time()
    ForceController(ControllerOptions(), "ep", rate_hz=1000)
    t = np.arange(0, 1, 0.01)
    transport_metrics({"plate": {"t": t, "x": t, "y": t * 0, "z": t * 0, "rx": t * 0, "ry": t * 0, "rz": t * 0}})
    rt_wall: dict = {(k, c): [] for k in KERNELS for c in ("sp", "ep")}
    rt_cpu: dict = {key: [] for key in rt_wall}
    cyc: dict = {key: [] for key in rt_wall}
    split: dict = {k: {"world_us": [], "controller_us": []} for k in KERNELS}
    metrics: dict = {}
    for _ in range(args.repeat):
        for ctrl in ("sp", "ep"):
            for kernel in KERNELS:
                sim_t, wall, cpu, m, ticks = run_trial(ctrl, kernel)
                rt_wall[kernel, ctrl].append(sim_t / wall)
                rt_cpu[kernel, ctrl].append(sim_t / cpu)
                cyc[kernel, ctrl].append(cpu / ticks * 1e6)
                metrics.setdefault((kernel, ctrl), m)
        for kernel in KERNELS[:2]:  # the batched kernel's world and controller steps are the fast ones
            for key, value in parts(kernel).items():
                split[kernel][key].append(value)
    for ctrl in ("sp", "ep"):
        for kernel in KERNELS:
            key = (kernel, ctrl)
            m = metrics[key]
            print(f"  {ctrl} {kernel:9s}: {_span(rt_wall[key])}x real time by the wall clock, "
                  f"{_span(rt_cpu[key])}x by CPU time; {_span(cyc[key])} us CPU per 1 ms cycle; "
                  f"completion {m.get('completion_time', float('nan')):.3f} s")
        same = metrics["reference", ctrl] == metrics["fast", ctrl]
        ratio = [f / r for f, r in zip(rt_cpu["fast", ctrl], rt_cpu["reference", ctrl])]
        print(f"  {ctrl} fast / reference: {_span(ratio, '4.2f')}x by CPU time; same trial metrics: "
              f"{'yes' if same else 'NO'}")
        same = metrics["batched", ctrl] == metrics["fast", ctrl]
        ratio = [b / f for b, f in zip(rt_cpu["batched", ctrl], rt_cpu["fast", ctrl])]
        wall = [b / f for b, f in zip(rt_wall["batched", ctrl], rt_wall["fast", ctrl])]
        print(f"  {ctrl} batched / fast: {_span(ratio, '4.2f')}x by CPU time, {_span(wall, '4.2f')}x by the wall "
              f"clock; same trial metrics: {'yes' if same else 'NO'}")
    for kernel in KERNELS[:2]:
        w, c = split[kernel]["world_us"], split[kernel]["controller_us"]
        rest = [t - a - b for t, a, b in zip(cyc[kernel, "ep"], w, c)]
        print(f"  one EP cycle, {kernel:9s}: world {_span(w)} us, controller {_span(c)} us, "
              f"rest (method, devices, loop, records) {_span(rest)} us (CPU; 100x real time needs <= 10 us in all)")
    print(f"  building the C kernel into an empty cache took {compile_s[0]:.2f} s, the C++ smoother (ruckig) "
          f"{compile_s[1]:.1f} s (wall clock; once per machine and source)")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
