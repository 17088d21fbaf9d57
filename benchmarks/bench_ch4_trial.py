"""Benchmark: one simulated ch. 4 pick-and-place trial at 1 kHz control, against real time.

Runs the cooperative_transport method (SP and EP) on the transport world with
the ch. 4 rig's sim devices (arm, F/T, box mocap, operator, patch corners)
through softlab.testing's FakeTrialContext (virtual clock, in-memory records:
no store), and prints simulated seconds per wall second and per CPU second of
this process (goal: at least 20x faster than real time; the CPU figure is the
one that does not depend on what else the machine runs), the CPU time of one
whole 1 ms cycle, and the cost of one cycle of the world physics and of the
controller on their own. (Commit f909324, where the trial became a state
machine, kept the closure method it replaced importable and timed the two
side by side: check it out to rerun that comparison.) Run:

    python benchmarks/bench_ch4_trial.py [--profile]
"""

from __future__ import annotations

import time

import numpy as np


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


def run_trial(controller: str) -> tuple[float, float, float, dict, int]:
    method, ctx, world = build(controller)
    t0, c0 = time.perf_counter(), time.process_time()
    result = method.run_trial(ctx)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return world.sim.t, wall, cpu, result.metrics, round(world.sim.t * 1000)


def parts(n: int = 3000) -> dict[str, float]:
    """Microseconds per 1 ms cycle of the world step and of the controller step, measured on their own."""
    from softlab_plugins.methods.cooperative_grasp.controller import ControllerOptions, ForceController

    method, ctx, world = build("ep")
    from softlab_plugins.methods.cooperative_grasp.operator import TaskPath

    world.reset(ctx.trial, ctx.participant, task=TaskPath((0, 0, 0.055), (0.47, -0.27, 0.0), rotation=0.61),
                start=(0, 0, 0.055))
    ctrl = ForceController(ControllerOptions(), "ep", rate_hz=1000)
    sim = world.sim
    for _ in range(500):
        sim.command_twist(ctrl.step(sim.wrench_plate, (0, 0, 1.0), sim.t))
        world.step(1e-3)
    t0 = time.perf_counter()
    for _ in range(n):
        world.step(1e-3)
    t_world = (time.perf_counter() - t0) / n
    w = sim.wrench_plate
    t0 = time.perf_counter()
    for k in range(n):
        ctrl.step(w, (0, 0, 1.0), k * 1e-3 + 10.0)
    t_ctrl = (time.perf_counter() - t0) / n
    return {"world_us": t_world * 1e6, "controller_us": t_ctrl * 1e6}


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", action="store_true", help="profile one EP trial (cProfile) instead of timing")
    if ap.parse_args().profile:
        import cProfile
        import pstats

        import tempfile, os
        path = os.path.join(tempfile.gettempdir(), "bench_ch4.prof")
        cProfile.run("run_trial('ep')", path)
        pstats.Stats(path).sort_stats("tottime").print_stats(15)
        return
    print("ch4 pick-and-place trial, 1 kHz control, sim devices, no store")
    # warm up: the first trial would otherwise pay for importing the controller's and metrics' libraries
    from softlab_plugins.methods.cooperative_grasp.controller import ControllerOptions, ForceController
    from softlab_plugins.methods.cooperative_grasp.metrics import transport_metrics

    ForceController(ControllerOptions(), "ep", rate_hz=1000)
    t = np.arange(0, 1, 0.01)
    transport_metrics({"plate": {"t": t, "x": t, "y": t * 0, "z": t * 0, "rx": t * 0, "ry": t * 0, "rz": t * 0}})
    for ctrl in ("sp", "ep"):
        sim_t, wall, cpu, m, ticks = run_trial(ctrl)
        print(f"  {ctrl}: simulated {sim_t:7.2f} s in {wall:6.2f} s wall ({cpu:6.2f} s CPU) -> "
              f"{sim_t / wall:5.1f}x real time by the wall clock, {sim_t / cpu:5.1f}x by CPU time "
              f"(goal >= 20x); completion {m.get('completion_time', float('nan')):.1f} s; "
              f"{cpu / ticks * 1e6:.1f} us CPU per 1 ms cycle (world + controller + method)")
    p = parts()
    total = 1e3  # us of real time per cycle
    print(f"  one cycle: world {p['world_us']:.1f} us, controller {p['controller_us']:.1f} us "
          f"(real time allows {total:.0f} us; 20x needs <= {total / 20:.0f} us for everything)")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
