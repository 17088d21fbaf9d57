"""The `touchscreen` sensor plugin class (registered by the fingerpen plugin module)."""

from __future__ import annotations

import ipaddress
from typing import Any, Optional

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from softlab.errors import SoftlabError
from softlab.hardware.interfaces import DevicePlugin


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class TouchscreenOptions(BaseModel):
    """Touchscreen options (CSS px; the device pixel ratio converts to device pixels)."""

    model_config = ConfigDict(extra="forbid")

    width_px: float = Field(390.0, gt=0, le=20000, description="canvas width (CSS px)")
    height_px: float = Field(844.0, gt=0, le=20000, description="canvas height (CSS px)")
    device_pixel_ratio: float = Field(3.0, gt=0, le=20, description="device px per CSS px (recorded with the data)")
    rate_hz: float = Field(50.0, gt=0, description="nominal touch sampling rate (Hz)")
    reaction_s: float = Field(0.5, ge=0, description="sim: mean delay from stimulus to first touch (s)")
    # -- the real backend: the capture page (softlab_plugins.sensors.touchscreen.server) ----------------
    host: str = Field("127.0.0.1", description="real: address the page is served on (a loopback one; "
                                               "lan: true for the LAN)")
    port: int = Field(8765, ge=0, le=65535, description="real: TCP port of the page (0: any free port)")
    lan: bool = Field(False, description="real: serve on the LAN (softlab run --lan): HTTPS, a per-run token "
                                         "in the URL")
    lan_host: Optional[str] = Field(None, description="real, lan: the LAN address to bind (default: this machine's)")
    cert_file: Optional[str] = Field(None, description="real, lan: PEM certificate (default: self-signed, made once)")
    key_file: Optional[str] = Field(None, description="real, lan: the certificate's PEM key")
    cert_dir: Optional[str] = Field(None, description="real, lan: where the self-signed certificate is kept "
                                                      "(default ~/.local/share/softlab/touchscreen)")
    url_file: Optional[str] = Field(None, description="real: also write the page's address to this file")
    announce: bool = Field(True, description="real: print the page's address on stderr when the rig is built")
    reconnect_s: float = Field(10.0, gt=0, le=3600, description="real: a page away longer than this in a trial "
                                                                "is a device fault (s)")
    screen_width_mm: Optional[float] = Field(None, gt=0, le=5000, description="the screen's physical width, its "
                                             "short side (mm): the metrics come out in mm (required by real)")

    @field_validator("host", "lan_host")
    @classmethod
    def _address(cls, v):
        if v is None:
            return v
        if v != "localhost":
            try:
                ipaddress.ip_address(v)
            except ValueError:
                raise ValueError(f"'{v}' is not an IP address (or localhost)") from None
        return v

    @model_validator(mode="after")
    def _localhost_unless_lan(self):
        if not self.lan and not _loopback(self.host):
            raise ValueError(f"host {self.host} is not a loopback address: serving beyond this machine needs "
                             "lan: true (softlab run --lan), which adds the token and HTTPS")
        return self


class Touchscreen(DevicePlugin):
    """A touchscreen that records touches {t, x, y, stroke, pointer} in CSS px."""

    kind = "sensor"
    name = "touchscreen"
    summary = "touch samples {t, x, y, stroke, pointer} in CSS px; sim: a virtual writer; real: a browser page"
    Options = TouchscreenOptions
    backends = ("sim", "real")

    @classmethod
    def backend_problem(cls, options: BaseModel, backend: str) -> tuple[str, str] | None:
        # a browser reports CSS px, never the screen's size: without it a real trial's metrics could not be
        # put in mm, and a real run would be compared in px with a virtual one in mm (or the reverse)
        if backend == "real" and getattr(options, "screen_width_mm", None) is None:
            return ("the touchscreen's real backend needs screen_width_mm, the screen's physical width (its short "
                    "side, mm): browsers do not report it, and the metrics are in mm",
                    "add screen_width_mm to the rig's screen options: the display area's short side from the "
                    "maker's sheet, or measured with a ruler edge to edge of the lit area")
        return None

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        if backend == "real":
            problem = cls.backend_problem(options, backend)
            if problem is not None:
                raise SoftlabError(problem[0], hint=problem[1])
            from softlab_plugins.sensors.touchscreen.real import RealTouchscreen

            return RealTouchscreen(options, role)
        from softlab_plugins.sensors.touchscreen.device import SimTouchscreen

        return SimTouchscreen(options, role)
