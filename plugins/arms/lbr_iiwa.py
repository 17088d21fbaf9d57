"""The ``lbr_iiwa`` arm device: KUKA LBR iiwa 14 R820 (thesis ch. 1: the left SoftHand, precision grasps).

Kinematics from ``devices/arms/lbr_iiwa14.yaml`` (:mod:`softlab_plugins.arms.chain`);
the interface and the sim backend are :mod:`softlab_plugins.arms.chain_arm`'s.

real: MoveIt (ROS 1 ``move_group``) over rosbridge, through two of its
default capabilities, so nothing but rosbridge runs beside MoveIt:

1. the straight path: a ``call_service`` of ``/compute_cartesian_path``
   (moveit_msgs/GetCartesianPath) from the measured joints to the goal pose
   of ``link_name`` in ``planning_frame``, every ``path_step`` m, with
   collision checking; a fraction under 99.9 % is an outcome ("unreachable"),
   returned as the reason, and nothing moves;
2. the time law: MoveIt's joint waypoints are re-timed with the arm's ruckig
   law (each waypoint's phase from the arm's own FK, :func:`retime`), so the
   wrist keeps the rig's Cartesian speed, acceleration and jerk limits;
3. the motion: a goal on the ``/execute_trajectory`` action (ROS 1 actionlib
   over topics: ``goal`` moveit_msgs/ExecuteTrajectoryActionGoal,
   ``cancel`` actionlib_msgs/GoalID, ``result``
   moveit_msgs/ExecuteTrajectoryActionResult). ``stop()`` cancels the goal
   (MoveIt halts the controller where it is); a new move while one runs
   cancels it and waits for its result before planning from the measured
   joints. A result other than SUCCEEDED or PREEMPTED (aborted, rejected,
   lost) is a ``DeviceFault(kind="command")`` at the next ``moving()``.

Joint states come from ``/iiwa/joint_states`` (the iiwa_stack's; an option)
and the pose is the arm's own FK of them. Before anything moves, the end of
MoveIt's path must agree with the arm's own FK within 5 mm and 3° (a
mismatch of link_name, planning_frame or the wrist offset is a fault, not a
motion). No result within ``result_timeout_s`` after the planned duration is
a ``DeviceFault(kind="stale")``.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from typing import Any, ClassVar

from pydantic import Field, field_validator

from softlab.lazyimport import module
from softlab.errors import DeviceFault
from softlab_plugins.arms.cartesian import CartesianMove, quat_angle
from softlab_plugins.arms.chain import Chain, mat_to_quat, transform
from softlab_plugins.arms.chain_arm import ArmOptions, ChainArmPlugin
from softlab_plugins.arms.ros_arm import LIMIT_MARGIN, RosChainArm, RosLinkOptions, pose_message, stamp
from softlab_plugins.rosbridge import check_ros_name

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

SUCCEEDED, PREEMPTED = 3, 2  # actionlib_msgs/GoalStatus
MIN_FRACTION = 0.999


class IiwaRealOptions(RosLinkOptions):
    """The MoveIt link of the real iiwa."""

    joint_state_topic: str = Field("/iiwa/joint_states", description="sensor_msgs/JointState of the arm")
    joint_names: list[str] = Field(
        [f"iiwa_joint_{i}" for i in range(1, 8)], min_length=7, max_length=7,
        description="the arm's joint names in MoveIt and the joint states, base first")
    cartesian_path_service: str = Field("/compute_cartesian_path", description="moveit_msgs/GetCartesianPath")
    execute_action: str = Field("/execute_trajectory", description="moveit_msgs/ExecuteTrajectory action (ROS 1)")
    group_name: str = Field("manipulator", min_length=1, max_length=128, description="MoveIt planning group")
    link_name: str = Field("iiwa_link_ee", description="MoveIt's link at the data file's flange")
    planning_frame: str = Field("iiwa_link_0", description="MoveIt's frame at the arm's base")
    service_timeout_s: float = Field(5.0, gt=0, le=60, description="s, waiting for compute_cartesian_path")
    result_timeout_s: float = Field(2.0, gt=0, le=60, description="s after the planned end without a result -> fault")

    _names = field_validator("joint_state_topic", "cartesian_path_service", "execute_action", "link_name",
                             "planning_frame")(classmethod(lambda cls, v: check_ros_name(v)))

    @field_validator("joint_names")
    @classmethod
    def _joint_names(cls, v):
        for n in v:
            check_ros_name(n)
        if len(set(v)) != len(v):
            raise ValueError("joint names must differ")
        return v


class IiwaOptions(ArmOptions):
    """Options of the lbr_iiwa device."""

    ARM: ClassVar[str] = "lbr_iiwa14"

    real: IiwaRealOptions = Field(default_factory=IiwaRealOptions, description="real backend (rosbridge + MoveIt)")


def retime(chain: Chain, move: CartesianMove, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(times (k,), joint velocities (k, n)) of joint waypoints Q (k, n) on the move's straight path, timed by
    its ruckig law: each waypoint's phase is the arm's own FK projected on the segment (or its rotation's share
    when the move only turns), kept non-decreasing, the ends at 0 and 1; velocities are finite differences, zero at both ends."""
    k = len(Q)
    u = np.empty(k)
    d = move.p1 - move.p0
    for i, q in enumerate(Q):
        p, quat = chain.pose(q)
        if move.length > 1e-6:
            u[i] = float((p - move.p0) @ d) / move.length**2
        else:
            u[i] = quat_angle(move.q0, quat) / move.angle if move.angle > 1e-9 else 1.0
    # MoveIt's path starts at the measured joints and (fraction 1) ends at the goal: the IK's residue must not
    # move the ends, where the phase creeps (du/dt -> 0) and 1e-4 of phase is milliseconds
    u[0], u[-1] = 0.0, 1.0
    u = np.maximum.accumulate(np.clip(u, 0.0, 1.0))
    t = np.array([move.time_at_phase(float(x)) for x in u])
    for i in range(1, k):  # a controller needs strictly increasing times
        t[i] = max(t[i], t[i - 1] + 1e-3)
    v = np.gradient(Q, t, axis=0) if k > 1 else np.zeros_like(Q)
    v[0] = v[-1] = 0.0
    return t, v


