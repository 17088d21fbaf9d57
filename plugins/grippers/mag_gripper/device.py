"""The Mag-Gripper device plugin: options, backends and the rig's endpoints."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

from softlab.hardware.interfaces import DevicePlugin, Endpoint


class MagGripper(DevicePlugin):
    """Mag-Gripper (thesis ch. 3): jaw gripper with an electromagnet and an FSR; sim plant or firmware over serial."""

    kind = "gripper"
    name = "mag_gripper"
    summary = "Mag-Gripper: jaws 0-13 cm, electromagnet with a duty limit, FSR contact; sim or serial (RN42)"
    backends = ("sim", "real")

    class Options(BaseModel):
        """Options of the Mag-Gripper."""

        model_config = ConfigDict(extra="forbid")
        port: str = Field("/dev/rfcomm0", description="serial device (real): the RN42's SPP port, /dev/tty*, "
                          "/dev/serial/by-id/*, COM<n>; the simavr harness's /dev/pts/<N>")
        baudrate: int = Field(115200, gt=0, le=1_000_000, description="baud")
        timeout: float = Field(0.5, gt=0, le=10, description="s, reply timeout")
        heartbeat: float = Field(0.15, gt=0, le=1, description="s between heartbeats (the firmware's watchdog: 0.5 s)")
        threshold: int = Field(300, ge=1, le=1023, description="FSR contact threshold (ADC counts)")

        @field_validator("port")
        @classmethod
        def _port_is_a_device(cls, port: str) -> str:
            from .protocol import check_port

            return check_port(port)

    @classmethod
    def endpoints(cls, options: BaseModel) -> list[Endpoint]:
        o = cls.options_from(options)
        return [Endpoint("serial", o.port, 0, "Mag-Gripper firmware serial line (RN42 Bluetooth SPP)")]

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        o = cls.options_from(options)
        if backend == "real":
            from .real import SerialMagGripper

            g = SerialMagGripper(o.port, o.baudrate, o.timeout, o.heartbeat, role=role)
            try:
                g.set_threshold(o.threshold)
            except Exception:
                g.close()
                raise
            return g
        from .sim import SimMagGripper

        g = SimMagGripper(threshold=o.threshold)
        if world is not None and callable(getattr(world, "attach", None)):
            world.attach(g)
        return g
