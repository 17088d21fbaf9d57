"""The `touchscreen` sensor plugin class (registered by the fingerpen plugin module)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from softlab.hardware.interfaces import DevicePlugin


class TouchscreenOptions(BaseModel):
    """Touchscreen options (CSS px; the device pixel ratio converts to device pixels)."""

    model_config = ConfigDict(extra="forbid")

    width_px: float = Field(390.0, gt=0, description="canvas width (CSS px)")
    height_px: float = Field(844.0, gt=0, description="canvas height (CSS px)")
    device_pixel_ratio: float = Field(3.0, gt=0, description="device px per CSS px (recorded with the data)")
    rate_hz: float = Field(50.0, gt=0, description="nominal touch sampling rate (Hz)")
    reaction_s: float = Field(0.5, ge=0, description="sim: mean delay from stimulus to first touch (s)")


class Touchscreen(DevicePlugin):
    """A touchscreen that records touches {t, x, y, stroke, pointer} in CSS px."""

    kind = "sensor"
    name = "touchscreen"
    summary = "touch samples {t, x, y, stroke, pointer} in CSS px; sim backend: a virtual writer"
    Options = TouchscreenOptions
    backends = ("sim",)

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        if backend != "sim":
            from softlab.errors import SoftlabError

            raise SoftlabError(
                f"touchscreen has no '{backend}' backend yet",
                hint="use --backend sim; the browser capture page comes in a later release",
            )
        from softlab_plugins.sensors.touchscreen.device import SimTouchscreen

        return SimTouchscreen(options, role)
