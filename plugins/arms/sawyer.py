"""The ``sawyer`` arm device: Rethink Robotics Sawyer (thesis ch. 1: the right SoftHand and the RBO Hand 2).

Kinematics from ``devices/arms/sawyer.yaml`` (:mod:`softlab_plugins.arms.chain`);
the interface and the sim backend are :mod:`softlab_plugins.arms.chain_arm`'s.

real: the Intera SDK's joint interface over rosbridge (ROS 1). The arm's own
IK turns the straight Cartesian move into joint positions, streamed at
``publish_rate_hz`` as ``intera_core_msgs/JointCommand`` in POSITION_MODE (1)
on ``/robot/limb/right/joint_command``; between moves the last command is
republished (a hold: Intera drops a joint command stream that stops for
0.2 s). Joint states come from ``/robot/joint_states`` (sensor_msgs/
JointState, checked by :mod:`softlab_plugins.arms.ros_arm`). If the joint
states go stale during a move, the move brakes and the next call is a
``DeviceFault(kind="stale")``. Stop and safe state: brake on the path and hold.
A new move while one runs brakes the running one and starts from rest where
it stopped (the joints never see a jump in velocity). An arm that trails its
command by more than ``tracking_tolerance`` for ``tracking_timeout_s`` (an
e-stop, a collision, the arm disabled) stops the stream for good and is a
``DeviceFault(kind="command")``: a re-enabled arm must not jump to a held
command.
"""

from __future__ import annotations

import threading
import time
from typing import Any, ClassVar

from pydantic import Field, field_validator

from softlab.lazyimport import module
from softlab_plugins.arms.chain import Chain, transform
from softlab_plugins.arms.chain_arm import ArmOptions, ChainArmPlugin
from softlab_plugins.arms.ros_arm import RosChainArm, RosLinkOptions, stamp
from softlab_plugins.rosbridge import check_ros_name

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

POSITION_MODE = 1  # intera_core_msgs/JointCommand


class SawyerRealOptions(RosLinkOptions):
    """The Intera SDK link of the real Sawyer."""

    joint_state_topic: str = Field("/robot/joint_states", description="sensor_msgs/JointState of the arm")
    command_topic: str = Field("/robot/limb/right/joint_command",
                               description="intera_core_msgs/JointCommand input (POSITION_MODE)")
    publish_rate_hz: float = Field(100.0, ge=10, le=1000,
                                   description="Hz, joint commands (Intera drops a stream silent for 0.2 s)")
    tracking_tolerance: float = Field(0.2, gt=0, le=1.0,
                                      description="rad: a joint trailing its command by more ...")
    tracking_timeout_s: float = Field(0.5, gt=0, le=10,
                                      description="s: ... for this long stops the stream (e-stop, collision)")

    _names = field_validator("joint_state_topic", "command_topic")(
        classmethod(lambda cls, v: check_ros_name(v)))


class SawyerOptions(ArmOptions):
    """Options of the sawyer device."""

    ARM: ClassVar[str] = "sawyer"

    real: SawyerRealOptions = Field(default_factory=SawyerRealOptions, description="real backend (rosbridge)")


