"""The ``cloth_view`` device (sim only): the garment's mesh and the jaw tips, as a photograph of the painted cloth.

The thesis measured §3.3.3's jaw marks with tempera on the tips and a look at
the garment afterwards. In simulation the world reports what those marks are
computed from (``MagGripperTableWorld.cloth_state``): the cloth's vertices now
and laid flat, its triangles, the fabric's half thickness, and where the tips'
inner bottom edges are. The measures themselves are ``measures.py``'s. A real
rig has no such device: the method then leaves the §3.3.3 metrics out.
"""

from __future__ import annotations

from typing import Any

from softlab.errors import SoftlabError
from softlab.hardware.interfaces import DevicePlugin


class SimClothView:
    """``read()``: the world's ``cloth_state()`` (a dict of arrays, metres)."""

    def __init__(self, world: Any):
        self._state = world.cloth_state

    def read(self) -> dict:
        return self._state()

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        pass


class ClothView(DevicePlugin):
    """The simulated garment's mesh and the gripper's tips (sim only; the §3.3.3 measures)."""

    kind = "sensor"
    name = "cloth_view"
    summary = "Sim only: the garment's mesh (now and laid flat) and the Mag-Gripper's tips, for the §3.3.3 measures"
    backends = ("sim",)

    @classmethod
    def build(cls, options, backend: str, world: Any | None, role: str):
        if backend != "sim":
            raise SoftlabError(f"'{cls.name}' has no backend '{backend}': it reads a simulated garment",
                               hint=f"leave the role '{role}' out of a real rig")
        if not callable(getattr(world, "cloth_state", None)):
            raise SoftlabError(f"the sim backend of '{cls.name}' needs a world with a cloth (mag_gripper_table)",
                               hint="add `world: {plugin: mag_gripper_table}` to the protocol")
        return SimClothView(world)
