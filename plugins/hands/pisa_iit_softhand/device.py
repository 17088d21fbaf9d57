"""The Pisa/IIT SoftHand device plugin: ``sim`` (MuJoCo, adaptive synergy) and ``real`` (qbAPI over serial).

The real backend opens its port with ``serial.serial_for_url`` so that
``socket://127.0.0.1:PORT`` (the firmware emulator of :mod:`.qbapi`) or
``loop://`` can stand in for the hand. A reply that does not come within the
timeout, or a port that fails, raises DeviceFault; the engine then puts the
rig in its safe state (motors off).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from softlab.errors import DeviceFault
from softlab.hardware.interfaces import DevicePlugin

from . import qbapi


class QbSoftHand:
    """A qb SoftHand on a serial line (Hand protocol); closure 1.0 is ``max_position`` ticks."""

    def __init__(self, url: str, device_id: int = 1, baudrate: int = qbapi.BAUDRATE, timeout: float = 0.1,
                 max_position: int = qbapi.MAX_POSITION):
        import serial

        self.device_id = device_id
        self.max_position = max_position
        try:
            self.port = serial.serial_for_url(url, baudrate=baudrate, timeout=timeout)
        except (serial.SerialException, ValueError, OSError) as exc:
            raise DeviceFault(f"cannot open the SoftHand at {url}: {exc}", device="pisa_iit_softhand", kind="connection") from None
        self.parser = qbapi.FrameParser()
        self._write(qbapi.activate(device_id, True))

    def _write(self, data: bytes) -> None:
        try:
            self.port.write(data)
            self.port.flush()
        except Exception as exc:
            raise DeviceFault(f"SoftHand write failed: {exc}", device="pisa_iit_softhand", kind="connection") from None

    def set_closure(self, closure: Any) -> None:
        c = float(closure)
        if not 0.0 <= c <= 1.0:
            raise ValueError(f"closure must be in [0, 1], got {c}")
        self._write(qbapi.set_inputs(self.device_id, int(round(c * self.max_position)), 0))

    def closure(self) -> float:
        self._write(qbapi.get_measurements(self.device_id))
        for _ in range(64):  # bounded: each read waits at most the port's timeout
            chunk = self.port.read(max(1, self.port.in_waiting or 1))
            if not chunk:
                break
            for dev, payload in self.parser.feed(chunk):
                if dev == self.device_id and payload[:1] == bytes([qbapi.GET_MEASUREMENTS]) and len(payload) >= 3:
                    pos = int.from_bytes(payload[1:3], "big", signed=True)
                    return max(0.0, min(1.0, pos / self.max_position))
        raise DeviceFault("the SoftHand did not answer GET_MEASUREMENTS in time", device="pisa_iit_softhand", kind="stale")

    def safe_state(self) -> None:
        try:
            self.port.write(qbapi.activate(self.device_id, False))
            self.port.flush()
        except Exception:  # must never raise
            pass

    def close(self) -> None:
        self.safe_state()
        try:
            self.port.close()
        except Exception:
            pass


class PisaIitSoftHand(DevicePlugin):
    """Pisa/IIT SoftHand: one synergy input in [0, 1]; sim (MuJoCo) or real (qbAPI serial)."""

    kind = "hand"
    name = "pisa_iit_softhand"
    summary = "Pisa/IIT SoftHand: one-synergy soft hand; sim in MuJoCo, real over qbAPI serial"
    backends = ("sim", "real")

    class Options(BaseModel):
        """Options of the SoftHand."""

        model_config = ConfigDict(extra="forbid")
        side: Literal["right", "left"] = Field("right", description="right or left hand")
        port: str = Field("/dev/ttyUSB0", description="serial port or pyserial URL (real backend), e.g. socket://127.0.0.1:5555")
        device_id: int = Field(1, ge=0, le=255, description="qbAPI device id")
        baudrate: int = Field(qbapi.BAUDRATE, gt=0, description="baud (the hand runs at 2 Mbaud)")
        timeout: float = Field(0.1, gt=0, description="s, reply timeout")
        max_position: int = Field(qbapi.MAX_POSITION, gt=0, description="motor ticks at full closure")

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        o = cls.options_from(options)
        if backend == "real":
            return QbSoftHand(o.port, o.device_id, o.baudrate, o.timeout, o.max_position)
        from softlab_plugins.methods.closure_signature.simhand import MujocoHand

        hand = MujocoHand("pisa_iit_softhand", o.side)
        if world is not None and callable(getattr(world, "attach", None)):
            world.attach(hand)
        return hand