class SawyerIntera(RosChainArm):
    """The real Sawyer: straight moves streamed as joint positions from the arm's own IK."""

    def __init__(self, chain: Chain, options: SawyerOptions):
        r = options.real
        self.rate_hz = r.publish_rate_hz
        self._move = None
        self._t0 = 0.0
        self._q_cmd: np.ndarray | None = None
        self._off_since: float | None = None
        self.commands = 0
        self._mlock = threading.Lock()
        super().__init__(chain, options, r, r.joint_state_topic, chain.spec.names, "sawyer")

    def _setup(self) -> None:
        self.send({"op": "advertise", "topic": self.o.real.command_topic, "type": "intera_core_msgs/JointCommand"})

    def _teardown(self) -> list[dict]:
        return [{"op": "unadvertise", "topic": self.o.real.command_topic}]

    def _publish(self, q: np.ndarray) -> None:
        msg = {"header": {"stamp": stamp(time.time()), "frame_id": ""}, "mode": POSITION_MODE, "names": self.names,
               "position": [float(x) for x in q], "velocity": [], "acceleration": [], "effort": []}
        self.send({"op": "publish", "topic": self.o.real.command_topic, "msg": msg})
        self.commands += 1

    def _tick(self, now: float) -> None:
        with self._mlock:
            move, q = self._move, self._q_cmd
            if move is not None:
                t = now - self._t0
                if not self.fresh(now):
                    move.brake(t)
                    self._fail(f"no valid joint state on {self.joint_topic} for {self.link.joint_timeout_s:g} s "
                               "during a move: braked", "stale")
                p, quat = move.at(t)
                sol, why = self.chain.ik(transform(p, quat), q, restarts=0)
                if sol is None:  # the path was checked: losing it is a fault, not an outcome
                    self._move = None
                    self._fail(f"the IK lost the checked path ({why}): holding", "command")
                else:
                    q = self._q_cmd = sol
                    if move.done(t):
                        self._move = None
        if q is None:
            return
        if not self._following(q, now):
            return
        self._publish(q)

    def _following(self, q: np.ndarray, now: float) -> bool:
        """False (and the stream stopped for good) when the arm has trailed its command by more than
        tracking_tolerance for tracking_timeout_s: an e-stop, a collision or the arm disabled. The stream
        must not go on: a re-enabled arm would jump to the held command."""
        with self._lock:
            meas = self._q
        r = self.o.real
        if meas is not None and float(np.max(np.abs(meas - q))) > r.tracking_tolerance:
            if self._off_since is None:
                self._off_since = now
            elif now - self._off_since > r.tracking_timeout_s:
                with self._mlock:
                    self._move, self._q_cmd = None, None
                self._fail(f"the arm has trailed its joint command by more than {r.tracking_tolerance:g} rad for "
                           f"{r.tracking_timeout_s:g} s (e-stop, collision or disabled?): commands stopped", "command")
                return False
        else:
            self._off_since = None
        return True

    def move_to(self, pos: Any, quat: Any, *, speed: Any = None) -> str | None:
        self._check()
        self._settle()
        with self._mlock:
            start = None if self._q_cmd is None else self._q_cmd.copy()
        if start is not None and np.abs(start - self.measured()).max() > 0.05:
            start = None  # the arm is not where it was told to be (e.g. moved by hand): start from where it is
        move, path, why = self.plan(pos, quat, speed, start)
        if why is not None:
            return why
        with self._mlock:
            self._q_cmd = path[0][0].copy()
            self._move, self._t0 = move, time.monotonic()
        return None

    def _settle(self) -> None:
        """A move still running brakes, and this waits for the stop (the new move starts from rest there)."""
        with self._mlock:
            move, t0 = self._move, self._t0
        if move is None:
            return
        move.brake(time.monotonic() - t0)
        end = t0 + move.end_time + 1.0  # the brake's own length, and a second of slack for the link's thread
        while time.monotonic() < end:
            with self._mlock:
                if self._move is None:
                    return
            self._check()
            time.sleep(0.002)
        raise DeviceFault("sawyer: the previous move did not stop in time", device="sawyer", kind="stale")

    def moving(self) -> bool:
        self._check()
        with self._mlock:
            return self._move is not None

    def stop(self) -> None:
        with self._mlock:
            if self._move is not None:
                self._move.brake(time.monotonic() - self._t0)


class Sawyer(ChainArmPlugin):
    """Rethink Sawyer: the wrist on straight Cartesian moves (sim: the world's wrist; real: Intera over rosbridge)."""

    name = "sawyer"
    arm = "sawyer"
    summary = ("Rethink Sawyer 7-DoF arm: straight Cartesian wrist moves with IK checks "
               "(sim: the world's wrist; real: Intera joint commands over rosbridge)")
    Options = SawyerOptions

    @classmethod
    def real(cls, chain: Chain, options: Any):
        return SawyerIntera(chain, options)
