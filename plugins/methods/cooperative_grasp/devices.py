"""Devices of the ch. 4 rig that only the transport simulation has: the virtual operator and the patch's corners.

The ch. 4 method sees devices only (``ctx.devices``), never the world. What the
simulation knows that the method needs is offered here as sensor roles of the
rig, sim backend only:

``virtual_operator`` (role ``operator``)
    The simulated person. ``assign(displacement, rotation_axis, rotation_deg)``
    tells them the trial's task (the world's trial reset, with the task: the
    box back at its start, the operator's path planned); then
    ``started()`` (the time they began to move the box, s, or None),
    ``path_done()`` (they have followed the path to its end), ``placed()``
    (they have let go), ``goal()`` (the box's target pose: position, 3 floats,
    and rotation, 9 floats row-major) and ``params()`` (the operator's drawn
    parameters). There is no real counterpart: on a real rig the operator is a
    person; the ``real`` backend builds an :class:`Absent` stand-in, so that one
    rig file serves both backends, and the method runs without the role (it
    ends the trial when the plate rests at the target).

``patch_contact`` (role ``contact``)
    ``corners()``: how many of the patch's four corners press on the box
    (the world's contact evaluation). A real rig would need sensors at the
    corners (none is modelled): the ``real`` backend is an :class:`Absent`
    stand-in.

The shared devices live with their kinds: the velocity arm in
``softlab_plugins.arms.velocity_arm``, the ATI Net F/T in
``softlab_plugins.sensors.netft``, motion capture (the box's pose) in
``softlab_plugins.sensors.mocap``.
"""

from __future__ import annotations

import math
from typing import Any

from softlab.errors import SoftlabError
from softlab.hardware.interfaces import DevicePlugin


def _transport_world(world: Any, name: str) -> Any:
    if world is None or not callable(getattr(world, "begin_task", None)) or getattr(world, "sim", None) is None:
        raise SoftlabError(
            f"the sim backend of '{name}' needs the cooperative_transport_world",
            hint="add `world: {plugin: cooperative_transport_world}` to the protocol",
        )
    return world


class Absent:
    """What a sim-only device builds on a real rig: it says it does not exist, and the method leaves its role out."""

    absent = True
    QUERIES = ()

    def __init__(self, name: str, why: str):
        self.why = f"'{name}' does not exist on a real rig: {why}"

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        pass


class SimOperator:
    """The transport world's virtual operator as a device: told the task, asked how far they are."""

    # assign() changes what the simulated person does: a command (refused after an emergency stop)
    COMMANDS = {"assign": None}
    QUERIES = ("started", "path_done", "placed", "goal", "params")

    def __init__(self, world: Any):
        self._world = world
        self._op: Any = None  # the world's operator of this trial (assign makes it)

    def assign(self, displacement: Any, rotation_axis: Any, rotation_deg: float) -> None:
        """Tell the operator the task: move the box by ``displacement`` (m, world frame), turning it by
        ``rotation_deg`` about ``rotation_axis``. Resets the world for the trial the engine reset it for."""
        from .operator import TaskPath

        w = self._world
        if w._participant is None:
            raise SoftlabError("the virtual operator has no participant: the world was not reset for a trial",
                               hint="the engine resets the world before each trial; a test calls world.reset(trial, "
                                    "participant) first")
        depth = w.options.box.size[2]
        w.begin_task(TaskPath(
            start=(0.0, 0.0, depth / 2 + 0.0),
            displacement=tuple(displacement),
            rotation_axis=tuple(rotation_axis),
            rotation=math.radians(rotation_deg),
        ))
        self._op = w.operator

    def _operator(self) -> Any:
        if self._op is None or self._op is not self._world.operator:
            raise SoftlabError("the virtual operator has no task for this trial: assign() it first")
        return self._op

    # asked every control cycle in their phase: the operator object directly, no checks
    def started(self) -> float | None:
        return self._op.t_start

    def path_done(self) -> bool:
        return self._op.phase >= 1.0

    def placed(self) -> bool:
        return self._op.t_done is not None

    def goal(self) -> tuple[tuple, tuple]:
        op = self._operator()
        return (tuple(op.task.target().tolist()),
                tuple((op.task.target_rotation() @ op.R0).reshape(9).tolist()))

    def params(self) -> dict:
        self._operator()
        return self._world.params.to_dict()

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        pass


class VirtualOperator(DevicePlugin):
    """The simulated operator of the transport world (sim only: on a real rig the operator is a person)."""

    kind = "sensor"
    name = "virtual_operator"
    summary = "The transport world's virtual operator: given the task, reports start, path end and placement (sim only)"
    backends = ("sim", "real")

    @classmethod
    def build(cls, options: Any, backend: str, world: Any | None, role: str):
        if backend == "real":
            return Absent(cls.name, "the operator is a person, not a device")
        return SimOperator(_transport_world(world, cls.name))


class SimPatchContact:
    """The patch corners that press on the box, from the world's last contact evaluation."""

    QUERIES = ("corners",)

    def __init__(self, sim: Any):
        self._sim = sim

    def corners(self) -> float:
        """How many of the four patch corners touch the box (0 to 4)."""
        return float(sum(self._sim.in_contact))

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        pass


class PatchContact(DevicePlugin):
    """Contact at the patch's corners (sim only: the world's contact region)."""

    kind = "sensor"
    name = "patch_contact"
    summary = "How many of the compliant patch's corners touch the box (sim only)"
    backends = ("sim", "real")

    @classmethod
    def build(cls, options: Any, backend: str, world: Any | None, role: str):
        if backend == "real":
            return Absent(cls.name, "no corner contact sensor is modelled for the real plate")
        return SimPatchContact(_transport_world(world, cls.name).sim)


def sim_devices(world: Any, ft: dict | None = None, *, observers: bool = True) -> dict[str, Any]:
    """The ch. 4 rig's sim devices on ``world`` without an engine (tests, benchmarks): role -> device.

    ``ft``: options of the F/T sensor's sim backend; ``observers=False`` leaves out box, operator
    and contact (the method then runs as on a real rig without them). The engine builds the same
    devices from the rig file (devices/rigs/ch4_sawyer_ft.yaml) and puts guards in front of them.
    """
    from softlab_plugins.arms.velocity_arm import VelocityArm
    from softlab_plugins.sensors.mocap import MocapPose
    from softlab_plugins.sensors.netft import NetFT

    out = {"arm": VelocityArm.build(VelocityArm.Options(), "sim", world, "arm"),
           "ft": NetFT.build(NetFT.Options(sim=ft or {}), "sim", world, "ft")}
    if observers:
        out["box"] = MocapPose.build(MocapPose.Options(), "sim", world, "box")
        out["operator"] = VirtualOperator.build(None, "sim", world, "operator")
        out["contact"] = PatchContact.build(None, "sim", world, "contact")
    return out
