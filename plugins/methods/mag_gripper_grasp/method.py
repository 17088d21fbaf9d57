"""The ``mag_gripper_grasp`` method: one garment grasp of thesis §3.3 through the rig's devices only.

Roles: ``gripper`` (the Mag-Gripper), ``arm`` (a velocity-controlled
end-effector carrying it: the ``velocity_arm`` device, in simulation the
``mag_gripper_table`` world's mount), ``plate`` (the target's pose: in
simulation a sim-only ``mocap_pose`` of the world's ``plate``, the fabric's
surface over it; on a real rig a vision or motion-capture estimate) and,
optional, ``garment`` (a sim-only ``mocap_pose`` of ``garment_lowest``, the
cloth's lowest point, or a small object's, which decides success; without it
success is left to the operator) and ``cloth`` (the sim-only ``cloth_view``:
the garment's mesh and the tips, for §3.3.3's measures).

The trajectory (§3.3): pre-grasp (jaws open 13 cm, magnet on unless the
trial's ``magnet`` level is off), the magnet's face ``approach_m`` (4 cm)
above the estimated target (the plate's pose plus the trial's
``error_x_mm``/``error_y_mm``), descend until the FSR's contact closes the
jaws, lift ``lift_m`` (20 cm). With no contact by ``descend_limit_m`` below
the target, the blind grasp of §3.4.4 when ``blind_grasp``: the descent is
repeated at the four corners of a square of side ``blind_side_mm`` about the
estimate, then, still without contact, the jaws close where the last descent
ended.

Metrics: ``success`` (the garment's lowest point clear of the table by
``clear_m`` at the end), ``contact`` (the FSR sensed it), ``blind`` (the
blind grasp ran), ``attraction_distance_mm`` (the face's height above the
target when the plate began to rise, > 1 mm, before contact: the magnet's
reach; absent when it never rose before the face met it),
``grasp_offset_mm`` (horizontal distance from the jaws' axis to the plate at
the grasp), ``mark_x_mm``/``mark_y_mm`` (the face's centre in the plate's
frame at the grasp: where its print falls on the plate, Table 3.1's marks),
``lift_mm`` (the plate's rise), ``garment_clearance_mm``, with ``cloth``
``jaw_mark_distance_mm``, ``fabric_caught_cm2`` and ``wrinkle_deg``
(measures.py, at the end of the lift) and ``sim_seconds``. Stream ``grasp``:
mount x/y/z, face z (m), plate x/y/z (m), fsr (counts), opening (m), magnet (0/1).
"""

from __future__ import annotations

from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict, Field

from softlab.api import Method, TrialResult
from softlab.errors import SoftlabError

METRICS = ("contact", "blind", "attraction_distance_mm", "grasp_offset_mm", "mark_x_mm", "mark_y_mm", "lift_mm",
           "garment_clearance_mm", "jaw_mark_distance_mm", "fabric_caught_cm2", "wrinkle_deg", "sim_seconds")
MOUNT_TO_FACE = 0.060  # m, the gripper's mount to the magnet's face, actuator retracted (the device's geometry)


class GraspOptions(BaseModel):
    """Options of the garment grasp (SI units unless the name says otherwise)."""

    model_config = ConfigDict(extra="forbid")
    rate_hz: float = Field(100.0, ge=10, le=1000, description="Hz, control and recording rate")
    approach_m: float = Field(0.04, gt=0, le=0.2, description="m, the face above the target before the descent")
    descend_speed: float = Field(0.01, gt=0, le=0.1, description="m/s, descent")
    move_speed: float = Field(0.08, gt=0, le=0.25, description="m/s, moves between waypoints")
    lift_m: float = Field(0.20, gt=0, le=0.5, description="m, the lift after the grasp")
    descend_limit_m: float = Field(0.001, ge=0, le=0.05,
                                   description="m below the target where a descent ends (off the plate: above the table)")
    blind_grasp: bool = Field(True, description="§3.4.4's square pattern when no contact comes")
    blind_side_mm: float = Field(10.0, gt=0, le=100, description="mm, side of the blind grasp's square")
    error_x_mm: float = Field(0.0, ge=-50, le=50, description="mm, error of the target estimate along x")
    error_y_mm: float = Field(0.0, ge=-50, le=50, description="mm, error of the target estimate along y")
    magnet: bool = Field(True, description="the electromagnet during pre-grasping (§3.3.3: with and without)")
    clear_m: float = Field(0.005, ge=0, le=0.1, description="m, the garment's lowest point above the table")


