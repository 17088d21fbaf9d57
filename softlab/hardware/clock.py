"""Clocks. Nothing but a clock reads the time: deadlines, timestamps and the TUI's ETA come from it.

A simulated rig runs on a :class:`VirtualClock`: waiting advances the world
instead of sleeping, so simulated trials run far faster than real time. A real
rig runs on the :class:`WallClock`.
"""

from __future__ import annotations

import time
from typing import Callable, Protocol, runtime_checkable


@runtime_checkable
class Clock(Protocol):
    virtual: bool

    def now(self) -> float:
        """Seconds since the clock's epoch."""

    def sleep(self, dt: float) -> None:
        """Let dt seconds pass (steps the world on a virtual clock)."""


class VirtualClock:
    """Simulated time. ``sleep`` calls the stepper (the world) in fixed increments."""

    virtual = True

    def __init__(self, step: Callable[[float], None] | None = None, dt: float = 1e-3, start: float = 0.0):
        self._t = float(start)
        self._step = step
        self.dt = float(dt)

    def now(self) -> float:
        return self._t

    def advance(self, dt: float) -> None:
        """Advance by exactly dt, stepping the world once (the control loop's tick)."""
        if self._step is not None:
            self._step(dt)
        self._t += dt

    def advance_ticks(self, k: int, dt: float) -> None:
        """Advance by k ticks of dt *without* stepping the world: for a caller that stepped the world itself
        through those ticks (a batch of control cycles, softlab.hardware.loops). The same k additions as k
        :meth:`advance` calls, so the time is the same double."""
        t = self._t
        for _ in range(k):
            t += dt
        self._t = t

    @property
    def stepper(self) -> Callable[[float], None] | None:
        """What :meth:`advance` steps (the world's stepper, or None): a batch that steps the world itself
        checks it is this."""
        return self._step

    def sleep(self, dt: float) -> None:
        remaining = float(dt)
        while remaining > 1e-12:
            h = min(self.dt, remaining)
            self.advance(h)
            remaining -= h


class WallClock:
    """Monotonic wall-clock time for real rigs."""

    virtual = False

    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self._t0

    def sleep(self, dt: float) -> None:
        if dt > 0:
            time.sleep(dt)
