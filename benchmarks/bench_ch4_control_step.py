"""Benchmark: one cooperative-grasp control step (filter + Algorithm 2 + smoothing + limits) against the 1 ms cycle.

Goal: p99 ≤ 5 % of the 1 kHz cycle. Side by side in one run, the same step
written the straightforward way (a filterpy KalmanFilter per channel, the
validated numpy API of algorithms.py, ruckig with per-step list building) is
timed on the same inputs, and the ratio printed.

Run: python benchmarks/bench_ch4_control_step.py [--steps N]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def inputs(n: int, seed: int = 1) -> np.ndarray:
    """A hand pushing and tilting a box: 10-30 N with slow sways and sensor noise (load on plate, N, N·m)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    w = np.zeros((n, 6))
    w[:, 2] = -(18 + 8 * np.sin(2 * np.pi * 0.4 * t))
    w[:, 0] = 4 * np.sin(2 * np.pi * 0.3 * t)
    w[:, 1] = -5 + 3 * np.sin(2 * np.pi * 0.2 * t)
    w[:, 3] = 0.4 * np.sin(2 * np.pi * 0.25 * t)
    w[:, 4] = 0.3 * np.cos(2 * np.pi * 0.35 * t)
    w[:, 5] = 0.2 * np.sin(2 * np.pi * 0.15 * t)
    w += rng.normal(scale=[0.05] * 3 + [0.0025] * 3, size=(n, 6))
    return w


class NaiveStep:
    """The same step without the hot-path care: filterpy per channel, validated numpy algorithms, fresh lists."""

    def __init__(self, options):
        from filterpy.common import Q_discrete_white_noise
        from filterpy.kalman import KalmanFilter
        from ruckig import ControlInterface, InputParameter, OutputParameter, Ruckig

        self.o = options
        dt = 1.0 / options.rate_hz
        self.kfs = []
        for i in range(6):
            r, q = (options.ft_noise_force, options.filter_accel_force) if i < 3 else (options.ft_noise_torque, options.filter_accel_torque)
            kf = KalmanFilter(dim_x=2, dim_z=1)
            kf.F = np.array([[1.0, dt], [0.0, 1.0]])
            kf.H = np.array([[1.0, 0.0]])
            kf.R *= r * r
            kf.Q = Q_discrete_white_noise(2, dt, q * q)
            self.kfs.append(kf)
        self.eff = options.effective()
        self.patch = options.contact_patch()
        self.otg = Ruckig(6, dt)
        self.inp = InputParameter(6)
        self.out = OutputParameter(6)
        self.inp.control_interface = ControlInterface.Velocity
        self.inp.current_position = [0.0] * 6
        self.inp.current_velocity = [0.0] * 6
        self.inp.current_acceleration = [0.0] * 6

    def step(self, raw, normal):
        from softlab_plugins.methods.cooperative_grasp import algorithms as alg

        o = self.o
        w = np.empty(6)
        for i, kf in enumerate(self.kfs):
            kf.predict()
            kf.update(-raw[i])
            w[i] = kf.x[0, 0]
        res = alg.extended_patch(w, normal, o.f_min, o.f_max, self.eff["mu_s"], self.eff["mu_t"], self.eff["k_mb"], patch=self.patch)
        xi = alg.reference_twist(res.e_c, o.k_f, o.k_m_ep)
        for lo, lim in ((0, o.max_linear_velocity), (3, o.max_angular_velocity)):
            s = np.linalg.norm(xi[lo : lo + 3])
            if s > lim:
                xi[lo : lo + 3] *= lim / s
        v = np.array(self.inp.current_velocity)
        amax, jmax = np.zeros(6), np.zeros(6)
        for lo, a, j in ((0, o.max_linear_acceleration, o.max_linear_jerk), (3, o.max_angular_acceleration, o.max_angular_jerk)):
            d = xi[lo : lo + 3] - v[lo : lo + 3]
            frac = np.maximum(np.abs(d) / max(np.linalg.norm(d), 1e-12), 1e-3)
            amax[lo : lo + 3] = np.maximum(a * frac, np.abs(self.inp.current_acceleration[lo : lo + 3]) * (1 + 1e-9) + 1e-12)
            jmax[lo : lo + 3] = j * frac
        self.inp.target_velocity = xi.tolist()
        self.inp.max_acceleration = amax.tolist()
        self.inp.max_jerk = jmax.tolist()
        self.otg.update(self.inp, self.out)
        self.out.pass_to_input(self.inp)
        return np.array(self.out.new_velocity)


def timeit(step, data, normal) -> np.ndarray:
    dts = np.empty(len(data))
    clock = time.perf_counter_ns
    for i in range(len(data)):
        row = data[i]
        t0 = clock()
        step(row, normal)
        dts[i] = clock() - t0
    return dts * 1e-3  # µs


def main() -> None:
    from softlab_plugins.methods.cooperative_grasp.controller import ControllerOptions, ForceController

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="control steps to time (default 20000 = 20 s of control)")
    args = ap.parse_args()
    opts = ControllerOptions()
    cycle_us = 1e6 / opts.rate_hz
    data = inputs(args.steps)
    normal = np.array([0.0, 0.0, 1.0])
    ctrl = ForceController(opts, "ep", opts.rate_hz)
    naive = NaiveStep(opts)
    # warm both up, then time them interleaved in blocks so machine load hits both alike
    timeit(lambda r, n: ctrl.step(r, n), data[:500], normal)
    timeit(naive.step, data[:500], normal)
    fast, slow = [], []
    block = max(1, args.steps // 10)
    for k in range(0, args.steps, block):
        fast.append(timeit(lambda r, n: ctrl.step(r, n), data[k : k + block], normal))
        slow.append(timeit(naive.step, data[k : k + block], normal))
    fast, slow = np.concatenate(fast), np.concatenate(slow)
    p50, p99 = np.percentile(fast, [50, 99])
    n50, n99 = np.percentile(slow, [50, 99])
    print(f"cooperative-grasp control step (EP, 1 kHz cycle = {cycle_us:.0f} us), {args.steps} steps")
    print(f"  softlab ForceController.step : p50 {p50:7.1f} us  p99 {p99:7.1f} us  max {fast.max():7.1f} us")
    print(f"  straightforward step         : p50 {n50:7.1f} us  p99 {n99:7.1f} us")
    print(f"  p50 as a fraction of the cycle: {p50 / cycle_us:.2%}")
    print(f"  p99 as a fraction of the cycle: {p99 / cycle_us:.2%}  (goal <= 5.00 %: {'met' if p99 <= 0.05 * cycle_us else 'NOT met'})")
    print(f"  speed-up over the straightforward step: p50 x{n50 / p50:.1f}, p99 x{n99 / p99:.1f}")
    if not math.isfinite(p99):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