class MagGripperGrasp(Method):
    """Garment grasp with the Mag-Gripper (thesis §3.3): approach, descend to contact, lift; blind grasp."""

    name = "mag_gripper_grasp"
    summary = "Mag-Gripper garment grasp: 4 cm above the target, descend to the FSR's contact, lift 20 cm (ch. 3)"
    Options = GraspOptions
    roles: ClassVar[dict[str, str]] = {"gripper": "Gripper", "arm": "Arm", "plate": "Device"}

    @classmethod
    def metric_names(cls, options):
        return METRICS

    def summarize(self, trials: Any, protocol: Any) -> dict:
        """Tables 3.1/3.2 and §3.3.3-3.3.5 as the simulation gives them, beside the thesis's (tables.py)."""
        from .tables import summarize

        return summarize(trials, protocol)

    def _options(self, ctx: Any) -> GraspOptions:
        levels = {k: v for k, v in ctx.trial.levels.items() if k in GraspOptions.model_fields}
        for flag in ("magnet", "blind_grasp"):  # levels "on"/"off" (or true/false)
            if flag in levels and isinstance(levels[flag], str):
                word = levels[flag].strip().lower()
                if word not in ("on", "off", "true", "false"):
                    raise SoftlabError(f"trial {ctx.trial.index}: level {levels[flag]!r} of '{flag}' is not on or off")
                levels[flag] = word in ("on", "true")
        try:
            return GraspOptions(**{**self.options.model_dump(), **levels})
        except Exception as exc:
            raise SoftlabError(f"trial {ctx.trial.index}: levels {levels} are not valid options: {exc}") from None

    def run_trial(self, ctx: Any) -> TrialResult:
        return _Grasp(ctx, self._options(ctx)).run()


