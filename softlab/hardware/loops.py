"""Fixed-rate control loops: synchronous ``step(tick)`` functions driven by the engine.

- :func:`run_sim_loop`: simulation. A tight loop on the trial's thread:
  checkpoint → ``step(tick)`` → ``clock.advance(1/rate)`` (which steps the
  world once). Virtual time only; no sleeping, so it runs as fast as the
  physics allows and is exactly reproducible. A step that spends virtual
  time (a device with injected latency waits on the clock) shortens the
  advance to the next tick; one that spends more than a period is a missed
  deadline, and ``miss_limit`` in a row trip the watchdog as in a real loop.
  ``batch`` (optional, sim only): at each tick, after the checkpoint, the
  loop calls ``batch(tick, n_left)`` (``n_left``: ticks before the loop's
  end, ``math.inf`` without one); it returns how many whole cycles it ran
  itself, the world's steps included. 0: the loop runs ``step(tick)`` and
  advances the clock as without it; k > 0: the loop advances the virtual
  clock by k ticks without stepping the world (``VirtualClock.advance_ticks``,
  the same k additions), counts them and goes on (one checkpoint per batch).
  A batch's cycles spend no virtual time (they are not missed deadlines).
- :class:`RealtimeLoop`: a real rig (it takes no ``batch``: every cycle is
  ``step``). ``step`` runs on a timing thread at wall-clock deadlines
  ``t0 + k/rate``; every cycle's lateness (start − its deadline) is recorded and a cycle that ends after the next deadline is a
  miss. After a miss the loop re-anchors on the next free slot (one hiccup is
  one miss, not a cascade). The watchdog puts the rig in its safe state and
  ends the loop with ``DeviceFault(kind="watchdog")`` when ``miss_limit``
  cycles in a row miss, or when no cycle completes within ``miss_limit``
  periods (a step that hangs: detected by the waiting thread, which does not
  depend on the step returning). A device fault in a step also goes to the
  safe state first.

``step`` returning ``False`` ends the loop. ``on_fault``, when given, receives
the fault instead of having it raised; the loop's stats say ``stopped_by``.
"""

from __future__ import annotations

import math
import threading
from array import array
from dataclasses import dataclass
from typing import Any, Callable

from softlab.api import LoopStats, Tick
from softlab.errors import DeviceFault

DEFAULT_MISS_LIMIT = 5


@dataclass
class RealtimeLoopStats(LoopStats):
    """LoopStats plus the timing of a wall-clock loop (s)."""

    lateness_p50: float = 0.0
    lateness_p95: float = 0.0
    lateness_p99: float = 0.0
    mean_period: float = 0.0
    watchdog_tripped: bool = False


def _limits_reached(n: int, dt: float, duration: float | None, max_ticks: int | None) -> str:
    if max_ticks is not None and n >= max_ticks:
        return "max_ticks"
    # compare tick counts, not accumulated floats, so 1 s at 1 kHz is exactly 1000 ticks
    if duration is not None and n >= int(round(duration / dt - 1e-9)) and n * dt >= duration - 1e-9 * max(1.0, duration):
        return "duration"
    return ""


def run_sim_loop(
    step: Callable[[Tick], Any],
    rate_hz: float,
    clock: Any,
    *,
    duration: float | None = None,
    max_ticks: int | None = None,
    checkpoint: Callable[[], None] | None = None,
    on_fault: Callable[[Exception], None] | None = None,
    safe_state: Callable[[], Any] | None = None,
    miss_limit: int = DEFAULT_MISS_LIMIT,
    batch: Callable[[Tick, float], int] | None = None,
) -> LoopStats:
    """Drive ``step`` in virtual time; each tick is followed by one world step of 1/rate_hz (``batch``: the
    module docstring)."""
    if rate_hz <= 0 or not math.isfinite(rate_hz):
        raise ValueError(f"control loop rate must be a positive number of Hz, got {rate_hz}")
    dt = 1.0 / rate_hz
    stats = LoopStats()
    # the tick at which the loop ends and why, found once: _limits_reached is monotonic in the
    # tick count, so its first true tick is the end (the per-tick call would cost every cycle)
    end, why = _first_stop(dt, duration, max_ticks)
    now, advance = clock.now, clock.advance
    n = 0
    consecutive = 0
    while n < end:
        if checkpoint is not None:
            checkpoint()
        t_tick = now()
        tick = Tick(n, t_tick, dt)
        try:
            if batch is not None:
                k = batch(tick, end - n)
                if k:
                    if not 0 < k <= end - n:
                        raise ValueError(f"a batch ran {k!r} cycles with {end - n} left")
                    n += k
                    clock.advance_ticks(k, dt)
                    consecutive = 0
                    continue
            r = step(tick)
            spent = now() - t_tick
            if spent > 0.0:  # the step waited on the clock: its cycle overran by that much
                if spent > dt * (1.0 + 1e-9):
                    stats.missed_deadlines += 1
                    consecutive += 1
                    if consecutive >= miss_limit:
                        raise DeviceFault(f"watchdog: {consecutive} consecutive deadline misses at {rate_hz:g} Hz "
                                          "(virtual time)", kind="watchdog")
                else:
                    consecutive = 0
            else:
                consecutive = 0
        except DeviceFault as exc:
            stats.faults += 1
            stats.ticks = n
            if safe_state is not None:
                safe_state()
            if on_fault is None:
                raise
            on_fault(exc)
            stats.stopped_by = "fault"
            return stats
        n += 1
        if r is False:
            stats.stopped_by = "step"
            break
        if spent > 0.0:
            if spent < dt:
                advance(dt - spent)
        else:
            advance(dt)
    else:
        stats.stopped_by = why
    stats.ticks = n
    return stats


