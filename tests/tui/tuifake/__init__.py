"""A tiny plugin for the TUI tests: a 1-D spring world, a velocity arm, a 1 kHz force sensor and a method.

Loadable in a subprocess with ``PYTHONPATH=tests/tui SOFTLAB_EXTRA_PLUGINS=tuifake`` (``softlab run`` in a
pseudo-terminal) and in-process with ``PluginManager.add``. The method walks the states the monitor shows
(approach → contact → close → lift), records a 1 kHz force stream and may sleep real time per trial so a
person (or a test) watching the screen can see it run.
"""

from __future__ import annotations

import time

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from softlab.api import Method, TrialResult, World
from softlab.hardware.interfaces import DevicePlugin
from softlab.hookspecs import hookimpl


class _Opts(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SpringWorld(World):
    """A point on a line moved by the commanded velocity; a spring wall at x = wall pushes back."""

    name = "tui_world"
    summary = "1-D point and spring wall (TUI tests)"

    class Options(_Opts):
        wall: float = Field(0.01, description="m, wall position")
        stiffness: float = Field(500.0, description="N/m")

    def __init__(self, options=None, seed: int = 0):
        super().__init__(options, seed)
        self.x = 0.0
        self.v = 0.0

    def reset(self, trial, participant) -> None:
        self.x, self.v = 0.0, 0.0

    def step(self, dt: float) -> None:
        self.x += self.v * dt

    def force(self) -> float:
        return -self.options.stiffness * max(0.0, self.x - self.options.wall)


class _Arm:
    def __init__(self, world):
        self.world = world

    def command_twist(self, twist) -> None:
        self.world.v = float(np.asarray(twist, dtype=float)[0])

    def pose(self):
        T = np.eye(4)
        T[0, 3] = self.world.x
        return T

    def safe_state(self) -> None:
        self.world.v = 0.0

    def close(self) -> None:
        pass


class _FT:
    def __init__(self, world):
        self.world = world

    def read(self):
        f = np.zeros(6)
        f[0] = self.world.force()
        return f, 0.0

    def tare(self) -> None:
        pass

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        pass


class TuiArm(DevicePlugin):
    kind = "arm"
    name = "tui_arm"
    summary = "velocity arm of the TUI test world"
    backends = ("sim",)

    @classmethod
    def build(cls, options, backend, world, role):
        return _Arm(world)


class TuiFT(DevicePlugin):
    kind = "sensor"
    name = "tui_ft"
    summary = "force sensor of the TUI test world"
    backends = ("sim",)

    @classmethod
    def build(cls, options, backend, world, role):
        return _FT(world)


class TuiMethod(Method):
    """Approach the wall, press, close, lift; success when the peak force passed a threshold."""

    name = "tui_demo"
    summary = "TUI test method: four states, a 1 kHz force stream"
    roles = {"arm": "Arm", "ft": "ForceTorqueSensor"}

    class Options(_Opts):
        ticks: int = Field(200, description="control ticks per state at 1 kHz")
        wall_s: float = Field(0.0, description="real seconds slept per state (to watch it run)")
        threshold: float = Field(1.0, description="N, peak force for success")

    def run_trial(self, ctx) -> TrialResult:
        o = ctx.options
        arm, ft = ctx.devices["arm"], ctx.devices["ft"]
        speed = 0.05 + 0.05 * float(ctx.rng.random())
        peak = 0.0
        for state, v in (("approach", speed), ("contact", speed / 2), ("close", 0.0), ("lift", -speed)):
            ctx.state(state)

            def step(tick, v=v):
                nonlocal peak
                arm.command_twist([v, 0, 0, 0, 0, 0])
                f = ft.read()[0]
                peak = max(peak, abs(float(f[0])))
                ctx.record("ft", {"fx": np.array([f[0]]), "x": np.array([arm.pose()[0, 3]])}, t=np.array([tick.t]))
                return True

            ctx.control_loop(step, 1000.0, max_ticks=o.ticks)
            if o.wall_s:
                time.sleep(o.wall_s)
            ctx.checkpoint()
        ok = peak >= o.threshold
        return TrialResult(success=ok, outcome="held" if ok else "slipped", metrics={"peak_force": peak})


@hookimpl
def register_arms(register):
    register(TuiArm)


@hookimpl
def register_sensors(register):
    register(TuiFT)


@hookimpl
def register_worlds(register):
    register(SpringWorld)


@hookimpl
def register_methods(register):
    register(TuiMethod)


PROTOCOL = """\
format: 1
name: tui-demo
rig:
  name: tui-rig
  devices:
    arm: {{plugin: tui_arm}}
    ft: {{plugin: tui_ft}}
world: {{plugin: tui_world}}
method:
  plugin: tui_demo
  options: {{ticks: {ticks}, wall_s: {wall_s}}}
participants: {{kind: {kind}, count: 2}}
variables:
  grasp: {{levels: [extended_patch, single_patch]}}
blinding: {blinding}
phases:
  - name: test
    repetitions: {reps}
    instructions: "Hold the handle while the arm moves."
streams:
  ft: {{rate_hz: 1000}}
success: {{plugin: {success}}}
{questionnaires}seed: 3
"""

QUESTIONNAIRE = """\
questionnaires:
  - name: comfort
    when: end_of_participant
    items:
      - {id: ease, text: "The task was easy.", type: likert, points: 5, anchors: [disagree, agree]}
"""


def protocol_text(ticks=200, wall_s=0.0, reps=2, blinded=False, operator=False, questionnaire=False,
                  human=False) -> str:
    """The test protocol; ``human`` participants get their questionnaires from the operator (the monitor)."""
    blinding = "{variables: [grasp]}" if blinded else "null"
    return PROTOCOL.format(ticks=ticks, wall_s=wall_s, reps=reps, blinding=blinding,
                           kind="human" if human else "virtual",
                           success="operator" if operator else "result",
                           questionnaires=QUESTIONNAIRE if questionnaire else "")
