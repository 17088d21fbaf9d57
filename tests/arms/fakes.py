"""A tiny stand-in for the tabletop world's sim: the wrist target the arm writes, and an attach/step world."""

from __future__ import annotations

import numpy as np


class FakeSim:
    """Records every wrist target; ``wrist_pose`` returns the last one (or the parked pose before any)."""

    def __init__(self, parked=None):
        self.targets: list[tuple[np.ndarray, np.ndarray]] = []
        self.parked = parked

    def set_wrist_target(self, pos, quat):
        self.targets.append((np.asarray(pos, float).copy(), np.asarray(quat, float).copy()))

    def wrist_pose(self):
        if self.targets:
            return self.targets[-1]
        if self.parked is None:
            raise RuntimeError("no wrist yet")
        return self.parked


class FakeWorld:
    def __init__(self, sim: FakeSim):
        self.sim = sim
        self.devices: list = []

    def attach(self, device):
        self.devices.append(device)

    def step(self, dt):
        for d in self.devices:
            d.step(dt)

    def run(self, seconds: float, dt: float = 0.002):
        for _ in range(int(round(seconds / dt))):
            self.step(dt)