class IiwaMoveIt(RosChainArm):
    """The real iiwa: straight moves planned by MoveIt's Cartesian path, timed by the arm's law, executed by MoveIt."""

    def __init__(self, chain: Chain, options: IiwaOptions):
        r = options.real
        self._responses: dict[str, Any] = {}
        self._resp_cv = threading.Condition()
        self._ids = itertools.count(1)
        self._goal: str | None = None
        self._goal_end = 0.0
        self.last_result: dict | None = None
        self._aborted: str | None = None
        super().__init__(chain, options, r, r.joint_state_topic, r.joint_names, "lbr_iiwa")

    def _topic(self, part: str) -> str:
        return f"{self.o.real.execute_action}/{part}"

    def _setup(self) -> None:
        self.send({"op": "advertise", "topic": self._topic("goal"), "type": "moveit_msgs/ExecuteTrajectoryActionGoal"})
        self.send({"op": "advertise", "topic": self._topic("cancel"), "type": "actionlib_msgs/GoalID"})
        self.send({"op": "subscribe", "topic": self._topic("result"),
                   "type": "moveit_msgs/ExecuteTrajectoryActionResult"})

    def _teardown(self) -> list[dict]:
        return [{"op": "unsubscribe", "topic": self._topic("result")},
                {"op": "unadvertise", "topic": self._topic("goal")},
                {"op": "unadvertise", "topic": self._topic("cancel")}]

    def _on_op(self, msg: dict) -> None:
        from softlab_plugins.rosbridge import MalformedMessage

        if msg["op"] == "service_response" and isinstance(msg.get("id"), str):
            with self._resp_cv:
                if msg["id"] in self._responses:
                    self._responses[msg["id"]] = msg
                    self._resp_cv.notify_all()
        elif msg["op"] == "publish" and msg.get("topic") == self._topic("result"):
            m = msg.get("msg")
            status = m.get("status") if isinstance(m, dict) else None
            gid = status.get("goal_id") if isinstance(status, dict) else None
            if not isinstance(gid, dict) or not isinstance(gid.get("id"), str) \
                    or isinstance(status.get("status"), bool) or not isinstance(status.get("status"), int):
                raise MalformedMessage("execute_trajectory result without status.goal_id.id and status.status")
            if gid["id"] == self._goal:
                self.last_result = {"status": status["status"], "text": str(status.get("text", ""))[:200]}
                if status["status"] not in (SUCCEEDED, PREEMPTED):  # aborted, rejected, lost: once, at moving()
                    self._aborted = (f"MoveIt ended {gid['id']} with status {status['status']} "
                                     f"({self.last_result['text'] or 'no text'})")
                self._goal = None

    def call_service(self, service: str, args: dict) -> dict:
        """The values of a rosbridge call_service; DeviceFault(kind="connection") on a timeout or a failed call."""
        rid = f"softlab-{self.device}-{next(self._ids)}"
        with self._resp_cv:
            self._responses[rid] = None
        self.send({"op": "call_service", "id": rid, "service": service, "args": args})
        end = time.monotonic() + self.o.real.service_timeout_s
        with self._resp_cv:
            while self._responses[rid] is None:
                left = end - time.monotonic()
                if left <= 0 or self.error is not None:
                    self._responses.pop(rid, None)
                    self._check()
                    raise DeviceFault(f"{self.device}: no answer from {service} in {self.o.real.service_timeout_s:g} s "
                                      "(is move_group running?)", device=self.device, kind="connection")
                self._resp_cv.wait(min(left, 0.05))
            resp = self._responses.pop(rid)
        if resp.get("result") is False or not isinstance(resp.get("values"), dict):
            raise DeviceFault(f"{self.device}: {service} failed: {str(resp.get('values'))[:200]}",
                              device=self.device, kind="connection")
        return resp["values"]

    def _trajectory(self, values: dict) -> tuple[float, int, np.ndarray]:
        """(fraction, MoveIt error code, joint waypoints (k, 7) in the arm's joint order) of a GetCartesianPath reply."""
        def bad(why: str) -> DeviceFault:
            return DeviceFault(f"{self.device}: malformed reply of {self.o.real.cartesian_path_service}: {why}",
                               device=self.device, kind="connection")

        frac = values.get("fraction")
        code = (values.get("error_code") or {}).get("val") if isinstance(values.get("error_code"), dict) else None
        if isinstance(frac, bool) or not isinstance(frac, (int, float)) or not -1.0 <= float(frac) <= 1.0:
            raise bad(f"fraction {frac!r}")
        if isinstance(code, bool) or not isinstance(code, int):
            raise bad("no error_code.val")
        if frac < MIN_FRACTION or code != 1:
            return float(frac), code, np.empty((0, self.chain.n))
        jt = (values.get("solution") or {}).get("joint_trajectory") if isinstance(values.get("solution"), dict) else None
        if not isinstance(jt, dict) or not isinstance(jt.get("joint_names"), list) or not isinstance(jt.get("points"), list):
            raise bad("no solution.joint_trajectory with joint_names and points")
        if sorted(jt["joint_names"]) != sorted(self.names) or not jt["points"]:
            raise bad(f"joint_names {jt['joint_names']!r} are not the arm's {self.names}")
        idx = [jt["joint_names"].index(n) for n in self.names]
        Q = np.empty((len(jt["points"]), self.chain.n))
        for i, pt in enumerate(jt["points"]):
            pos = pt.get("positions") if isinstance(pt, dict) else None
            if not isinstance(pos, list) or len(pos) != self.chain.n \
                    or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in pos):
                raise bad(f"point {i} has no {self.chain.n} positions")
            Q[i] = [float(pos[j]) for j in idx]
        if not np.isfinite(Q).all():
            raise bad("a position is not finite")
        if ((Q < self.chain.lower - LIMIT_MARGIN) | (Q > self.chain.upper + LIMIT_MARGIN)).any():
            raise bad("a waypoint is outside the joint limits")
        return float(frac), code, Q

    def move_to(self, pos: Any, quat: Any, *, speed: Any = None) -> str | None:
        self._check()
        if self._goal is not None:  # MoveIt plans from the measured state: the running goal stops first
            self.stop()
            end = time.monotonic() + self.o.real.result_timeout_s
            while self._goal is not None and time.monotonic() < end:
                self._check()
                time.sleep(0.002)
            if self._goal is not None:
                raise DeviceFault(f"{self.device}: the cancelled goal {self._goal} reported no result in "
                                  f"{self.o.real.result_timeout_s:g} s", device=self.device, kind="stale")
        move, _, why = self.plan(pos, quat, speed)
        if why is not None:
            return why
        r = self.o.real
        goal_wrist = transform(move.p1, move.q1)
        flange = np.linalg.inv(self.chain.base) @ goal_wrist @ np.linalg.inv(self.chain.tool)
        q_now = self.measured()
        values = self.call_service(r.cartesian_path_service, {
            "header": {"stamp": stamp(time.time()), "frame_id": r.planning_frame},
            "start_state": {"joint_state": {"name": self.names, "position": [float(x) for x in q_now]},
                            "is_diff": False},
            "group_name": r.group_name, "link_name": r.link_name,
            "waypoints": [pose_message(flange, r.planning_frame)],
            "max_step": float(self.o.path_step),
            "jump_threshold": 0.0,  # MoveIt's jump check off: the arm's own path check (check_path) did it
            "avoid_collisions": True,
        })
        frac, code, Q = self._trajectory(values)
        if len(Q) == 0:
            return (f"unreachable: MoveIt's Cartesian path covers {max(frac, 0.0):.0%} of the straight line "
                    f"(error code {code})")
        end = self.chain.fk(Q[-1])
        off = float(np.linalg.norm(end[:3, 3] - goal_wrist[:3, 3]))
        turn = quat_angle(mat_to_quat(end[:3, :3]), move.q1)
        if off > 0.005 or turn > math.radians(3):
            raise DeviceFault(f"{self.device}: MoveIt's path ends {off * 1000:.1f} mm, {math.degrees(turn):.1f}° from "
                              "the goal by softlab's kinematics: check link_name, planning_frame and the wrist offset",
                              device=self.device, kind="command")
        t, v = retime(self.chain, move, Q)
        gid = f"softlab-{self.device}-{next(self._ids)}-{time.time():.3f}"
        points = [{"positions": [float(x) for x in Q[i]], "velocities": [float(x) for x in v[i]],
                   "accelerations": [], "effort": [], "time_from_start": stamp(float(t[i]))} for i in range(len(Q))]
        now = stamp(time.time())
        goal = {"header": {"stamp": now, "frame_id": ""}, "goal_id": {"stamp": now, "id": gid},
                "goal": {"trajectory": {
                    "joint_trajectory": {"header": {"stamp": {"secs": 0, "nsecs": 0}, "frame_id": r.planning_frame},
                                         "joint_names": self.names, "points": points},
                    "multi_dof_joint_trajectory": {"header": {"stamp": {"secs": 0, "nsecs": 0}, "frame_id": ""},
                                                   "joint_names": [], "points": []}}}}
        self._goal, self._goal_end, self.last_result = gid, time.monotonic() + float(t[-1]), None
        self.send({"op": "publish", "topic": self._topic("goal"), "msg": goal})
        return None

    def moving(self) -> bool:
        self._check()
        if self._aborted is not None:  # the arm is not where the plan put it: the trial's fault, not the link's
            why, self._aborted = self._aborted, None
            raise DeviceFault(f"{self.device}: {why}", device=self.device, kind="command")
        if self._goal is None:
            return False
        if time.monotonic() > self._goal_end + self.o.real.result_timeout_s:
            gid, self._goal = self._goal, None
            raise DeviceFault(f"{self.device}: no result for {gid} from {self.o.real.execute_action} "
                              f"{self.o.real.result_timeout_s:g} s after its planned end", device=self.device,
                              kind="stale")
        return True

    def stop(self) -> None:
        gid = self._goal
        if gid is not None:
            self.send({"op": "publish", "topic": self._topic("cancel"),
                       "msg": {"stamp": {"secs": 0, "nsecs": 0}, "id": gid}})


class LbrIiwa(ChainArmPlugin):
    """KUKA LBR iiwa 14: the wrist on straight Cartesian moves (sim: the world's wrist; real: MoveIt over rosbridge)."""

    name = "lbr_iiwa"
    arm = "lbr_iiwa14"
    summary = ("KUKA LBR iiwa 14 7-DoF arm: straight Cartesian wrist moves with IK checks "
               "(sim: the world's wrist; real: MoveIt Cartesian path + execute over rosbridge)")
    Options = IiwaOptions

    @classmethod
    def real(cls, chain: Chain, options: Any):
        return IiwaMoveIt(chain, options)
