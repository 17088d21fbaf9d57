"""The ``cooperative_transport`` method: one human-robot cooperative transport per trial (thesis §4.4).

The method sees the rig's devices only (``ctx.devices``, never the world):
``arm`` and ``ft``, and where the rig has them ``box`` (motion capture),
``operator`` (the virtual operator, sim only) and ``contact`` (the patch's
corners, sim only). Per trial (:class:`.trial.Trial`, a small state
machine): tell the operator the task, tare the F/T sensor, then run the
force controller with inner velocity loop (Fig. 4.3) at
``rate_hz`` through ``ctx.control_loop``. Every cycle reads the F/T sensor,
calls ``ForceController.step`` (Alg. 1 for ``sp``, Alg. 2 for ``ep``; the
controller's twist is in the patch frame) and commands the arm with the twist
rotated into the base frame. States: approach → contact → transport → place.

The trial ends when the operator has placed the box (the virtual operator
says so in simulation; on a real rig, when the plate has rested within the
placement tolerance of the task's displacement), or at ``timeout_s``.

Faults (stale F/T data, a stale pose, a lost link, a limit hit): the same
cycle commands a zero twist, the trial gets a ``fault`` event with the cycle
of the fault and of the zero twist, the ``faults`` metric and success False;
the loop then stops (the controller is latched until reset) and the engine
applies the fault policy. A fault that ends the loop itself (watchdog, an
exception that is not a DeviceFault) still leaves every sample taken in the
store. Streams are decimated to ``record_rate_hz`` for the store.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from softlab.api import Method, TrialResult
from softlab.errors import SoftlabError

from .controller import ControllerOptions

CONTROLLERS = ("sp", "ep")


class TaskOptions(BaseModel):
    """One transport task: where the box starts and what the operator must do with it (world frame)."""

    model_config = ConfigDict(extra="forbid")
    displacement: list[float] = Field(min_length=3, max_length=3, description="m, [x right, y up, z towards the operator]")
    rotation_deg: float = Field(0.0, ge=-180, le=180, description="deg, rotation about rotation_axis")
    rotation_axis: list[float] = Field([0.0, 1.0, 0.0], min_length=3, max_length=3, description="world axis of the rotation")
    description: str = ""

    @field_validator("rotation_axis")
    @classmethod
    def _axis(cls, v: list[float]) -> list[float]:
        if math.sqrt(sum(x * x for x in v)) < 1e-9:
            raise ValueError("rotation_axis must not be zero")
        return v


def _default_tasks() -> dict[str, TaskOptions]:
    return {
        "x": TaskOptions(displacement=[0.5, 0.0, 0.0], description="i) 50 cm lateral, along x"),
        "y": TaskOptions(displacement=[0.0, 0.5, 0.0], description="ii) 50 cm vertical ascent, along y"),
        "z": TaskOptions(displacement=[0.0, 0.0, 0.5], description="iii) 50 cm towards the operator, along z"),
        "pick_and_place": TaskOptions(
            displacement=[0.47, -0.27, 0.0], rotation_deg=35.0,
            description="27 cm below, 47 cm right, rotated 35 deg about the vertical",
        ),
    }


class TransportOptions(BaseModel):
    """Options of the cooperative_transport method."""

    model_config = ConfigDict(extra="forbid")
    controller: ControllerOptions = Field(default_factory=ControllerOptions, description="force controller (SP and EP)")
    rate_hz: float = Field(1000.0, gt=0, le=10000, description="Hz, control rate")
    tasks: dict[str, TaskOptions] = Field(default_factory=_default_tasks, description="task name -> task")
    task: str = Field("x", description="task when the protocol has no task variable")
    controller_variable: str = Field("controller", description="variable whose level (sp | ep) picks the controller")
    task_variable: str = Field("task", description="variable whose level names the task")
    default_controller: Literal["sp", "ep"] = "ep"
    record_rate_hz: float = Field(100.0, gt=0, le=1000, description="Hz, rate of the recorded streams")
    timeout_s: float = Field(120.0, gt=0, description="s, a trial longer than this ends as 'timeout'")
    contact_force: float | None = Field(
        None, gt=0, description="N, normal force that counts as contact (default: the controller's f_min / 2)"
    )
    place_tolerance: float = Field(0.02, gt=0, description="m, real rigs: plate within this of the target ends the trial")
    place_hold_s: float = Field(1.0, gt=0, description="s, real rigs: how long the plate must rest there")
    normal: list[float] = Field([0.0, 0.0, 1.0], min_length=3, max_length=3, description="contact normal in the patch frame")

    @model_validator(mode="after")
    def _task_known(self) -> "TransportOptions":
        if self.task not in self.tasks:
            raise ValueError(f"task '{self.task}' is not among tasks: {sorted(self.tasks)}")
        return self

    @field_validator("normal")
    @classmethod
    def _unit_normal(cls, v: list[float]) -> list[float]:
        # the controller divides by |n|: a zero normal faulted every trial at its first cycle
        n = math.sqrt(sum(x * x for x in v))
        if not math.isfinite(n) or n < 1e-6:
            raise ValueError(f"the contact normal {v} has no direction (length {n:.3g}); give a non-zero vector")
        return v


class CooperativeTransport(Method):
    """Human-robot cooperative transport with Single Point (Alg. 1) or Extended Patch (Alg. 2) control (ch. 4)."""

    name = "cooperative_transport"
    summary = "Cooperative transport of a box on a compliant patch: SP (Alg. 1) vs EP (Alg. 2) force control"
    Options = TransportOptions
    # required; the optional roles (box, operator, contact) are checked by the trial when present
    roles: ClassVar[dict[str, str]] = {"arm": "Arm", "ft": "ForceTorqueSensor"}

    @classmethod
    def metric_names(cls, options):
        from .metrics import TRANSPORT_METRICS

        return (*TRANSPORT_METRICS, "faults", "fault_latency_cycles", "missed_deadlines")

    # -- levels ------------------------------------------------------------------
    def controller_of(self, trial: Any) -> str:
        o = self.options
        level = str(trial.levels.get(o.controller_variable, o.default_controller)).lower()
        if level not in CONTROLLERS:
            # validate_protocol refuses such levels; reaching here is a configuration error, not a device fault
            raise SoftlabError(f"controller level '{level}' is not sp or ep")
        return level

    def task_of(self, trial: Any) -> tuple[str, TaskOptions]:
        o = self.options
        name = str(trial.levels.get(o.task_variable, o.task))
        if name not in o.tasks:
            raise SoftlabError(f"task '{name}' is not among {sorted(o.tasks)}")
        return name, o.tasks[name]

    # -- one trial -----------------------------------------------------------------
    def run_trial(self, ctx: Any) -> TrialResult:
        """One transport through ``ctx.devices`` only: the state machine of :class:`.trial.Trial`."""
        from .trial import Trial

        return Trial(self, ctx).run()

    # -- tables ----------------------------------------------------------------------
    def summarize(self, trials: Any, protocol: Any) -> dict:
        # called on an instance without options (softlab show): everything comes from the protocol
        from .tables import summarize

        return summarize(trials, protocol)
