"""The ``tabletop_grasp`` method: one top grasp of thesis §1.3 — capture, plan, align, execute, judge.

Roles: ``hand`` (a soft hand: ``pisa_iit_softhand`` or ``rbo_hand2``),
``arm`` (``sawyer`` or ``lbr_iiwa``: ``reachable``/``move_to``/``moving``/
``stop``/``pose``), ``camera`` (``depth_camera``: ``capture``,
``intrinsics``, ``camera_pose``) and ``wrist_ft`` (``ati_netft``, read at the
wrist). In simulation the ``tabletop`` world also answers the judge's
questions (where the object is, what touches what); on a real rig the
operator gives the verdict and the label.

A trial (§1.2–1.3): the object of the trial (the level of the variable
``object``) is put on the table — by the world at a seeded random pose, or by
the operator; the depth image is captured and recorded (stream ``depth``);
the planner (``softlab_plugins.grasp_planning``) finds a parallel-jaw grasp
whose jaw width is the closure's aperture; the closure's CS is aligned with
it (``alignment``: ``cs`` — Fig. 1.8 — or ``s``, §1.3.3); the arm's reach is
checked for the pre-grasp, the grasp and the end of the lift. Then, by the
closure's kind:

- power (heavy wrap, §1.3.2): the aligned pose at a fixed height
  (``approach_height_m`` of o_h above the table), straight down at
  ``descend_speed`` until the wrist force crosses ``force_threshold_n``,
  close, lift ``lift_s`` (6 s) at ``lift_speed`` (3 cm/s);
- pinch (lateral pinch, §1.3.4.1): the same descent, carried on to the table:
  the table's contact crosses the threshold and starts the closure, the
  fingers slide on the table;
- precision (§1.3.4.2): the hand pre-shaped half-closed — the closure's own
  starting input, or closed further while its tips still open wider than the
  object by ``preshape_margin_m`` — goes down to where its lowest reference
  point is ``fingertip_clearance_m`` above the table and closes there.

The outcome (success ``held_during_lift`` and one label) is
:func:`.judge.judge` of what the trial observed. Metrics: ``planned``,
``quality``, ``grasp_width_mm``, ``aperture_mm``, ``trigger_force_n``,
``trigger_above_center_mm``, ``pushed_mm``, ``slip_mm``, ``lift_mm``,
``closed_fraction``, ``sim_seconds``. Streams: ``depth`` (one row per image
row: ``v`` and the depth in m of each column ``u0``…), ``grasp`` (wrist x/y/z
(m), force fx/fy/fz (N), closure; in simulation the object's x/y/z and its
lowest point above the table, m). The trial's ``data`` holds the planned
grasp, the alignment, the closure, the evidence and the label's reason.
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from softlab.api import Method, TrialResult
from softlab.errors import DeviceFault, SoftlabError, did_you_mean

from .judge import FAILURES, LABELS, Evidence, Tolerances, judge
from .support import _plain, choose_closure, contact_height, library_closure, quat_matrix, simulated_closure

METRICS = ("planned", "quality", "grasp_width_mm", "aperture_mm", "trigger_force_n", "trigger_above_center_mm",
           "pushed_mm", "slip_mm", "lift_mm", "closed_fraction", "sim_seconds")
#: the options a protocol variable of the same name sets per trial
LEVEL_OPTIONS = ("object", "alignment", "closure")


def object_names() -> tuple[str, ...]:
    """Table 1.1's objects (snake_case, as the tabletop world's catalogue names them)."""
    from softlab_plugins.methods.closure_signature.library import OBJECTS

    return tuple(OBJECTS)


class GraspOptions(BaseModel):
    """Options of the tabletop grasp (SI units unless the name says otherwise)."""

    model_config = ConfigDict(extra="forbid")
    hand: Literal["pisa_iit_softhand", "rbo_hand2"] = Field("pisa_iit_softhand", description="the hand model of the rig's hand")
    side: Literal["right", "left"] = Field("right", description="which hand (the RBO Hand 2 is right only)")
    object: str = Field("chips_can", description="Table 1.1 object (a protocol variable 'object' sets it per trial)")
    alignment: Literal["cs", "s"] = Field("cs", description="CS-alignment (Fig. 1.8) or the S-alignment baseline (§1.3.3)")
    closure: str = Field("heavy_wrap", description="closure of the hand's library, or 'auto' (chosen by object size)")
    selection: Literal["thesis", "size"] = Field("thesis", description="rule of 'auto' (closure_signature.library)")
    rate_hz: float = Field(100.0, ge=20, le=1000, description="Hz, control and recording rate")
    approach_height_m: float = Field(0.25, gt=0.05, le=0.6, description="m, o_h above the table at the pre-grasp")
    move_speed: float = Field(0.25, gt=0, le=1.0, description="m/s, the move to the pre-grasp")
    descend_speed: float = Field(0.05, gt=0, le=0.3, description="m/s, the descent")
    descend_below_m: float = Field(0.03, ge=0, le=0.2,
                                   description="m, heavy wrap: how far below the planned centre o_h may go")
    force_threshold_n: float = Field(3.0, gt=0, le=100, description="N, the wrist force that ends the descent")
    ramp_s: float = Field(1.0, ge=0, le=10, description="s, ramp of a single closure input (SoftHand)")
    close_s: float = Field(2.5, gt=0, le=20, description="s, from the close command to the lift, at least the "
                           "closure's own duration in free space plus after_closure_s")
    after_closure_s: float = Field(0.5, ge=0, le=5, description="s beyond the closure's free-space duration before the lift")
    lift_s: float = Field(6.0, gt=0, le=60, description="s, the lift (§1.3.2: 6 s)")
    lift_speed: float = Field(0.03, gt=0, le=0.3, description="m/s, the lift (§1.3.2: 3 cm/s)")
    fingertip_clearance_m: float = Field(0.005, ge=0, le=0.05, description="m, precision: lowest tip above the table")
    preshape_margin_m: float = Field(0.01, ge=0, le=0.1, description="m, precision: tips wider than the object by")
    hold_tolerance_m: float = Field(0.02, gt=0, le=0.2, description="m, success: the object's slip in the hand")
    clear_m: float = Field(0.01, gt=0, le=0.2, description="m, success: the object's lowest point above the table")
    closed_fraction: float = Field(0.8, gt=0, le=1, description="hand_cannot_close below this share of the command")
    stuck_m: float = Field(0.02, gt=0, le=0.2, description="m, stuck_on_higher_part: trigger above the centre by")
    pushed_m: float = Field(0.02, gt=0, le=0.2, description="m, pushed_aside: object moved before closing by")
    record_depth: bool = Field(True, description="record the depth image as the stream 'depth'")

    @field_validator("object")
    @classmethod
    def _object(cls, v: str) -> str:
        names = object_names()
        if v not in names:
            raise ValueError(f"unknown object {v!r}; Table 1.1's are {', '.join(names)}"
                             + (f" ({did_you_mean(v, names)})" if did_you_mean(v, names) else ""))
        return v

    @model_validator(mode="after")
    def _closure(self) -> "GraspOptions":
        from softlab_plugins.methods.closure_signature.simulate import HANDS, closures

        if self.side not in HANDS[self.hand]["sides"]:
            raise ValueError(f"{self.hand} has no {self.side} model (sides: {', '.join(HANDS[self.hand]['sides'])})")
        names = closures(self.hand)
        if self.closure != "auto" and self.closure not in names:
            raise ValueError(f"{self.hand} has no closure {self.closure!r}; its closures are {', '.join(names)} "
                             "(or auto)")
        return self

    def tolerances(self) -> Tolerances:
        return Tolerances(self.hold_tolerance_m, self.clear_m, self.closed_fraction, self.stuck_m, self.pushed_m)


class TabletopGrasp(Method):
    """Top grasp of a Table 1.1 object with a soft hand aligned by its Closure Signature (thesis §1.2–1.3)."""

    name = "tabletop_grasp"
    summary = "ch. 1 top grasp: depth image, parallel-jaw planner, CS/S-alignment, heavy wrap/pinch/precision, lift 6 s"
    Options = GraspOptions
    roles: ClassVar[dict[str, str]] = {"hand": "Hand", "arm": "Device", "camera": "Device",
                                       "wrist_ft": "ForceTorqueSensor"}

    @classmethod
    def metric_names(cls, options):
        return METRICS

    def summarize(self, trials: Any, protocol: Any) -> dict:
        from .tables import summarize

        return summarize(trials)

    def trial_options(self, ctx: Any) -> GraspOptions:
        """The options with the trial's levels of ``object``, ``alignment`` and ``closure`` applied."""
        levels = {k: v for k, v in ctx.trial.levels.items() if k in LEVEL_OPTIONS}
        try:
            return GraspOptions(**{**self.options.model_dump(), **levels})
        except Exception as exc:
            errors = getattr(exc, "errors", None)
            detail = errors()[0]["msg"] if callable(errors) else str(exc)
            raise SoftlabError(f"trial {ctx.trial.index}: levels {levels} are not valid options: {detail}") from None

    def run_trial(self, ctx: Any) -> TrialResult:
        return _Trial(ctx, self.trial_options(ctx)).run()


