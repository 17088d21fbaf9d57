"""Fakes that exercise the engine: a point-mass world, a velocity arm, a force/torque sensor, a method.

Importable as a plugin module (``SOFTLAB_EXTRA_PLUGINS=fakes_engine`` with
tests/ on PYTHONPATH) so a ``softlab run`` subprocess can use them, and
registered in-process by the fixtures in tests/engine/conftest.py.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from softlab.api import Method, TrialResult, World
from softlab.errors import DeviceFault
from softlab.hardware.interfaces import DevicePlugin
from softlab.hookspecs import hookimpl


class _Opts(BaseModel):
    model_config = ConfigDict(extra="forbid")


class FakeWorld(World):
    """A point mass that follows the commanded velocity (x += v dt) and a spring wall at x = wall."""

    name = "fake_world"
    summary = "point mass following a commanded twist; spring wall for forces"
    dt = 1e-3

    class Options(_Opts):
        wall: float = Field(10.0, description="m, wall position along x")
        stiffness: float = Field(100.0, description="N/m")

    def __init__(self, options=None, seed: int = 0):
        super().__init__(options, seed)
        self.x = np.zeros(3)
        self.v = np.zeros(6)
        self.steps = 0
        self.resets = 0

    def reset(self, trial, participant) -> None:
        self.x = np.zeros(3)
        self.v = np.zeros(6)
        self.resets += 1

    def step(self, dt: float) -> None:
        self.x = self.x + self.v[:3] * dt
        self.steps += 1

    def force(self) -> np.ndarray:
        pen = self.x[0] - self.options.wall
        f = np.zeros(6)
        if pen > 0:
            f[0] = -self.options.stiffness * pen
        return f


class FakeArmDevice:
    def __init__(self, world: FakeWorld | None):
        self.world = world
        self.commands: list[np.ndarray] = []
        self.safe_calls = 0
        self.closed = False
        self._x = np.zeros(3)

    def command_twist(self, twist) -> None:
        tw = np.asarray(twist, dtype=float).copy()
        self.commands.append(tw)
        if self.world is not None:
            self.world.v = tw

    def pose(self):
        T = np.eye(4)
        T[:3, 3] = self.world.x if self.world is not None else self._x
        return T

    def safe_state(self) -> None:
        self.safe_calls += 1
        if self.world is not None:
            self.world.v = np.zeros(6)

    def close(self) -> None:
        self.closed = True


class FakeArm(DevicePlugin):
    kind = "arm"
    name = "fake_arm"
    summary = "fake velocity arm (moves the fake world's point mass)"
    backends = ("sim", "real")
    instances: list = []

    @classmethod
    def build(cls, options, backend, world, role):
        dev = FakeArmDevice(world)
        cls.instances.append(dev)
        return dev


class FakeFTDevice:
    def __init__(self, world):
        self.world = world
        self.bias = np.zeros(6)
        self.override: np.ndarray | None = None

    def read(self):
        f = self.override if self.override is not None else (self.world.force() if self.world is not None else np.zeros(6))
        return f - self.bias, 0.0

    def tare(self) -> None:
        self.bias = self.read()[0] + self.bias

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        pass


class FakeFT(DevicePlugin):
    kind = "sensor"
    name = "fake_ft"
    summary = "fake force/torque sensor (spring wall of the fake world)"
    backends = ("sim", "real")
    instances: list = []

    @classmethod
    def build(cls, options, backend, world, role):
        dev = FakeFTDevice(world)
        cls.instances.append(dev)
        return dev


class FakeMethod(Method):
    """Moves the arm for a few ticks, records pose and force, decides success from its rng and practice."""

    name = "fake_method"
    summary = "engine test method"
    roles = {"arm": "Arm", "ft": "ForceTorqueSensor"}

    class Options(_Opts):
        ticks: int = Field(20, description="control-loop ticks per trial")
        rate_hz: float = Field(100.0, description="Hz")
        speed: float = Field(0.05, description="m/s along x")
        sleep_s: float = Field(0.0, description="real seconds slept per trial (crash tests)")
        fail_trials: list[int] = Field(default_factory=list, description="trials whose first tries fault")
        fail_times: int = Field(1, description="how many tries of those trials fault")
        fail_at_tick: int = Field(-1, description="fault at this control-loop tick (-1: before the loop)")
        ask: bool = Field(False, description="ask the operator a question each trial")
        checkpoints: int = Field(0, description="extra checkpoints (with 1 ms virtual waits)")
        record_rows: int = Field(1, description="rows per record() call")
        step_sleep_s: float = Field(0.0, description="real seconds slept in every control-loop step")

    #: tests set this to ``fn(ctx, i)``: called before each extra checkpoint (to block, pause, abort ...)
    on_checkpoint = None

    def setup(self, run):
        self.setups = getattr(self, "setups", 0) + 1

    def run_trial(self, ctx) -> TrialResult:
        o = ctx.options
        arm, ft = ctx.devices["arm"], ctx.devices["ft"]
        ctx.state("move")
        failing = ctx.trial.index in o.fail_trials and ctx.attempt < o.fail_times
        if failing and o.fail_at_tick < 0:
            raise DeviceFault(f"injected fault in trial {ctx.trial.index}", device="arm")
        if o.sleep_s:
            time.sleep(o.sleep_s / 2)
        answer = ctx.ask("ready?", ["yes", "no"], default="yes") if o.ask else None
        for i in range(o.checkpoints):
            if FakeMethod.on_checkpoint is not None:
                FakeMethod.on_checkpoint(ctx, i)
            ctx.checkpoint()
            ctx.clock.sleep(1e-3)

        def step(tick):
            if o.step_sleep_s:
                time.sleep(o.step_sleep_s)
            if failing and tick.index == o.fail_at_tick:
                raise DeviceFault(f"injected fault at tick {tick.index}", device="ft")
            arm.command_twist([o.speed, 0, 0, 0, 0, 0])
            wrench, _ = ft.read()
            x = arm.pose()[:3, 3]
            ctx.record("pose", {"x": np.full(o.record_rows, x[0]), "fx": np.full(o.record_rows, wrench[0])},
                       t=np.full(o.record_rows, tick.t))
            return True

        stats = ctx.control_loop(step, o.rate_hz, max_ticks=o.ticks)
        if o.sleep_s:
            time.sleep(o.sleep_s / 2)
        practice = len(ctx.participant.completed)
        draw = float(ctx.rng.random())
        p = min(0.95, 0.3 + 0.1 * practice + 0.2 * float(ctx.participant.model.get("skill", 0.0)))
        x = float(arm.pose()[0, 3])
        return TrialResult(
            success=draw < p, outcome="held" if draw < p else "dropped",
            metrics={"draw": draw, "practice": practice, "x": x, "ticks": stats.ticks},
            data={"answer": answer} if answer is not None else {},
        )

    def answer_questionnaire(self, questionnaire, participant) -> dict:
        rng = np.random.default_rng(participant.seed)
        out = {}
        for it in questionnaire.items:
            if it.type in ("likert", "bipolar"):
                out[it.id] = int(rng.integers(1, it.points + 1))
            elif it.type == "categorical":
                out[it.id] = it.choices[int(rng.integers(len(it.choices)))]
            else:
                out[it.id] = f"{len(participant.completed)} trials"
        return out

    def summarize(self, trials, protocol) -> dict:
        done = trials[trials["status"] == "done"]
        return {"mean_draw": {"all": float(done["m.draw"].mean()) if len(done) else None}}


@hookimpl
def register_arms(register):
    register(FakeArm)


@hookimpl
def register_sensors(register):
    register(FakeFT)


@hookimpl
def register_worlds(register):
    register(FakeWorld)


@hookimpl
def register_methods(register):
    register(FakeMethod)


PROTOCOL = """\
format: 1
name: fake-run
rig:
  name: fake-rig
  devices:
    arm: {{plugin: fake_arm}}
    ft: {{plugin: fake_ft}}
world: {{plugin: fake_world}}
method:
  plugin: fake_method
  options: {method_options}
participants: {{kind: {kind}, count: {participants}, model: {{skill: 0.5}}}}
variables:
  speed: {{levels: [slow, fast]}}
phases:
{phases}
streams:
  pose: {{rate_hz: 100}}
success: {{plugin: {success}}}
metrics:
  - plugin: duration
safety:
  max_linear_velocity: 0.5
faults: {{policy: {policy}, retries: {retries}}}
seed: 7
{extra}"""


def protocol_text(method_options: str = "{}", participants: int = 2, reps: int = 2, policy: str = "retry",
                  retries: int = 2, extra: str = "", success: str = "result", phases: str | None = None,
                  kind: str = "virtual") -> str:
    phases = phases or f"  - name: train\n    repetitions: {reps}"
    return PROTOCOL.format(method_options=method_options, participants=participants, policy=policy,
                           retries=retries, extra=extra, success=success, phases=phases, kind=kind)