class _Grasp:
    """One trial's state machine: approach, descend, (blind), grasp, lift."""

    def __init__(self, ctx: Any, o: GraspOptions):
        import numpy as np

        self.np, self.ctx, self.o = np, ctx, o
        d = ctx.devices
        missing = [r for r in ("gripper", "arm", "plate") if r not in d]
        if missing:
            raise SoftlabError(f"mag_gripper_grasp needs the roles {missing}", hint="see protocols/ch3_plate_size.yaml")
        self.g, self.arm, self.plate, self.garment = d["gripper"], d["arm"], d["plate"], d.get("garment")
        self.cloth = d.get("cloth")
        self.marks: list = [None, None]  # the jaw tips' marks on the fabric (rest coordinates), left and right
        self.rows: list[list[float]] = []
        self.rest_z: float | None = None
        self.rise_face: float | None = None

    # -- readings --------------------------------------------------------------------------------
    def mount(self):
        return self.np.asarray(self.arm.pose(), dtype=float)[:3, 3]

    def face_z(self) -> float:
        from softlab_plugins.grippers.mag_gripper.linkage import magnet_extension

        return float(self.mount()[2] - MOUNT_TO_FACE - magnet_extension(self.g.status()["pos"]))

    def target(self):
        p = self.np.asarray(self.plate.pose(), dtype=float)[:3, 3]
        if not self.np.all(self.np.isfinite(p)):
            raise SoftlabError(f"the plate's pose {p} is not finite")
        return p

    def _record(self):
        s, m, p = self.g.status(), self.mount(), self.target()
        if self.rest_z is not None and self.rise_face is None and s["state"] == "PRE" \
                and p[2] > self.rest_z + 0.001:
            self.rise_face = self.face_z() - self.rest_z  # the plate leaves the table: the magnet's reach
        self.rows.append([self.ctx.clock.now(), *m, self.face_z(), *p, float(s["fsr"]), float(s["opening"]),
                          1.0 if s["magnet"] else 0.0])
        if self.cloth is not None and s["state"] == "GRASP" and any(k is None for k in self.marks):
            self._mark()
        return s

    def _mark(self):
        """The jaw marks (measures.touch_mark): the fabric each tip first touches while the jaws close."""
        from .measures import touch_mark

        c = self.cloth.read()
        if len(c["faces"]) == 0:
            return
        for i in (0, 1):
            if self.marks[i] is None:
                self.marks[i] = touch_mark(c["vertices"], c["faces"], c["rest"], c["tip_edges"][i],
                                           c["half_thickness"])

    def _fabric_metrics(self) -> dict:
        """§3.3.3's measures at the end of the lift (measures.py): jaw-mark distance, fabric caught, wrinkle."""
        from .measures import fabric_caught, jaw_mark_distance, wrinkle

        c = self.cloth.read()
        if len(c["faces"]) == 0:
            return {}
        out = {"wrinkle_deg": wrinkle(c["vertices"], c["faces"], c["rest"])}
        if all(k is not None for k in self.marks):
            out["jaw_mark_distance_mm"] = jaw_mark_distance(*self.marks) * 1e3
            out["fabric_caught_cm2"] = fabric_caught(*self.marks, c["tip_depth"], c["rest"]) * 1e4
        return out

    # -- moves -----------------------------------------------------------------------------------
    def _move_face_to(self, goal, until=None, timeout=8.0) -> bool:
        """Servo the face's centre to ``goal`` (x, y, face z); True if ``until(status)`` stopped it."""
        np, o = self.np, self.o
        hit = [False]

        def tick(t):
            s = self._record()
            if until is not None and until(s):
                hit[0] = True
                self.arm.command_twist(np.zeros(6))
                return False
            m = self.mount()
            err = np.array([goal[0] - m[0], goal[1] - m[1], goal[2] - self.face_z()])
            n = float(np.linalg.norm(err))
            if n < 5e-4:
                self.arm.command_twist(np.zeros(6))
                return False
            v = err * min(4.0, o.move_speed / max(n, 1e-9))
            self.arm.command_twist([*v, 0.0, 0.0, 0.0])
            return True

        self.ctx.control_loop(tick, rate_hz=o.rate_hz, max_ticks=int(timeout * o.rate_hz))
        return hit[0]

    def _descend(self, xy, target_z) -> bool:
        """Down at ``descend_speed`` until the gripper leaves pre-grasping (contact: True) or the limit."""
        np, o = self.np, self.o
        out = {"contact": False}

        def tick(t):
            s = self._record()
            if s["state"] != "PRE":
                out["contact"] = s["state"] == "GRASP"
                self.arm.command_twist(np.zeros(6))
                return False
            if self.face_z() <= target_z - o.descend_limit_m:
                self.arm.command_twist(np.zeros(6))
                return False
            m = self.mount()
            self.arm.command_twist([4.0 * (xy[0] - m[0]), 4.0 * (xy[1] - m[1]), -o.descend_speed, 0, 0, 0])
            return True

        budget = (o.approach_m + o.descend_limit_m + 0.02) / o.descend_speed
        self.ctx.control_loop(tick, rate_hz=o.rate_hz, max_ticks=int(budget * o.rate_hz))
        return out["contact"]

    def _wait(self, seconds, until=None):
        np = self.np

        def tick(t):
            s = self._record()
            self.arm.command_twist(np.zeros(6))
            return not (until and until(s))

        self.ctx.control_loop(tick, rate_hz=self.o.rate_hz, max_ticks=int(seconds * self.o.rate_hz))

    # -- the trial -------------------------------------------------------------------------------
    def run(self) -> TrialResult:
        np, o, ctx, g = self.np, self.o, self.ctx, self.g
        t0 = ctx.clock.now()
        p0 = self.target()
        self.rest_z = float(p0[2])
        est = p0 + np.array([o.error_x_mm, o.error_y_mm, 0.0]) * 1e-3
        ctx.state("pre_grasp")
        g.pre_grasp(0.0, magnet=o.magnet)
        self._wait(3.0, until=lambda s: s["opening"] > 0.125)
        ctx.state("approach")
        self._move_face_to((est[0], est[1], est[2] + o.approach_m))
        ctx.state("descend")
        contact = self._descend(est[:2], est[2])
        blind = False
        if not contact and o.blind_grasp:
            blind = True
            ctx.state("blind_grasp")
            ctx.event("blind_grasp", "no contact at the estimate: the square pattern of §3.4.4")
            h = o.blind_side_mm * 5e-4
            for dx, dy in ((-h, -h), (h, -h), (h, h), (-h, h)):
                corner = (est[0] + dx, est[1] + dy)
                # the plate may jump to the face on the way: that contact closes the jaws too
                contact = self._move_face_to((*corner, est[2] + o.approach_m * 0.5),
                                             until=lambda s: s["state"] == "GRASP")
                if contact:
                    break
                if g.state() != "PRE":
                    g.pre_grasp(0.0, magnet=o.magnet)
                contact = self._descend(corner, est[2])
                if contact:
                    break
            if not contact and g.state() in ("PRE", "IDLE"):
                g.grasp()  # close blind where the last descent ended
        ctx.state("grasp")
        m = self.mount()
        T = np.asarray(self.plate.pose(), dtype=float)
        mark = T[:3, :3].T @ (m - T[:3, 3])  # the face's centre (on the mount's axis) in the plate's frame
        grasp_offset = float(np.hypot(*(m[:2] - self.target()[:2])))
        self._wait(2.5, until=lambda s: s["opening"] < 0.005)
        ctx.state("lift")
        m = self.mount()
        self._move_face_to((m[0], m[1], self.face_z() + o.lift_m), timeout=10.0)
        self._wait(0.5)
        lift = float(self.target()[2] - self.rest_z)
        metrics = {"contact": float(contact), "blind": float(blind), "grasp_offset_mm": grasp_offset * 1e3,
                   "mark_x_mm": float(mark[0]) * 1e3, "mark_y_mm": float(mark[1]) * 1e3,
                   "lift_mm": lift * 1e3, "sim_seconds": float(ctx.clock.now() - t0)}
        if self.cloth is not None:
            metrics.update(self._fabric_metrics())
        if self.rise_face is not None:
            metrics["attraction_distance_mm"] = self.rise_face * 1e3
        a = np.asarray(self.rows)
        cols = ["mount_x", "mount_y", "mount_z", "face_z", "plate_x", "plate_y", "plate_z", "fsr", "opening",
                "magnet"]
        ctx.record("grasp", {c: a[:, j + 1] for j, c in enumerate(cols)}, t=a[:, 0])
        g.release()
        success = None
        if self.garment is not None:
            low = float(np.asarray(self.garment.pose(), dtype=float)[2, 3])
            metrics["garment_clearance_mm"] = low * 1e3
            success = low > o.clear_m
        outcome = ("lifted" if success else "not lifted") if success is not None else "lift done"
        notes = ("contact sensed" if contact else "no contact") + (", blind grasp" if blind else "")
        return TrialResult(success=success, outcome=outcome, metrics=metrics, notes=notes)
