"""Test-double plugins for loading, validating and planning protocols.

A fake method with an Options model (and a cross-field check), a
ParticipantModel, fake devices, a fake world, criterion and metric, and a
``validate_protocol`` hook; install them with :func:`fake_plugin_manager`.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

from softlab.api import Criterion, Method, Metric, TrialResult, World
from softlab.errors import Location, Problem
from softlab.hardware.interfaces import DevicePlugin
from softlab.hookspecs import hookimpl


class _Opts(BaseModel):
    model_config = ConfigDict(extra="forbid")


class FakeMethod(Method):
    """Pushes a box with a force between f_min and f_max."""

    name = "fake_push"
    summary = "a fake method for protocol tests"
    roles = {"arm": "Arm", "ft": "ForceTorqueSensor"}

    class Options(_Opts):
        f_min: float = Field(1.0, gt=0, description="N, lowest force")
        f_max: float = Field(10.0, gt=0, description="N, highest force")
        mode: str = Field("ep", pattern="^(ep|sp)$", description="contact model")

        @model_validator(mode="after")
        def _range(self):
            if self.f_min >= self.f_max:
                raise ValueError(f"f_min ({self.f_min}) must be below f_max ({self.f_max})")
            return self

    class ParticipantModel(_Opts):
        skill: float = Field(0.5, ge=0, le=1, description="initial skill")
        learning_rate: float = Field(0.1, ge=0, description="per trial")

    def run_trial(self, ctx):
        return TrialResult(success=True)


class FakeArm(DevicePlugin):
    kind = "arm"
    name = "fake_arm"
    summary = "a fake arm"
    backends = ("sim", "real")

    class Options(_Opts):
        host: str = "127.0.0.1"
        port: int = Field(9090, ge=1, le=65535)


class FakeFT(DevicePlugin):
    kind = "sensor"
    name = "fake_ft"
    summary = "a fake force/torque sensor (sim only)"
    backends = ("sim",)

    class Options(_Opts):
        rate_hz: float = Field(1000.0, gt=0, description="Hz")


class FakeWorld(World):
    name = "fake_table"
    summary = "a fake world"

    class Options(_Opts):
        friction: float = Field(0.5, ge=0)

    def step(self, dt):
        pass


class FakeCriterion(Criterion):
    name = "held"
    summary = "held long enough"

    class Options(_Opts):
        seconds: float = Field(6.0, gt=0)

    def evaluate(self, result, streams, trial):
        return True


class FakeMetric(Metric):
    name = "duration"
    summary = "trial duration"

    def evaluate(self, result, streams, trial):
        return {}


class FakePlugin:
    """The hook implementations."""

    @hookimpl
    def register_methods(self, register):
        register(FakeMethod)

    @hookimpl
    def register_arms(self, register):
        register(FakeArm)

    @hookimpl
    def register_sensors(self, register):
        register(FakeFT)

    @hookimpl
    def register_worlds(self, register):
        register(FakeWorld)

    @hookimpl
    def register_criteria(self, register):
        register(FakeCriterion)

    @hookimpl
    def register_metrics(self, register):
        register(FakeMetric)

    @hookimpl
    def validate_protocol(self, protocol):
        # a plugin-level rule: the fake method cannot run a phase called "forbidden"
        out = []
        if protocol.method.plugin != "fake_push":
            return out
        for i, ph in enumerate(protocol.phases):
            if ph.name == "forbidden":
                out.append(Problem("fake_push cannot run a phase named 'forbidden'",
                                   Location(path=("phases", i, "name")), "rename the phase"))
        return out


def fake_plugin_manager():
    from softlab.plugins import PluginManager

    pm = PluginManager(load_entry_points=False)
    pm.add(FakePlugin(), name="fakes")
    return pm


GOOD = """\
format: 1
name: push_study
rig:
  backend: sim
  devices:
    arm: {plugin: fake_arm}
    ft: {plugin: fake_ft, options: {rate_hz: 500}}
world: {plugin: fake_table}
method: {plugin: fake_push, options: {f_min: 2, f_max: 8}}
variables:
  method: {levels: [EP, SP]}
  box: {levels: [small, large]}
participants: {kind: virtual, count: 4, model: {skill: 0.3}}
counterbalance: {variable: method, scheme: alternating}
blinding: {variables: [method], codes: auto}
phases:
  - name: training
    cross: [method]
    levels: {box: [large]}
    repetitions: 2
    order: alternating
  - name: test
    repetitions: 1
    order: blocked
success: {plugin: held, options: {seconds: 6}}
metrics: [{plugin: duration}]
streams: {wrench: {rate_hz: 500}}
seed: 7
"""
