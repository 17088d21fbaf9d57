"""softlab plugin ``human_hand``: registers the paradigmatic human hand model as a hand device.

Kept light (pydantic only): the kinematics loads when a device is built.
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field

from softlab.hardware.interfaces import DevicePlugin
from softlab.hookspecs import hookimpl


class HumanHand(DevicePlugin):
    """20-DoF paradigmatic human hand (thesis ch. 5): FingerPen/FreeFinger postures and manipulability."""

    kind: ClassVar[str] = "hand"
    name: ClassVar[str] = "human_hand"
    summary: ClassVar[str] = "20-DoF human hand model (SynGrasp paradigmatic): FingerPen/FreeFinger postures and manipulability"
    backends: ClassVar[tuple[str, ...]] = ("sim",)

    class Options(BaseModel):
        """Options of the human hand model."""

        model_config = ConfigDict(extra="forbid")

        posture: Literal["fingerpen", "freefinger"] = Field(
            "fingerpen", description="posture that closure 1 reaches: the solved FingerPen or the FreeFinger reference"
        )
        scale: float = Field(1.0, ge=0.3, le=3.0, description="hand size factor (1 = the paradigmatic hand)")
        plane_tilt_deg: float = Field(0.0, ge=-90, le=90, description="writing-plane tilt about the hand's transverse axis (deg)")

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        from softlab.errors import SoftlabError

        if backend != "sim":
            raise SoftlabError(
                f"human_hand has no '{backend}' backend: a human hand is modelled, not driven",
                hint="use backend: sim for this device",
            )
        import math

        from softlab_plugins.hands.human_hand.device import SimHumanHand

        opts = cls.options_from(options)
        return SimHumanHand(opts.posture, opts.scale, math.radians(opts.plane_tilt_deg))


@hookimpl
def register_hands(register) -> None:
    register(HumanHand)
