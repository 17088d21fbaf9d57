"""The ``cooperative_transport`` method: one human-robot cooperative transport per trial (thesis §4.4).

Per trial: reset the world (simulation) with the trial's task, tare the F/T
sensor, then run the force controller with inner velocity loop (Fig. 4.3) at
``rate_hz`` through ``ctx.control_loop``. Every cycle reads the F/T sensor,
calls ``ForceController.step`` (Alg. 1 for ``sp``, Alg. 2 for ``ep``; the
controller's twist is in the patch frame) and commands the arm with the twist
rotated into the base frame. States: approach → contact → transport → place.

The trial ends when the operator has placed the box (the virtual operator
says so in simulation; on a real rig, when the plate has rested within the
placement tolerance of the task's displacement), or at ``timeout_s``.

Faults (stale F/T data, a limit hit): the same cycle commands a zero twist,
the trial gets a ``fault`` event with the cycle of the fault and of the zero
twist, the ``faults`` metric and success False; the loop then stops (the
controller is latched until reset). Streams are decimated to
``record_rate_hz`` for the store.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from softlab.engine.api import Method, TrialResult
from softlab.errors import DeviceFault

from .controller import ControllerOptions
from .metrics import transport_metrics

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


class _Buffers:
    """Decimated samples of one trial, kept for the metrics and flushed to ctx.record in chunks."""

    STREAMS = {
        "wrench": ("fx", "fy", "fz", "mx", "my", "mz"),
        "twist": ("vx", "vy", "vz", "wx", "wy", "wz"),
        "plate": ("x", "y", "z", "rx", "ry", "rz"),
        "status": ("moving", "f_n", "p_min", "fault"),
        "box": ("x", "y", "z", "detach_x", "detach_y", "err_pos", "err_ang", "corners"),
    }

    def __init__(self, ctx: Any, with_box: bool, chunk: int = 50):
        self.ctx = ctx
        self.names = [n for n in self.STREAMS if with_box or n != "box"]
        self.rows: dict[str, list] = {n: [] for n in self.names}
        self.t: list[float] = []
        self.flushed = 0
        self.chunk = chunk

    def add(self, t: float, **rows: Any) -> None:
        self.t.append(t)
        for n in self.names:
            self.rows[n].append(rows[n])
        if len(self.t) - self.flushed >= self.chunk:
            self.flush()

    def flush(self) -> None:
        lo, hi = self.flushed, len(self.t)
        if hi <= lo:
            return
        t = np.asarray(self.t[lo:hi])
        for n in self.names:
            data = np.asarray(self.rows[n][lo:hi], float)
            self.ctx.record(n, {c: data[:, i] for i, c in enumerate(self.STREAMS[n])}, t=t)
        self.flushed = hi

    def streams(self) -> dict[str, dict[str, np.ndarray]]:
        t = np.asarray(self.t, float)
        out = {}
        for n in self.names:
            data = np.asarray(self.rows[n], float).reshape(len(self.t), len(self.STREAMS[n]))
            out[n] = {"t": t, **{c: data[:, i] for i, c in enumerate(self.STREAMS[n])}}
        return out


def _rotvec(R: np.ndarray) -> tuple[float, float, float]:
    c = max(-1.0, min(1.0, (R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0))
    ang = math.acos(c)
    v = (R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])
    s = math.sin(ang)
    k = 0.5 if s < 1e-9 else ang / (2 * s)
    return (v[0] * k, v[1] * k, v[2] * k)


class CooperativeTransport(Method):
    """Human-robot cooperative transport with Single Point (Alg. 1) or Extended Patch (Alg. 2) control (ch. 4)."""

    name = "cooperative_transport"
    summary = "Cooperative transport of a box on a compliant patch: SP (Alg. 1) vs EP (Alg. 2) force control"
    Options = TransportOptions
    roles: ClassVar[dict[str, str]] = {"arm": "Arm", "ft": "ForceTorqueSensor"}

    # -- levels ------------------------------------------------------------------
    def controller_of(self, trial: Any) -> str:
        o = self.options
        level = str(trial.levels.get(o.controller_variable, o.default_controller)).lower()
        if level not in CONTROLLERS:
            raise DeviceFault(f"controller level '{level}' is not sp or ep", kind="config")
        return level

    def task_of(self, trial: Any) -> tuple[str, TaskOptions]:
        o = self.options
        name = str(trial.levels.get(o.task_variable, o.task))
        if name not in o.tasks:
            raise DeviceFault(f"task '{name}' is not among {sorted(o.tasks)}", kind="config")
        return name, o.tasks[name]

    # -- one trial -----------------------------------------------------------------
    def run_trial(self, ctx: Any) -> TrialResult:
        from .controller import ForceController
        from .operator import TaskPath

        o = self.options
        ctrl_name = self.controller_of(ctx.trial)
        task_name, task = self.task_of(ctx.trial)
        world = ctx.world
        sim = getattr(world, "sim", None)
        if world is not None and hasattr(world, "reset"):
            depth = world.options.box.size[2]
            path = TaskPath(
                start=(0.0, 0.0, depth / 2 + 0.0),
                displacement=tuple(task.displacement),
                rotation_axis=tuple(task.rotation_axis),
                rotation=math.radians(task.rotation_deg),
            )
            world.reset(ctx.trial, ctx.participant, task=path, start=path.start)
        arm, ft = ctx.devices["arm"], ctx.devices["ft"]
        arm.command_twist(np.zeros(6))
        ft.tare()
        controller = ForceController(o.controller, ctrl_name, rate_hz=o.rate_hz)
        normal = np.asarray(o.normal, float)
        contact_force = o.contact_force or o.controller.f_min / 2.0
        decim = max(1, int(round(o.rate_hz / o.record_rate_hz)))
        buf = _Buffers(ctx, with_box=sim is not None)
        operator = getattr(world, "operator", None)
        # the box's goal pose, for the placement errors recorded at 100 Hz
        goal = ((operator.task.target(), operator.task.target_rotation() @ operator.R0)
                if operator is not None else None)
        target = np.asarray(task.displacement, float)
        st: dict[str, Any] = {
            "state": "approach", "t_contact": None, "t_start": None, "t_end": None, "faults": 0,
            "fault_kind": "", "fault_cycle": None, "zero_cycle": None, "p0": None, "rest": 0.0, "done": False,
        }
        ctx.state("approach")
        zero = np.zeros(6)
        dt = 1.0 / o.rate_hz

        def set_state(name: str) -> None:
            st["state"] = name
            ctx.state(name)

        def step(tick: Any) -> bool:
            t = tick.t
            pose = arm.pose()
            R = pose[:3, :3]
            try:
                wrench, stamp = ft.read()
                twist = controller.step(wrench, normal, stamp)
                # both halves into the base frame in one product: R [v w]
                cmd = (R @ twist.reshape(2, 3).T).T.ravel()
                arm.command_twist(cmd)
            except DeviceFault as exc:
                # the same cycle commands a zero twist, then the trial stops
                try:
                    arm.command_twist(zero)
                except DeviceFault:
                    pass
                st["faults"] += 1
                st["fault_kind"] = exc.kind
                st["fault_cycle"] = tick.index
                st["zero_cycle"] = tick.index
                ctx.event("fault", str(exc), fault_kind=exc.kind, device=exc.device, cycle=tick.index,
                          zero_twist_cycle=tick.index, state=st["state"])
                wrench, cmd = np.zeros(6), zero
                st["done"] = True
            diag = controller.last
            f_n = diag.f_n
            if st["p0"] is None:
                st["p0"] = pose[:3, 3].copy()
            # the state machine
            s = st["state"]
            if s == "approach" and f_n >= contact_force:
                st["t_contact"] = t
                set_state("contact")
            elif s == "contact":
                started = operator.started if operator is not None else (
                    float(np.linalg.norm(pose[:3, 3] - st["p0"])) > 0.005)
                if started:
                    st["t_start"] = operator.t_start if operator is not None and operator.t_start is not None else t
                    set_state("transport")
            elif s == "transport":
                if operator is not None and operator.phase >= 1.0:
                    set_state("place")
                elif operator is None and float(np.linalg.norm(pose[:3, 3] - st["p0"] - target)) < o.place_tolerance:
                    set_state("place")
            elif s == "place":
                if operator is not None:
                    if operator.done:
                        st["t_end"] = t
                        st["done"] = True
                else:
                    speed = float(np.linalg.norm(cmd[:3]))
                    st["rest"] = st["rest"] + dt if speed < 0.002 else 0.0
                    if st["rest"] >= o.place_hold_s:
                        st["t_end"] = t
                        st["done"] = True
            if tick.index % decim == 0 or st["done"]:
                moving = 1.0 if st["state"] in ("transport", "place") and st["t_end"] is None else 0.0
                rv = _rotvec(R)
                rows = {
                    "wrench": tuple(wrench),
                    "twist": tuple(cmd),
                    "plate": (pose[0, 3], pose[1, 3], pose[2, 3], rv[0], rv[1], rv[2]),
                    "status": (moving, f_n, diag.p_min, float(st["faults"])),
                }
                if sim is not None:
                    ax, ay = sim.detachment()
                    err, ang = (math.nan, math.nan)
                    xb = sim.x_b
                    if goal is not None:
                        err = float(np.linalg.norm(xb - goal[0]))
                        ang = math.sqrt(sum(c * c for c in _rotvec(goal[1] @ sim.R_b.T)))
                    rows["box"] = (xb[0], xb[1], xb[2], ax, ay, err, ang, float(sum(sim.in_contact)))
                buf.add(t, **rows)
            return not st["done"]

        max_ticks = int(math.ceil(o.timeout_s * o.rate_hz))
        stats = ctx.control_loop(step, rate_hz=o.rate_hz, max_ticks=max_ticks)
        try:
            arm.command_twist(zero)
        except DeviceFault:
            pass
        buf.flush()
        streams = buf.streams()
        metrics = transport_metrics(streams)
        t_start, t_end = st["t_start"], st["t_end"]
        if t_start is not None and t_end is not None:
            metrics["completion_time"] = float(t_end - t_start)
        metrics["faults"] = float(st["faults"])
        if st["fault_cycle"] is not None:
            metrics["fault_latency_cycles"] = float(st["zero_cycle"] - st["fault_cycle"])
        metrics["missed_deadlines"] = float(getattr(stats, "missed_deadlines", 0) or 0)
        timed_out = not st["done"]
        contact_kept = metrics.get("min_corners_in_contact", 1.0) >= 1.0
        if st["faults"]:
            outcome, success = f"fault: {st['fault_kind']}", False
        elif timed_out:
            outcome, success = "timeout", False
        elif not contact_kept:
            outcome, success = "contact lost", False
        else:
            outcome, success = "placed", True
        data = {"controller": ctrl_name, "task": task_name}
        if operator is not None:
            data["operator"] = {k: (round(v, 6) if isinstance(v, float) else v)
                                for k, v in world.params.to_dict().items() if not isinstance(v, tuple)}
        return TrialResult(success=success, outcome=outcome, metrics=metrics, data=data)

    # -- tables ----------------------------------------------------------------------
    def summarize(self, trials: Any, protocol: Any) -> dict:
        # called on an instance without options (softlab show): everything comes from the protocol
        from .tables import summarize

        return summarize(trials, protocol)
