"""TEMPORARY, for bench_ch4_trial only: the cooperative_transport method as it was before the Trial object.

The closure-based run_trial, kept importable for one side-by-side measurement; the old
docstring follows.

The ``cooperative_transport`` method: one human-robot cooperative transport per trial (thesis §4.4).

Per trial: reset the world (simulation) with the trial's task, tare the F/T
sensor, then run the force controller with inner velocity loop (Fig. 4.3) at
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

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from softlab.api import Method, TrialResult
from softlab.errors import DeviceFault, SoftlabError

from softlab_plugins.methods.cooperative_grasp.controller import ControllerOptions
from softlab_plugins.methods.cooperative_grasp.metrics import transport_metrics
from softlab_plugins.methods.cooperative_grasp.rotations import rotvec9 as _rotvec9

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


def _pose_floats(pose: Any) -> tuple:
    """A 4x4 pose as (rotation, 9 floats row-major; position, 3 floats): one tolist() instead of 12 indexings."""
    P = pose.tolist() if type(pose) is np.ndarray else np.asarray(pose, float).tolist()
    (r0, r1, r2, x), (r3, r4, r5, y), (r6, r7, r8, z) = P[0], P[1], P[2]
    return (r0, r1, r2, r3, r4, r5, r6, r7, r8), (x, y, z)


class CooperativeTransportBefore(Method):
    """Human-robot cooperative transport with Single Point (Alg. 1) or Extended Patch (Alg. 2) control (ch. 4)."""

    name = "cooperative_transport_before"
    summary = "Cooperative transport of a box on a compliant patch: SP (Alg. 1) vs EP (Alg. 2) force control"
    Options = TransportOptions
    roles: ClassVar[dict[str, str]] = {"arm": "Arm", "ft": "ForceTorqueSensor"}

    @classmethod
    def metric_names(cls, options):
        from softlab_plugins.methods.cooperative_grasp.metrics import TRANSPORT_METRICS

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
        from softlab_plugins.methods.cooperative_grasp.controller import ForceController
        from softlab_plugins.methods.cooperative_grasp.operator import TaskPath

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
        control = controller.step_floats
        diag = controller.last
        # a tuple: the controller normalises it once and reuses it while the same tuple comes back
        normal = tuple(float(v) for v in o.normal)
        contact_force = o.contact_force or o.controller.f_min / 2.0
        decim = max(1, int(round(o.rate_hz / o.record_rate_hz)))
        buf = _Buffers(ctx, with_box=sim is not None)
        operator = getattr(world, "operator", None)
        # the box's goal pose, for the placement errors recorded at 100 Hz (floats: 9 entries row-major)
        goal = ((tuple(operator.task.target().tolist()),
                 tuple((operator.task.target_rotation() @ operator.R0).reshape(9).tolist()))
                if operator is not None else None)
        tx, ty, tz = (float(v) for v in task.displacement)
        # the trial's state, in the closure's cells (cheaper than a dict in the 1 kHz step)
        state = "approach"
        t_contact = t_start = t_end = fault_cycle = zero_cycle = p0 = None
        faults, fault_kind, rest, done = 0, "", 0.0, False
        ctx.state("approach")
        zero = np.zeros(6)
        dt = 1.0 / o.rate_hz
        place_tol, place_hold = o.place_tolerance, o.place_hold_s
        rot_pos = [(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)]  # the last pose read

        def set_state(name: str) -> None:
            nonlocal state
            state = name
            ctx.state(name)

        def step(tick: Any) -> bool:
            nonlocal state, t_contact, t_start, t_end, fault_cycle, zero_cycle, p0, faults, fault_kind, rest, done
            t = tick.t
            try:
                # the pose too: a robot that stops publishing its state is a fault of this cycle
                (r0, r1, r2, r3, r4, r5, r6, r7, r8), pos = rot_pos[:] = _pose_floats(arm.pose())
                wrench, stamp = ft.read()
                v0, v1, v2, w0, w1, w2 = control(wrench, normal, stamp)
                # both halves into the base frame: R [v w]
                cmd_t = (r0 * v0 + r1 * v1 + r2 * v2, r3 * v0 + r4 * v1 + r5 * v2, r6 * v0 + r7 * v1 + r8 * v2,
                         r0 * w0 + r1 * w1 + r2 * w2, r3 * w0 + r4 * w1 + r5 * w2, r6 * w0 + r7 * w1 + r8 * w2)
                arm.command_twist(np.array(cmd_t))
            except DeviceFault as exc:
                # the same cycle commands a zero twist, then the trial stops
                (r0, r1, r2, r3, r4, r5, r6, r7, r8), pos = rot_pos  # the last pose read
                try:
                    arm.command_twist(zero)
                except DeviceFault:
                    pass
                faults += 1
                fault_kind = exc.kind
                fault_cycle = zero_cycle = tick.index
                ctx.event("fault", str(exc), fault_kind=exc.kind, device=exc.device, cycle=tick.index,
                          zero_twist_cycle=tick.index, state=state)
                wrench, cmd_t = zero, (0.0,) * 6
                done = True
            f_n = diag.f_n
            if p0 is None:
                p0 = pos
            # the state machine
            if state == "approach":
                if f_n >= contact_force:
                    t_contact = t
                    set_state("contact")
            elif state == "contact":
                started = operator.started if operator is not None else (
                    math.dist(pos, p0) > 0.005)
                if started:
                    t_start = operator.t_start if operator is not None and operator.t_start is not None else t
                    set_state("transport")
            elif state == "transport":
                if operator is not None:
                    if operator.phase >= 1.0:
                        set_state("place")
                elif math.dist(pos, (p0[0] + tx, p0[1] + ty, p0[2] + tz)) < place_tol:
                    set_state("place")
            elif state == "place":
                if operator is not None:
                    if operator.done:
                        t_end = t
                        done = True
                else:
                    speed = math.sqrt(cmd_t[0] * cmd_t[0] + cmd_t[1] * cmd_t[1] + cmd_t[2] * cmd_t[2])
                    rest = rest + dt if speed < 0.002 else 0.0
                    if rest >= place_hold:
                        t_end = t
                        done = True
            if tick.index % decim == 0 or done:
                moving = 1.0 if state in ("transport", "place") and t_end is None else 0.0
                rv = _rotvec9(r0, r1, r2, r3, r4, r5, r6, r7, r8)
                rows = {
                    "wrench": tuple(wrench),
                    "twist": cmd_t,
                    "plate": (pos[0], pos[1], pos[2], rv[0], rv[1], rv[2]),
                    "status": (moving, f_n, diag.p_min, float(faults)),
                }
                if sim is not None:
                    ax, ay = sim.detachment()
                    err, ang = (math.nan, math.nan)
                    xb, (b0, b1, b2, b3, b4, b5, b6, b7, b8) = sim._xb, sim._Rb
                    if goal is not None:
                        err = math.dist(xb, goal[0])
                        # G R_b^T: entry (i, j) = row i of G . row j of R_b
                        g0, g1, g2, g3, g4, g5, g6, g7, g8 = goal[1]
                        e = _rotvec9(g0 * b0 + g1 * b1 + g2 * b2, g0 * b3 + g1 * b4 + g2 * b5, g0 * b6 + g1 * b7 + g2 * b8,
                                     g3 * b0 + g4 * b1 + g5 * b2, g3 * b3 + g4 * b4 + g5 * b5, g3 * b6 + g4 * b7 + g5 * b8,
                                     g6 * b0 + g7 * b1 + g8 * b2, g6 * b3 + g7 * b4 + g8 * b5, g6 * b6 + g7 * b7 + g8 * b8)
                        ang = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
                    rows["box"] = (xb[0], xb[1], xb[2], ax, ay, err, ang, float(sum(sim.in_contact)))
                buf.add(t, **rows)
            return not done

        max_ticks = int(math.ceil(o.timeout_s * o.rate_hz))
        try:
            stats = ctx.control_loop(step, rate_hz=o.rate_hz, max_ticks=max_ticks)
        finally:
            # a fault the step does not catch (the loop's watchdog, an exception that is not a
            # DeviceFault) ends the trial here: the samples taken so far still reach the store
            buf.flush()
        try:
            arm.command_twist(zero)
        except DeviceFault:
            pass
        buf.flush()
        streams = buf.streams()
        metrics = transport_metrics(streams)
        if t_start is not None and t_end is not None:
            metrics["completion_time"] = float(t_end - t_start)
        metrics["faults"] = float(faults)
        if fault_cycle is not None:
            metrics["fault_latency_cycles"] = float(zero_cycle - fault_cycle)
        metrics["missed_deadlines"] = float(getattr(stats, "missed_deadlines", 0) or 0)
        timed_out = not done
        contact_kept = metrics.get("min_corners_in_contact", 1.0) >= 1.0
        if faults:
            outcome, success = f"fault: {fault_kind}", False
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
        from softlab_plugins.methods.cooperative_grasp.tables import summarize

        return summarize(trials, protocol)
