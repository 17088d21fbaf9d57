"""The RBO Hand 2 device plugin: the ``sim`` backend (MuJoCo lumped-parameter model).

No real backend: the hand's valve controller has no published protocol
softlab could speak. One closure input drives all 7 chambers (with the
valves' delays); seven inputs drive them one by one in the order thumb,
index, middle, ring, little, palm_thumb, palm_ulnar.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from softlab.hardware.interfaces import DevicePlugin


class RboHand2(DevicePlugin):
    """RBO Hand 2: 7 PneuFlex chambers (5 fingers, 2 palm), inputs in [0, 1] of full pressure."""

    kind = "hand"
    name = "rbo_hand2"
    summary = "RBO Hand 2: pneumatic soft hand, lumped-parameter MuJoCo model (sim only)"
    backends = ("sim",)

    class Options(BaseModel):
        """Options of the RBO Hand 2."""

        model_config = ConfigDict(extra="forbid")
        valve_delays: bool = Field(True, description="apply the valves' dead times between fingers")

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        from softlab.errors import SoftlabError
        from softlab_plugins.methods.closure_signature.simhand import MujocoHand, hand_delays

        if backend != "sim":
            raise SoftlabError("rbo_hand2 has only a sim backend", hint="use --backend sim for this device")
        o = cls.options_from(options)
        hand = MujocoHand("rbo_hand2", None, hand_delays("rbo_hand2") if o.valve_delays else None)
        if world is not None and callable(getattr(world, "attach", None)):
            world.attach(hand)
        return hand