def _turn_steps(q0, q1, max_deg: float = 30.0) -> list:
    """Unit quaternions (w x y z) from q0 (excluded) to q1 (included) by slerp, at most ``max_deg`` apart."""
    import numpy as np

    a, b = np.asarray(q0, float) / np.linalg.norm(q0), np.asarray(q1, float) / np.linalg.norm(q1)
    if a @ b < 0:
        b = -b
    angle = 2 * float(np.arccos(min(1.0, abs(float(a @ b)))))
    n = max(1, int(np.ceil(np.degrees(angle) / max_deg)))
    omega = angle / 2
    out = []
    for k in range(1, n + 1):
        t = k / n
        q = b if omega < 1e-9 else (np.sin((1 - t) * omega) * a + np.sin(t * omega) * b) / np.sin(omega)
        out.append(q / np.linalg.norm(q))
    return out


class _Trial:
    """One grasp: the stages of the module docstring, with what the judge needs gathered on the way."""

    def __init__(self, ctx: Any, o: GraspOptions, planner=None, aligner=None):
        import numpy as np

        # the planner and the aligner of softlab_plugins.grasp_planning unless given (tests script them)
        self.planner, self.aligner = planner, aligner

        self.np, self.ctx, self.o = np, ctx, o
        d = ctx.devices
        missing = [r for r in ("hand", "arm", "camera", "wrist_ft") if r not in d]
        if missing:
            raise SoftlabError(f"tabletop_grasp needs the roles {missing}", hint="see devices/rigs/ch1_*_tabletop*.yaml")
        self.hand, self.arm, self.camera, self.ft = d["hand"], d["arm"], d["camera"], d["wrist_ft"]
        sim = getattr(ctx.world, "sim", None)
        self.sim = sim if sim is not None and callable(getattr(sim, "object_pose", None)) else None
        self.e = Evidence()
        self.rows: list[list[float]] = []
        self.data: dict[str, Any] = {"object": o.object, "alignment": o.alignment}
        self.metrics: dict[str, float] = {}
        self.commanded: Any = 0.0

    # -- readings --------------------------------------------------------------------------------
    def wrist(self):
        """(position (3,), rotation (3, 3)) of the wrist in the world frame."""
        np = self.np
        pos, quat = self.arm.pose()
        pos = np.asarray(pos, float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)) or not np.all(np.isfinite(quat)):
            raise DeviceFault(f"the arm's pose {pos} is not a finite position", device="arm", kind="reading")
        return pos, quat_matrix(quat)

    def closure_now(self) -> float:
        """Mean measured closure over the closure's active actuators."""
        np = self.np
        c = np.atleast_1d(np.asarray(self.hand.closure(), float))
        if c.size > 1 and self.active is not None:
            c = c[self.active]
        return float(np.mean(c))

    def _record(self, f: float) -> None:
        np = self.np
        pos, _ = self.wrist()
        row = [self.ctx.clock.now(), *pos, *self.last_wrench[:3], self.closure_now()]
        if self.sim is not None:
            p, _ = self.sim.object_pose()
            row += [*np.asarray(p, float)[:3], float(self.sim.object_height_above_table())]
            c = self.sim.contacts()
            if self.phase == "descend" and c.get("wrist_object"):
                self.e.wrist_collision = True
        self.rows.append(row)

    # -- stages ----------------------------------------------------------------------------------
    def place_object(self) -> None:
        o, ctx = self.o, self.ctx
        ctx.state("place")
        sim = getattr(ctx.world, "sim", None)
        if sim is not None and callable(getattr(sim, "reset", None)):
            if getattr(sim, "object_name", None) != o.object:  # the world's reset may have placed it already
                sim.reset(o.object, ctx.rng)
            return
        ctx.ask(f"Place the {o.object.replace('_', ' ')} on the table at a random pose (chips can, funnel and bowling "
                "pin lying on their side), then answer ready.", ["ready"], "ready")

    def capture(self):
        np, ctx = self.np, self.ctx
        ctx.state("capture")
        from softlab_plugins.grasp_planning.camera import Intrinsics, check_depth

        cam = self.camera
        K = cam.intrinsics() if callable(getattr(cam, "intrinsics", None)) else cam.intrinsics
        pose = cam.camera_pose() if callable(getattr(cam, "camera_pose", None)) else cam.camera_pose
        if not isinstance(K, Intrinsics):
            raise SoftlabError(f"the camera's intrinsics are a {type(K).__name__}, not an Intrinsics")
        pose = np.asarray(pose, float)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise DeviceFault("the camera's pose is not a finite 4×4 transform", device="camera", kind="reading")
        depth = check_depth(cam.capture(), K, what="the camera's depth image")
        if self.o.record_depth:
            h, w = depth.shape
            cols = {"v": np.arange(h, dtype=float)}
            cols.update({f"u{u}": depth[:, u] for u in range(w)})
            ctx.record("depth", cols, t=np.full(h, ctx.clock.now()))
        if self.sim is not None:
            self.p_capture = np.asarray(self.sim.object_pose()[0], float)[:3]
        return depth, K, pose

    def plan(self, depth, K, pose):
        ctx, o = self.ctx, self.o
        ctx.state("plan")
        if self.planner is None:
            from softlab_plugins.grasp_planning.planner import plan_grasp
        else:
            plan_grasp = self.planner
        closure, spec, warnings = choose_closure(o)
        self.closure, self.spec = closure, spec
        self.data["closure"] = closure.name
        self.metrics["aperture_mm"] = closure.aperture * 1e3
        for w in warnings:
            ctx.event("closure", w)
        planned = plan_grasp(depth, K, pose, width=closure.aperture, rng=ctx.rng)
        if planned is None:
            return None
        c = self.np.asarray(planned.center, float)
        self.data["grasp"] = {"center_m": c.tolist(), "axis": self.np.asarray(planned.axis, float).tolist(),
                              "width_m": float(planned.width), "quality": float(planned.quality),
                              "candidates": int(planned.candidates), "info": _plain(planned.info)}
        self.metrics.update(quality=float(planned.quality), grasp_width_mm=float(planned.width) * 1e3)
        return planned

    def align(self, planned):
        self.ctx.state("align")
        if self.aligner is not None:
            pos, quat, info = self.aligner(planned, self.o.hand, self.o.side, self.closure, alignment=self.o.alignment)
        else:
            from softlab_plugins.grasp_planning.align import quat_wxyz, wrist_pose_for

            def feasible(T):  # §1.4.2: a candidate the arm cannot reach is refused; α goes before θ
                return not self.arm.reachable(T[:3, 3], quat_wxyz(T[:3, :3]))

            pos, quat, info = wrist_pose_for(planned, self.o.hand, self.o.side, self.closure,
                                             alignment=self.o.alignment, feasible=feasible)
        self.data["alignment_info"] = _plain(info)
        return self.np.asarray(pos, float), self.np.asarray(quat, float)

    # -- moves -----------------------------------------------------------------------------------
    def _loop(self, seconds: float, until=None) -> bool:
        """Run the control loop up to ``seconds``; True when ``until(force)`` stopped it."""
        hit = [False]

        def tick(t):
            w, _ = self.ft.read()
            self.last_wrench = self.np.asarray(w, float)
            f = float(self.np.linalg.norm(self.last_wrench[:3]))
            self._record(f)
            if until is not None and until(f):
                hit[0] = True
                return False
            return True

        self.ctx.control_loop(tick, rate_hz=self.o.rate_hz, max_ticks=max(1, int(seconds * self.o.rate_hz)))
        return hit[0]

    def move(self, pos, quat, speed: float, until=None, extra_s: float = 1.0) -> tuple[str | None, bool]:
        """Straight Cartesian move; (the arm's refusal, whether ``until`` stopped it)."""
        np = self.np
        here, _ = self.wrist()
        why = self.arm.move_to(np.asarray(pos, float), np.asarray(quat, float), speed=speed)
        if why:
            return str(why), False
        budget = float(np.linalg.norm(np.asarray(pos) - here)) / speed + extra_s
        hit = [False]

        def stop(f):
            if until is not None and until(f):
                self.arm.stop()
                hit[0] = True
                return True
            return not self.arm.moving()

        self._loop(budget, stop)
        if self.arm.moving():
            self.arm.stop()
        return None, hit[0]

    def approach(self, pre, quat) -> str | None:
        """To the pre-grasp (None, or the arm's last refusal): straight up to its height, then one straight move;
        when the arm refuses that, go then turn, or turn then go, turning in steps of at most 30° and a
        refused straight way tried again in two halves.

        The thesis reached the pre-grasp with MoveIt's planning (§1.3.2); the arms offer straight Cartesian
        moves only, and one that mixes a long way with a large turn may ask the IK for a change of branch.
        """
        np, o = self.np, self.o
        here, _ = self.wrist()
        _, q_here = self.arm.pose()
        q_here = np.asarray(q_here, float)
        if here[2] < pre[2] - 1e-3:  # first straight up: turning low would sweep the fingers through the object
            up = np.array([here[0], here[1], pre[2]])
            why, _ = self.move(up, q_here, o.move_speed, extra_s=1.0)
            if why:
                return why
            here = up
        why, _ = self.move(pre, quat, o.move_speed, extra_s=2.0)
        if not why:
            return None
        for order in ("go, then turn", "turn, then go"):
            at, q_at = self.wrist()[0], np.asarray(self.arm.pose()[1], float)
            if order == "go, then turn":
                steps = [(pre, q_at)] + [(pre, q) for q in _turn_steps(q_at, quat)]
            else:
                steps = [(at, q) for q in _turn_steps(q_at, quat)] + [(pre, quat)]
            for p, q in steps:
                why = self._go(p, q)
                if why:
                    break
            else:
                self.data["approach"] = order
                return None
        return why

    def _go(self, p, q) -> str | None:
        """One straight move of the approach; refused, it is tried once more as two halves."""
        np, o = self.np, self.o
        here, _ = self.wrist()
        why, _ = self.move(p, q, o.move_speed, extra_s=2.0)
        if why and np.linalg.norm(np.asarray(p) - here) > 0.05:
            mid = (here + np.asarray(p, float)) / 2
            why, _ = self.move(mid, q, o.move_speed, extra_s=2.0)
            if not why:
                why, _ = self.move(p, q, o.move_speed, extra_s=2.0)
        return why

    def force_last(self) -> float:
        return float(self.np.linalg.norm(self.last_wrench[:3]))

    def close_hand(self) -> None:
        np, o = self.np, self.o
        spec = self.spec
        names = list(getattr(self.hand, "actuators", []) or [])
        hi = float(spec["to"])
        active = spec.get("actuators")
        if len(names) > 1 and active is not None:
            self.commanded = np.array([hi if a in active else 0.0 for a in names])
            self.hand.set_closure(self.commanded)
        else:
            lo = float(self.hand.closure()) if not names or len(names) == 1 else 0.0
            self.commanded = hi
            n = max(1, int(o.ramp_s * o.rate_hz))
            for k in range(1, n + 1):  # the motor's position loop ramps the synergy input
                self.hand.set_closure(lo + (hi - lo) * k / n)
                self._loop(1.0 / o.rate_hz)
        # the lift waits until the hand has finished closing: its closure takes this long in free space
        # (the hand model's settling time; the RBO Hand 2's heavy wrap, 2.9 s, outlasts the default close_s)
        duration = float(simulated_closure(o.hand, self.closure.name, o.side).sim_time) + o.after_closure_s
        wait = max(o.close_s, duration)
        self.data["close_s"] = wait
        self._loop(max(0.0, wait - (o.ramp_s if np.ndim(self.commanded) == 0 else 0.0)))

    def preshape(self, closure_input) -> None:
        self.hand.set_closure(closure_input)
        self._loop(1.0)

    # -- the trial -------------------------------------------------------------------------------
    def run(self) -> TrialResult:
        np, o, ctx = self.np, self.o, self.ctx
        t0 = ctx.clock.now()
        self.phase, self.active, self.last_wrench = "start", None, np.zeros(6)
        self.p_capture = None
        self.place_object()
        self._loop(0.0)  # one control cycle: every device takes up the placed scene (the arm its parked wrist)
        depth, K, pose = self.capture()
        planned = self.plan(depth, K, pose)
        self.metrics["planned"] = 0.0 if planned is None else 1.0
        if planned is None:
            self.e.planned = False
            return self.finish(t0)
        try:
            pos, quat = self.align(planned)
        except SoftlabError as exc:  # no feasible alignment: the arm or the table forbid every candidate
            self.e.unreachable = f"no feasible alignment: {exc}"
            return self.finish(t0)
        names = list(getattr(self.hand, "actuators", []) or [])
        active = self.spec.get("actuators")
        if len(names) > 1 and active is not None:
            self.active = [i for i, a in enumerate(names) if a in active]
        R = quat_matrix(quat)
        o_h = pos + R @ np.asarray(self.closure.o_h, float)  # the closure's centre in the world at the aligned pose
        center = np.asarray(planned.center, float)
        kind = self.closure.kind
        up = np.array([0.0, 0.0, 1.0])
        pre = pos + up * (o.approach_height_m - o_h[2])
        if kind == "precision":
            u0, tips = self.precision_preshape(planned)
            low = float(np.min((tips @ R.T)[:, 2] + pos[2]))  # the lowest tip at the aligned pose
            goal = pos + up * (o.fingertip_clearance_m - low)
        elif kind == "pinch":
            goal = pos - up * o_h[2]  # o_h down to the table top: the table's contact triggers the closure
        else:
            goal = pos - up * o.descend_below_m
        lift = goal + up * (o.lift_speed * o.lift_s)
        self.data["poses"] = {"quat": quat.tolist(), "pre_grasp_m": pre.tolist(), "grasp_m": goal.tolist()}
        for name, p in (("pre-grasp", pre), ("grasp", goal), ("lift", lift)):
            why = self.arm.reachable(p, quat)
            if why:
                self.e.unreachable = f"the {name} pose is out of reach: {why}"
                return self.finish(t0)
        ctx.state("approach")
        self.phase = "approach"
        why = self.approach(pre, quat)
        if why:
            self.e.unreachable = f"the move to the pre-grasp was refused: {why}"
            return self.finish(t0)
        if kind == "precision":
            self.preshape(u0)
        self.ft.tare()  # the hand in free air: the wrist force from here on is contact
        ctx.checkpoint()
        ctx.state("descend")
        self.phase = "descend"
        threshold = o.force_threshold_n
        why, hit = self.move(goal, quat, o.descend_speed, until=lambda f: f > threshold)
        if why:
            self.e.unreachable = f"the descent was refused: {why}"
            return self.finish(t0)
        self.metrics["trigger_force_n"] = self.force_last() if hit else 0.0
        above = contact_height(self.sim) if hit and self.sim is not None else None
        if above is not None:  # the hand met the object this high above the planned centre (§1.4.1's neck)
            self.e.trigger_above_center_m = above - float(center[2])
            self.metrics["trigger_above_center_mm"] = self.e.trigger_above_center_m * 1e3
        if self.sim is not None:
            p = np.asarray(self.sim.object_pose()[0], float)[:3]
            self.e.pushed_m = float(np.hypot(*(p[:2] - self.p_capture[:2])))
            self.metrics["pushed_mm"] = self.e.pushed_m * 1e3
        ctx.state("close")
        self.phase = "close"
        self.close_hand()
        commanded = float(np.mean(np.atleast_1d(self.commanded)[self.active] if self.active
                                  else np.atleast_1d(self.commanded)))
        self.e.closed_fraction = self.closure_now() / commanded if commanded > 0 else 1.0
        self.metrics["closed_fraction"] = self.e.closed_fraction
        ctx.checkpoint()
        ctx.state("lift")
        self.phase = "lift"
        self.lift(quat)
        return self.finish(t0)

    def lift(self, quat) -> None:
        np, o = self.np, self.o
        here, _ = self.wrist()
        goal = here + np.array([0.0, 0.0, o.lift_speed * o.lift_s])
        why = self.arm.move_to(goal, np.asarray(quat, float), speed=o.lift_speed)
        if why:
            self.e.unreachable = f"the lift was refused: {why}"
            return
        sim = self.sim
        if sim is None:
            self._loop(o.lift_s + 0.5)
            return
        # the slip counts from the moment the object leaves the table (before it, the soft fingers stretch
        # while the object still rests on the table): from there on it must stay where it is in the hand
        best: dict[str, Any] = {"q0": None, "slip": None, "lifted": float(sim.object_height_above_table())}

        def watch(f):
            h = float(sim.object_height_above_table())
            best["lifted"] = max(best["lifted"], h)
            if best["q0"] is None and h > o.clear_m:
                best["q0"], best["slip"] = np.asarray(sim.object_in_hand_pose()[0], float)[:3], 0.0
            elif best["q0"] is not None:
                q = np.asarray(sim.object_in_hand_pose()[0], float)[:3]
                best["slip"] = max(best["slip"], float(np.linalg.norm(q - best["q0"])))
            return False

        self._loop(o.lift_s + 0.5, watch)
        self.e.slip_m = best["slip"]
        self.e.lifted_m = best["lifted"]
        self.e.final_clearance_m = float(sim.object_height_above_table())
        c = sim.contacts()
        self.e.object_table_contact_end = bool(c.get("object_table", False))
        # at the end, not on the way: a squeezed object dips into the table for a moment without falling off
        self.e.fell_off = not c.get("object_on_table_surface", True) and self.e.final_clearance_m <= o.clear_m
        self.metrics["lift_mm"] = self.e.final_clearance_m * 1e3
        if best["slip"] is not None:
            self.metrics["slip_mm"] = best["slip"] * 1e3

    def precision_preshape(self, planned):
        """(pre-shape input, the closure's reference points at it in the wrist frame (n, 3)) for the object.

        Half-closed (the closure's starting input, §1.3.4.2) and closed further along the closure's free-space
        trajectory while its points still span the planned width plus ``preshape_margin_m`` along v_CS.
        """
        np = self.np
        spec, o = self.spec, self.o
        r = simulated_closure(o.hand, self.closure.name, o.side)
        v = np.asarray(r.cs.v_cs, float)
        lo, hi = float(spec["from"]), float(spec["to"])
        ramp = float(spec.get("ramp", 1.0)) or 1.0
        need = float(planned.width) + o.preshape_margin_m
        k = 0
        for j, t in enumerate(r.t):
            s = r.trajectories[j] @ v
            if s.max() - s.min() >= need and t <= ramp:
                k = j
            else:
                break
        u0 = lo + (hi - lo) * min(1.0, float(r.t[k]) / ramp)
        self.data["preshape"] = {"input": u0, "frame": int(k), "needed_width_m": need}
        return u0, np.asarray(r.trajectories[k], float)

    def finish(self, t0: float) -> TrialResult:
        np, o, ctx = self.np, self.o, self.ctx
        if self.rows:
            a = np.asarray(self.rows)
            cols = ["wrist_x", "wrist_y", "wrist_z", "fx", "fy", "fz", "closure"]
            if self.sim is not None:
                cols += ["object_x", "object_y", "object_z", "object_clearance"]
            ctx.record("grasp", {c: a[:, j + 1] for j, c in enumerate(cols)}, t=a[:, 0])
        if self.sim is not None or not self.e.planned or self.e.unreachable:
            success, label, reason = judge(self.e, o.tolerances())
        else:  # a real rig: the operator saw the lift
            answer = ctx.ask(f"Grasp of the {o.object.replace('_', ' ')}: how did it end? (success: held during the "
                             "whole lift)", list(LABELS) + ["unjudged"], "unjudged")
            success = None if answer == "unjudged" else answer == "success"
            label, reason = answer, "the operator's verdict"
        self.metrics["sim_seconds"] = float(ctx.clock.now() - t0)
        self.data.update(label=label, reason=reason, evidence=self.e.to_dict())
        try:
            self.hand.set_closure(0.0 if np.ndim(self.commanded) == 0 else np.zeros_like(self.commanded))
        except (ValueError, DeviceFault):
            pass  # the engine puts the hand in its safe state after the trial anyway
        return TrialResult(success=success, outcome=label, metrics=self.metrics, notes=reason, data=self.data)


__all__ = ["TabletopGrasp", "GraspOptions", "LABELS", "FAILURES", "METRICS", "library_closure", "simulated_closure"]
