"""A small fake TrialContext for driving the FingerPen method without the engine (no tests here)."""

from __future__ import annotations

import numpy as np

from softlab.api import LoopStats, ParticipantState, Tick, TrialSpec
from softlab.hardware.clock import VirtualClock


class FakeContext:
    """Just what a method uses: trial, participant, devices, clock, rng, record, control_loop, state."""

    def __init__(self, trial: TrialSpec, participant: ParticipantState, devices: dict):
        self.trial = trial
        self.participant = participant
        self.devices = devices
        self.clock = VirtualClock()
        self.rng = np.random.default_rng(trial.seed)
        self.records: dict[str, list] = {}
        self.states: list[str] = []
        self.attempt = 0

    def record(self, stream, samples, t=None):
        self.records.setdefault(stream, []).append({k: np.asarray(v) for k, v in samples.items()})

    def stream(self, name):
        chunks = self.records.get(name, [])
        return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]} if chunks else {}

    def state(self, name):
        self.states.append(name)

    def event(self, kind, message="", **data):
        pass

    def checkpoint(self):
        pass

    def control_loop(self, step, rate_hz, duration=None, max_ticks=None, on_fault=None):
        dt = 1.0 / rate_hz
        stats = LoopStats()
        t0 = self.clock.now()
        while True:
            if duration is not None and self.clock.now() - t0 >= duration - 1e-12:
                stats.stopped_by = "duration"
                break
            if max_ticks is not None and stats.ticks >= max_ticks:
                stats.stopped_by = "max_ticks"
                break
            ok = step(Tick(stats.ticks, self.clock.now(), dt))
            stats.ticks += 1
            self.clock.advance(dt)
            if ok is False:
                stats.stopped_by = "step"
                break
        return stats


def make_trial(figure="triangle", posture="fingerpen", seed=1, index=0, phase="pre_training", participant="P01"):
    return TrialSpec(index=index, phase=phase, participant=participant,
                     levels={"figure": figure, "posture": posture}, codes={}, seed=seed)


def make_participant(pid="P01", seed=7, model=None, completed=()):
    return ParticipantState(id=pid, kind="virtual", seed=seed, model=model or {}, completed=tuple(completed))