def _first_stop(dt: float, duration: float | None, max_ticks: int | None) -> tuple[float, str]:
    """The first tick count n at which :func:`_limits_reached` is true, and its reason (inf, "" for none)."""
    end, why = math.inf, ""
    if duration is not None:
        n = max(0, int(round(duration / dt - 1e-9)))
        while not _limits_reached(n, dt, duration, None):
            n += 1
        end, why = n, "duration"
    if max_ticks is not None and max(0, max_ticks) <= end:
        end, why = max(0, max_ticks), "max_ticks"
    return end, why


class RealtimeLoop:
    """A wall-clock control loop on its own timing thread, with deadline statistics and a watchdog."""

    def __init__(
        self,
        clock: Any,
        *,
        safe_state: Callable[[], Any] | None = None,
        miss_limit: int = DEFAULT_MISS_LIMIT,
        should_stop: Callable[[], BaseException | None] | None = None,
    ):
        self.clock = clock
        self.safe_state = safe_state or (lambda: None)
        self.miss_limit = int(miss_limit)
        self.should_stop = should_stop or (lambda: None)

    def run(
        self,
        step: Callable[[Tick], Any],
        rate_hz: float,
        *,
        duration: float | None = None,
        max_ticks: int | None = None,
        on_fault: Callable[[Exception], None] | None = None,
    ) -> RealtimeLoopStats:
        if rate_hz <= 0 or not math.isfinite(rate_hz):
            raise ValueError(f"control loop rate must be a positive number of Hz, got {rate_hz}")
        period = 1.0 / rate_hz
        stats = RealtimeLoopStats()
        lateness = array("d")  # 8 bytes a cycle: an hour at 1 kHz is 29 MB
        starts: list[float] = []  # first and latest cycle start only
        state = {"exc": None, "progress": self.clock.now(), "tripped": False, "done": False}
        lock = threading.Lock()

        def trip(reason: str) -> None:
            with lock:
                if state["tripped"] or state["done"]:
                    return
                state["tripped"] = True
            self.safe_state()
            stats.watchdog_tripped = True
            stats.stopped_by = "watchdog"
            state["exc"] = state["exc"] or DeviceFault(f"watchdog: {reason}", kind="watchdog")

        def worker() -> None:
            clock = self.clock
            t0 = clock.now()
            slot = 0
            n = 0
            consecutive = 0
            try:
                while not state["tripped"]:
                    why = _limits_reached(n, period, duration, max_ticks)
                    if why:
                        stats.stopped_by = why
                        break
                    deadline = t0 + slot * period
                    now = clock.now()
                    if now < deadline:
                        clock.sleep(deadline - now)
                        now = clock.now()
                    stop = self.should_stop()
                    if stop is not None:
                        state["exc"] = stop
                        stats.stopped_by = "abort"
                        break
                    lateness.append(now - deadline)
                    if starts:
                        starts[1:] = [now]
                    else:
                        starts.append(now)
                    try:
                        r = step(Tick(n, now, period))
                    except DeviceFault as exc:
                        stats.faults += 1
                        self.safe_state()
                        state["exc"] = exc
                        stats.stopped_by = "fault"
                        break
                    end = clock.now()
                    n += 1
                    state["progress"] = end
                    slot += 1
                    if end > t0 + slot * period:
                        stats.missed_deadlines += 1
                        consecutive += 1
                        slot = int(math.ceil((end - t0) / period))  # re-anchor on the next free slot
                    else:
                        consecutive = 0
                    if consecutive >= self.miss_limit:
                        trip(f"{consecutive} consecutive deadline misses at {rate_hz:g} Hz")
                        break
                    if r is False:
                        stats.stopped_by = "step"
                        break
            except BaseException as exc:  # any error in a step: safe state, then the trial sees it
                self.safe_state()
                state["exc"] = state["exc"] or exc
                stats.stopped_by = stats.stopped_by or "fault"
            finally:
                stats.ticks = n
                with lock:
                    state["done"] = True

        thread = threading.Thread(target=worker, name="softlab-control-loop", daemon=True)
        thread.start()
        # the waiting thread is the watchdog for a step that never returns
        while thread.is_alive():
            thread.join(timeout=max(period, 0.005))
            if thread.is_alive() and self.clock.now() - state["progress"] > self.miss_limit * period + period:
                trip(f"no cycle completed within {self.miss_limit} periods ({self.miss_limit * period:.3g} s)")
                # the step may still be blocked: give it a moment, then leave it behind (daemon)
                thread.join(timeout=max(10 * period, 0.5))
                break
        if lateness:
            import numpy as np

            arr = np.asarray(lateness)
            stats.max_lateness = float(arr.max())
            stats.lateness_p50, stats.lateness_p95, stats.lateness_p99 = (float(x) for x in np.percentile(arr, [50, 95, 99]))
        if len(starts) > 1:
            stats.mean_period = (starts[-1] - starts[0]) / (len(starts) - 1)
        exc = state["exc"]
        if exc is not None:
            if isinstance(exc, DeviceFault) and on_fault is not None:
                on_fault(exc)
                return stats
            try:
                exc.loop_stats = stats  # the engine records the timing of a loop that ended in a fault
            except Exception:
                pass
            raise exc
        return stats
