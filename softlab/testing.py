"""Opt-in pytest fixtures for plugin authors: ``pytest_plugins = ["softlab.testing"]`` in a conftest.

Nothing here loads unless a test suite asks for it, so installing softlab
never changes anyone's pytest runs.

Fixtures (defined when pytest is importable; ``FakeTrialContext`` needs only softlab):

- ``softlab_plugins``: an empty PluginManager installed as softlab's
  process-wide manager for the test (add your plugin module with
  ``softlab_plugins.add(module, name=...)``); the previous one is restored.
- ``softlab_store``: a fresh store path in the test's tmp dir (also exported
  as ``SOFTLAB_STORE``).
- ``softlab_fake_context``: a factory of minimal TrialContexts on a virtual
  clock, recording into memory (``ctx.recorded[stream]``, ``ctx.events``,
  ``ctx.states``), to unit-test a method's ``run_trial`` without an engine.
- ``softlab_run``: runs a protocol file headless through the real engine and
  returns ``(run_id, reader)`` where reader is a ``StoreReader``.
"""

from __future__ import annotations

from typing import Any, Callable

try:  # FakeTrialContext serves benchmarks too: a plain install (no pytest) imports it, without the fixtures
    import pytest
except ImportError:
    pytest = None

from softlab.api import LoopStats, ParticipantState, Tick, TrialContext, TrialSpec
from softlab.hardware.clock import VirtualClock
from softlab.plugins import PluginManager, get_plugin_manager, set_plugin_manager


class FakeTrialContext(TrialContext):
    """A TrialContext without an engine: virtual clock, in-memory records, scripted answers."""

    def __init__(
        self,
        trial: TrialSpec | None = None,
        devices: dict | None = None,
        world: Any = None,
        options: Any = None,
        answers: dict[str, str] | None = None,
        participant: ParticipantState | None = None,
    ):
        import numpy as np

        self.trial = trial or TrialSpec(index=0, phase="test", participant="P01", levels={}, codes={}, seed=1)
        self.participant = participant or ParticipantState(
            id=self.trial.participant, kind="virtual", seed=self.trial.seed, model={}
        )
        self.devices = devices or {}
        self.world = world
        stepper = getattr(world, "stepper", None)
        self.clock = VirtualClock(step=(stepper() if callable(stepper) else world.step) if world is not None else None)
        self.rng = np.random.default_rng(self.trial.seed)
        self.options = options
        self.protocol = None
        self.attempt = 0
        self.answers = answers or {}
        self.recorded: dict[str, list] = {}
        self.events: list[dict] = []
        self.states: list[str] = []

    def record(self, stream: str, samples: Any, t: Any = None) -> None:
        self.recorded.setdefault(stream, []).append((t if t is not None else self.clock.now(), samples))

    def control_loop(self, step: Callable[[Tick], Any], rate_hz: float, duration=None, max_ticks=None, on_fault=None,
                     batch=None):
        dt = 1.0 / rate_hz
        stats = LoopStats()
        limit = max_ticks if max_ticks is not None else (int(round(duration * rate_hz)) if duration else None)
        i = 0
        while limit is None or i < limit:
            tick = Tick(index=i, t=self.clock.now(), dt=dt)
            if batch is not None:  # whole cycles run by the caller, world steps included (softlab.hardware.loops)
                k = batch(tick, (limit if limit is not None else float("inf")) - i)
                if k:
                    self.clock.advance_ticks(k, dt)
                    i += k
                    continue
            out = step(tick)
            self.clock.advance(dt)
            i += 1
            if out is False:
                stats.stopped_by = "step"
                break
        else:
            stats.stopped_by = "max_ticks" if max_ticks is not None else "duration"
        stats.ticks = i
        return stats

    def state(self, name: str) -> None:
        self.states.append(name)

    def event(self, kind: str, message: str = "", **data: Any) -> None:
        self.events.append({"kind": kind, "message": message, "data": data})

    def ask(self, prompt: str, choices=None, default=None) -> str:
        if prompt in self.answers:
            return self.answers[prompt]
        return default if default is not None else (choices[0] if choices else "")

    def checkpoint(self) -> None:
        pass


if pytest is not None:

    @pytest.fixture
    def softlab_plugins():
        previous = get_plugin_manager()
        pm = PluginManager(load_entry_points=False)
        set_plugin_manager(pm)
        try:
            yield pm
        finally:
            set_plugin_manager(previous)

    @pytest.fixture
    def softlab_store(tmp_path, monkeypatch):
        path = tmp_path / "softlab-store.sqlite"
        monkeypatch.setenv("SOFTLAB_STORE", str(path))
        return path

    @pytest.fixture
    def softlab_fake_context():
        return FakeTrialContext

    @pytest.fixture
    def softlab_run(softlab_store):
        def run(protocol_path, seed: int | None = None, backend: str | None = None):
            from softlab.engine.runner import run_protocol
            from softlab.store.read import read_store

            run_id = run_protocol(protocol_path, store=softlab_store, seed=seed, backend=backend)
            return run_id, read_store(softlab_store)

        return run
