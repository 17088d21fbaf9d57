"""One cooperative-transport trial as a small state machine: approach → contact → transport → place (thesis §4.4).

:class:`Trial` holds what one trial of the ``cooperative_transport`` method
needs, and sees the rig through ``ctx.devices`` only:

- ``arm`` (an Arm) and ``ft`` (a ForceTorqueSensor): every cycle;
- ``box`` (optional, e.g. ``mocap_pose``): the box's pose, at the recording
  rate, for the ``box`` stream (detachment angles of patch and box face,
  placement error from the goal);
- ``operator`` (optional, ``virtual_operator``, sim only): told the task at the
  start; says when the operator started, finished the path and let go, and
  where the goal is;
- ``contact`` (optional, ``patch_contact``, sim only): the patch corners in
  contact, recorded with the box.

Without an operator (a real rig) the trial starts when the plate has moved
5 mm from where it was at contact, goes to ``place`` when the plate is within
``place_tolerance`` of the task's displacement, and ends when the commanded
speed has stayed under 2 mm/s for ``place_hold_s``; the goal of the box is
then its first pose displaced by the task.

:meth:`Trial.step` is the control loop's per-cycle callable (the 1 kHz hot
path): read the plate's pose and the F/T sensor, call
``ForceController.step_floats`` (Alg. 1 or 2; the twist in the patch frame),
command the twist rotated into the base frame R [v w], then the current
phase's method decides whether the state changes; one row in ``record_every``
cycles is recorded. A DeviceFault in a cycle commands a zero twist in that
same cycle and ends the trial (:meth:`Trial.fault`). In simulation, where it
is exactly this path, the cycles between records run many at a time in C
(:mod:`.batch`; ``SOFTLAB_CH4_BATCH=0`` switches it off); a cycle a batch
began and left to Python is finished by :meth:`Trial._finish`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from softlab.api import TrialResult
from softlab.errors import DeviceFault, SoftlabError

from .metrics import transport_metrics
from .rotations import rotvec9 as _rotvec9


class _Buffers:
    """Decimated samples of one trial, kept for the metrics and flushed to ctx.record in chunks."""

    STREAMS = {
        "wrench": ("fx", "fy", "fz", "mx", "my", "mz"),
        "twist": ("vx", "vy", "vz", "wx", "wy", "wz"),
        "plate": ("x", "y", "z", "rx", "ry", "rz"),
        "status": ("moving", "f_n", "p_min", "fault"),
        "box": ("x", "y", "z", "detach_x", "detach_y", "err_pos", "err_ang", "corners"),
    }

    def __init__(self, ctx: Any, with_box: bool, with_corners: bool = True, chunk: int = 50):
        self.ctx = ctx
        self.columns = dict(self.STREAMS)
        if not with_corners:
            self.columns["box"] = self.STREAMS["box"][:-1]
        self.names = [n for n in self.STREAMS if with_box or n != "box"]
        self.rows: dict[str, list] = {n: [] for n in self.names}
        self.t: list[float] = []
        self.flushed = 0
        self.chunk = chunk

    def add(self, t: float, rows: dict) -> None:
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
            self.ctx.record(n, {c: data[:, i] for i, c in enumerate(self.columns[n])}, t=t)
        self.flushed = hi

    def streams(self) -> dict[str, dict[str, np.ndarray]]:
        t = np.asarray(self.t, float)
        out = {}
        for n in self.names:
            cols = self.columns[n]
            data = np.asarray(self.rows[n], float).reshape(len(self.t), len(cols))
            out[n] = {"t": t, **{c: data[:, i] for i, c in enumerate(cols)}}
        return out


def _pose_floats(pose: Any) -> tuple:
    """A 4x4 pose as (rotation, 9 floats row-major; position, 3 floats): one tolist() instead of 12 indexings."""
    P = pose.tolist() if type(pose) is np.ndarray else np.asarray(pose, float).tolist()
    (r0, r1, r2, x), (r3, r4, r5, y), (r6, r7, r8, z) = P[0], P[1], P[2]
    return (r0, r1, r2, r3, r4, r5, r6, r7, r8), (x, y, z)


def _check_role(devices: dict, role: str, methods: tuple[str, ...], what: str) -> Any:
    """The device of an optional role, None without one (or with a sim-only device's real stand-in)."""
    dev = devices.get(role)
    if dev is not None and getattr(dev, "absent", False) is True:
        return None
    if dev is not None:
        missing = [m for m in methods if not callable(getattr(dev, m, None))]
        if missing:
            raise SoftlabError(f"the device in role '{role}' is not {what} (it has no {', '.join(missing)})",
                               hint=f"give devices.{role} a device that is, or leave the role out")
    return dev


_IDENTITY9 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
_ZERO_TWIST = (0.0,) * 6


class Trial:
    """One trial of the cooperative_transport method; ``run()`` drives it through ``ctx.control_loop``."""

    def __init__(self, method: Any, ctx: Any):
        from .controller import ForceController

        o = method.options
        self.o = o
        self.ctx = ctx
        self.controller_name = method.controller_of(ctx.trial)
        self.task_name, task = method.task_of(ctx.trial)
        devices = ctx.devices
        self.arm, self.ft = devices["arm"], devices["ft"]
        self.box = _check_role(devices, "box", ("pose",), "a pose sensor (motion capture)")
        self.operator = _check_role(devices, "operator", ("assign", "started", "path_done", "placed", "goal", "params"),
                                    "a virtual operator")
        self.contact = _check_role(devices, "contact", ("corners",), "a patch contact sensor")
        if self.operator is not None:
            # the world's trial reset, with the task: the box at its start, the operator's path planned
            self.operator.assign(tuple(task.displacement), tuple(task.rotation_axis), float(task.rotation_deg))
        self.zero = np.zeros(6)
        self.arm.command_twist(self.zero)
        self.ft.tare()
        self.controller = ForceController(o.controller, self.controller_name, rate_hz=o.rate_hz)
        self.control = self.controller.step_floats
        self.diag = self.controller.last
        # a tuple: the controller normalises it once and reuses it while the same tuple comes back
        self.normal = tuple(float(v) for v in o.normal)
        self.contact_force = o.contact_force or o.controller.f_min / 2.0
        self.record_every = max(1, int(round(o.rate_hz / o.record_rate_hz)))
        self.buf = _Buffers(ctx, with_box=self.box is not None, with_corners=self.contact is not None)
        self.displacement = tuple(float(v) for v in task.displacement)
        self.task = task
        # the box's goal pose, for the placement errors (floats: position 3, rotation 9 row-major)
        self.goal = self.operator.goal() if self.operator is not None else None
        self.dt = 1.0 / o.rate_hz
        self.place_tol, self.place_hold = o.place_tolerance, o.place_hold_s
        self.last = (_IDENTITY9, (0.0, 0.0, 0.0))  # the last pose read: rotation (9 floats), position
        # the per-cycle calls, bound once (one attribute load per cycle instead of two each)
        self._hot = (self.arm.pose, self.ft.read, self.control, self.normal, self.arm.command_twist)
        self.p0: tuple | None = None
        self.t_contact = self.t_start = self.t_end = self.fault_cycle = self.zero_cycle = None
        self.faults, self.fault_kind, self.rest, self.done = 0, "", 0.0, False
        self.state = ""
        self._phase = self.approach
        self._enter("approach", self.approach)
        # a cycle a batch (batch.py) began and left to step(): (stage, rot, pos, wrench, base-frame twist)
        self._pending: tuple | None = None
        self.batch: Any = None
        self.batch_why_not = ""

    def _enter(self, name: str, phase: Any) -> None:
        self.state = name
        self._phase = phase
        self.ctx.state(name)

    # -- the hot path ------------------------------------------------------------------
    def step(self, tick: Any) -> bool:
        """One control cycle; False ends the loop."""
        if self._pending is not None:
            return self._finish(tick)
        t = tick.t
        pose, read, control, normal, command = self._hot
        try:
            # the pose too: a robot that stops publishing its state is a fault of this cycle
            self.last = rot, pos = _pose_floats(pose())
            wrench, stamp = read()
            v0, v1, v2, w0, w1, w2 = control(wrench, normal, stamp)
            r0, r1, r2, r3, r4, r5, r6, r7, r8 = rot
            # both halves into the base frame: R [v w]
            cmd_t = (r0 * v0 + r1 * v1 + r2 * v2, r3 * v0 + r4 * v1 + r5 * v2, r6 * v0 + r7 * v1 + r8 * v2,
                     r0 * w0 + r1 * w1 + r2 * w2, r3 * w0 + r4 * w1 + r5 * w2, r6 * w0 + r7 * w1 + r8 * w2)
            command(np.array(cmd_t))
        except DeviceFault as exc:
            self.fault(exc, tick)
            rot, pos = self.last  # the last pose read
            wrench, cmd_t = self.zero, _ZERO_TWIST
        f_n = self.diag.f_n
        if self.p0 is None:
            self.p0 = pos
        self._phase(t, pos, cmd_t, f_n)
        if tick.index % self.record_every == 0 or self.done:
            self.record(t, rot, pos, wrench, cmd_t, f_n, tick)
        return not self.done

    def _finish(self, tick: Any) -> bool:
        """The rest of a cycle a batch began (batch.py): from the command through the guard (stage 1) or
        from the phase test (stage 2) on, as :meth:`step` goes on from there."""
        stage, rot, pos, wrench, cmd_t = self._pending
        self._pending = None
        t = tick.t
        if stage == 1:
            try:
                self._hot[4](np.array(cmd_t))
            except DeviceFault as exc:
                self.fault(exc, tick)
                rot, pos = self.last
                wrench, cmd_t = self.zero, _ZERO_TWIST
        f_n = self.diag.f_n
        self._phase(t, pos, cmd_t, f_n)
        if tick.index % self.record_every == 0 or self.done:
            self.record(t, rot, pos, wrench, cmd_t, f_n, tick)
        return not self.done

    # -- the phases (one call per cycle, of the current one) ---------------------------
    def approach(self, t: float, pos: tuple, cmd_t: tuple, f_n: float) -> None:
        """The plate moves towards the box until the normal force counts as contact."""
        if f_n >= self.contact_force:
            self.t_contact = t
            self._enter("contact", self.contact_phase)

    def contact_phase(self, t: float, pos: tuple, cmd_t: tuple, f_n: float) -> None:
        """In contact, waiting for the operator to start moving the box."""
        if self.operator is not None:
            t_start = self.operator.started()
            if t_start is None:
                return
        elif math.dist(pos, self.p0) > 0.005:
            t_start = t
        else:
            return
        self.t_start = t_start
        self._enter("transport", self.transport)

    def transport(self, t: float, pos: tuple, cmd_t: tuple, f_n: float) -> None:
        """Carrying the box along the task's path, until the operator reaches its end (or the plate the target)."""
        if self.operator is not None:
            if self.operator.path_done():
                self._enter("place", self.place)
        else:
            p0, (tx, ty, tz) = self.p0, self.displacement
            if math.dist(pos, (p0[0] + tx, p0[1] + ty, p0[2] + tz)) < self.place_tol:
                self._enter("place", self.place)

    def place(self, t: float, pos: tuple, cmd_t: tuple, f_n: float) -> None:
        """Placing: the trial ends when the operator lets go (or the plate has rested for place_hold_s)."""
        if self.operator is not None:
            if self.operator.placed():
                self.t_end = t
                self.done = True
        else:
            speed = math.sqrt(cmd_t[0] * cmd_t[0] + cmd_t[1] * cmd_t[1] + cmd_t[2] * cmd_t[2])
            self.rest = self.rest + self.dt if speed < 0.002 else 0.0
            if self.rest >= self.place_hold:
                self.t_end = t
                self.done = True

    # -- faults and records --------------------------------------------------------------
    def fault(self, exc: DeviceFault, tick: Any) -> None:
        """A device fault in this cycle: command a zero twist in the same cycle, record the fault, end the trial."""
        try:
            self.arm.command_twist(self.zero)
        except DeviceFault:
            pass
        self.faults += 1
        self.fault_kind = exc.kind
        self.fault_cycle = self.zero_cycle = tick.index
        self.ctx.event("fault", str(exc), fault_kind=exc.kind, device=exc.device, cycle=tick.index,
                       zero_twist_cycle=tick.index, state=self.state)
        self.done = True

    def record(self, t: float, rot: tuple, pos: tuple, wrench: Any, cmd_t: tuple, f_n: float, tick: Any) -> None:
        """One row of every stream (at the recording rate, and at the last cycle)."""
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = rot
        moving = 1.0 if self.state in ("transport", "place") and self.t_end is None else 0.0
        rv = _rotvec9(r0, r1, r2, r3, r4, r5, r6, r7, r8)
        rows = {
            "wrench": tuple(wrench),
            "twist": cmd_t,
            "plate": (pos[0], pos[1], pos[2], rv[0], rv[1], rv[2]),
            "status": (moving, f_n, self.diag.p_min, float(self.faults)),
        }
        if self.box is not None:
            try:
                rows["box"] = self.box_row(rot)
            except DeviceFault as exc:
                if not self.done:
                    self.fault(exc, tick)
                rows["twist"] = _ZERO_TWIST
                rows["status"] = (moving, f_n, self.diag.p_min, float(self.faults))
                rows["box"] = (math.nan,) * len(self.buf.columns["box"])
        self.buf.add(t, rows)

    def box_row(self, rot: tuple) -> tuple:
        """The box's position, the detachment angles of patch and box face, the placement errors (and corners)."""
        (b0, b1, b2, b3, b4, b5, b6, b7, b8), xb = _pose_floats(self.box.pose())
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = rot
        # detachment: the box face's normal (box z, column 2 of R_b) in plate coordinates, R_p^T R_b[:, 2]
        nx = r0 * b2 + r3 * b5 + r6 * b8
        ny = r1 * b2 + r4 * b5 + r7 * b8
        nz = r2 * b2 + r5 * b5 + r8 * b8
        ax, ay = math.atan2(-ny, nz), math.atan2(nx, nz)
        goal = self.goal
        if goal is None:
            goal = self.goal = self._goal_from(xb, (b0, b1, b2, b3, b4, b5, b6, b7, b8))
        err = math.dist(xb, goal[0])
        # G R_b^T: entry (i, j) = row i of G . row j of R_b
        g0, g1, g2, g3, g4, g5, g6, g7, g8 = goal[1]
        e = _rotvec9(g0 * b0 + g1 * b1 + g2 * b2, g0 * b3 + g1 * b4 + g2 * b5, g0 * b6 + g1 * b7 + g2 * b8,
                     g3 * b0 + g4 * b1 + g5 * b2, g3 * b3 + g4 * b4 + g5 * b5, g3 * b6 + g4 * b7 + g5 * b8,
                     g6 * b0 + g7 * b1 + g8 * b2, g6 * b3 + g7 * b4 + g8 * b5, g6 * b6 + g7 * b7 + g8 * b8)
        ang = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        if self.contact is None:
            return (xb[0], xb[1], xb[2], ax, ay, err, ang)
        return (xb[0], xb[1], xb[2], ax, ay, err, ang, self.contact.corners())

    def _goal_from(self, x0: tuple, R0: tuple) -> tuple:
        """No operator to ask (a real rig): the goal is the box's first pose moved by the task."""
        from .operator import axis_angle_matrix

        G = axis_angle_matrix(self.task.rotation_axis, math.radians(self.task.rotation_deg)) @ \
            np.asarray(R0, float).reshape(3, 3)
        dx, dy, dz = self.displacement
        return (x0[0] + dx, x0[1] + dy, x0[2] + dz), tuple(G.reshape(9).tolist())

    # -- the whole trial -------------------------------------------------------------------
    def run(self) -> TrialResult:
        o, ctx = self.o, self.ctx
        max_ticks = int(math.ceil(o.timeout_s * o.rate_hz))
        kw = {}
        if self.controller.kernel == "fast":  # many cycles a call in C where that is the per-cycle trial exactly
            from .batch import offer

            self.batch, self.batch_why_not = offer(self)
            if self.batch is not None:
                kw["batch"] = self.batch
        else:
            self.batch_why_not = "the reference kernel"
        try:
            stats = ctx.control_loop(self.step, rate_hz=o.rate_hz, max_ticks=max_ticks, **kw)
        finally:
            # a fault the step does not catch (the loop's watchdog, an exception that is not a
            # DeviceFault) ends the trial here: the samples taken so far still reach the store
            self.buf.flush()
        try:
            self.arm.command_twist(self.zero)
        except DeviceFault:
            pass
        self.buf.flush()
        return self.result(stats)

    def result(self, stats: Any) -> TrialResult:
        metrics = transport_metrics(self.buf.streams())
        if self.t_start is not None and self.t_end is not None:
            metrics["completion_time"] = float(self.t_end - self.t_start)
        metrics["faults"] = float(self.faults)
        if self.fault_cycle is not None:
            metrics["fault_latency_cycles"] = float(self.zero_cycle - self.fault_cycle)
        metrics["missed_deadlines"] = float(getattr(stats, "missed_deadlines", 0) or 0)
        contact_kept = metrics.get("min_corners_in_contact", 1.0) >= 1.0
        if self.faults:
            outcome, success = f"fault: {self.fault_kind}", False
        elif not self.done:
            outcome, success = "timeout", False
        elif not contact_kept:
            outcome, success = "contact lost", False
        else:
            outcome, success = "placed", True
        data: dict[str, Any] = {"controller": self.controller_name, "task": self.task_name}
        if self.operator is not None:
            data["operator"] = {k: (round(v, 6) if isinstance(v, float) else v)
                                for k, v in self.operator.params().items() if not isinstance(v, tuple)}
        return TrialResult(success=success, outcome=outcome, metrics=metrics, data=data)
