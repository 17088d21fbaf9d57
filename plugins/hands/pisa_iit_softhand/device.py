"""The Pisa/IIT SoftHand device plugin: ``sim`` (MuJoCo, adaptive synergy) and ``real`` (qbAPI over serial).

The real backend opens a serial device: ``/dev/tty*``, ``/dev/cu.*`` (macOS),
``/dev/serial/by-id/*`` or ``/dev/serial/by-path/*``, ``COM<n>`` (Windows).
pyserial's other URL handlers are refused when the protocol is validated
(:func:`check_port`): ``spy://...?file=PATH`` writes a file, ``socket://`` and
``rfc2217://`` open network connections, so a protocol file could otherwise
write or connect anywhere through one option. The one exception is the
firmware emulator of :mod:`.qbapi` on a loopback TCP port,
``socket://127.0.0.1:PORT``, and only with ``allow_emulator: true`` in the
device's options. A reply that does not come within the timeout, or a port
that fails, raises DeviceFault; the engine then puts the rig in its safe state
(motors off).
"""

from __future__ import annotations

import re
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from softlab.errors import DeviceFault, SoftlabError
from softlab.hardware.interfaces import DevicePlugin, Endpoint

from . import qbapi


# device paths only: one name after /dev/tty, /dev/cu. or /dev/serial/by-id|by-path/, no "..": nothing but a tty
_DEVICE_PATH = re.compile(r"/dev/(tty[A-Za-z0-9_.:-]+|cu\.[A-Za-z0-9_.:-]+|serial/by-(id|path)/[A-Za-z0-9_.:+-]+)")
_COM_PORT = re.compile(r"(\\\\\.\\)?COM[1-9][0-9]{0,2}", re.IGNORECASE)
_EMULATOR = re.compile(r"socket://(127\.0\.0\.1|\[::1\]):([0-9]{1,5})")


def check_port(port: str, allow_emulator: bool = False) -> str:
    """The port if it names a serial device (or, with ``allow_emulator``, a loopback emulator); ValueError otherwise.

    pyserial's URL handlers (``spy://``, ``socket://``, ``rfc2217://``,
    ``loop://``, ``hwgrep://``, ``alt://``) would let a protocol file write
    files or open network connections through this one option.
    """
    if not isinstance(port, str) or not port or len(port) > 256:
        raise ValueError("the port must be a serial device path, e.g. /dev/ttyUSB0 or COM3")
    if ".." not in port and (_DEVICE_PATH.fullmatch(port) or _COM_PORT.fullmatch(port)):
        return port
    m = _EMULATOR.fullmatch(port)
    if m and 1 <= int(m.group(2)) <= 65535:
        if allow_emulator:
            return port
        raise ValueError(f"{port!r} is an emulator on a loopback TCP port: set `allow_emulator: true` in this "
                         "device's options to use it")
    raise ValueError(f"{port!r} is not a serial device: use /dev/tty*, /dev/serial/by-id/*, COM<n>, or "
                     "socket://127.0.0.1:PORT with `allow_emulator: true` for the firmware emulator "
                     "(other pyserial URLs can write files or open network connections)")


class QbSoftHand:
    """A qb SoftHand on a serial line (Hand protocol); closure 1.0 is ``max_position`` ticks."""

    def __init__(self, url: str, device_id: int = 1, baudrate: int = qbapi.BAUDRATE, timeout: float = 0.1,
                 max_position: int = qbapi.MAX_POSITION, allow_emulator: bool = False):
        import serial

        self.device_id = device_id
        self.max_position = max_position
        try:
            check_port(url, allow_emulator)  # again here: the constructor is public (scripts, tests)
        except ValueError as exc:
            # a configuration error, not something that happened to a device
            raise SoftlabError(f"refusing the SoftHand port: {exc}",
                               hint="a serial device path, or socket://127.0.0.1:PORT with allow_emulator") from None
        try:
            if url.startswith("socket://"):
                self.port = serial.serial_for_url(url, baudrate=baudrate, timeout=timeout)
            else:  # a device path: serial.Serial never interprets it as a URL
                self.port = serial.Serial(url, baudrate=baudrate, timeout=timeout)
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
            try:
                chunk = self.port.read(max(1, self.port.in_waiting or 1))
            except Exception as exc:  # the line dropped (socket closed, adapter unplugged): a device fault
                raise DeviceFault(f"SoftHand read failed: {exc}", device="pisa_iit_softhand", kind="connection") from None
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
        # before port: its validator reads it
        allow_emulator: bool = Field(False, description="accept socket://127.0.0.1:PORT (the qbAPI firmware emulator) as the port")
        port: str = Field("/dev/ttyUSB0", description="serial device (real backend): /dev/tty*, /dev/serial/by-id/*, COM<n>; "
                          "socket://127.0.0.1:PORT only with allow_emulator")
        device_id: int = Field(1, ge=0, le=255, description="qbAPI device id")
        baudrate: int = Field(qbapi.BAUDRATE, gt=0, description="baud (the hand runs at 2 Mbaud)")
        timeout: float = Field(0.1, gt=0, description="s, reply timeout")
        max_position: int = Field(qbapi.MAX_POSITION, gt=0, description="motor ticks at full closure")

        @field_validator("port")
        @classmethod
        def _port_is_a_device(cls, port: str, info: ValidationInfo) -> str:
            return check_port(port, bool(info.data.get("allow_emulator", False)))

    @classmethod
    def endpoints(cls, options: BaseModel) -> list[Endpoint]:
        o = cls.options_from(options)
        m = _EMULATOR.fullmatch(o.port)
        if m:
            return [Endpoint("tcp", m.group(1).strip("[]"), int(m.group(2)), "qbAPI firmware emulator")]
        return [Endpoint("serial", o.port, 0, "SoftHand qbAPI serial line")]

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        o = cls.options_from(options)
        if backend == "real":
            return QbSoftHand(o.port, o.device_id, o.baudrate, o.timeout, o.max_position, o.allow_emulator)
        from softlab_plugins.methods.closure_signature.simhand import MujocoHand

        hand = MujocoHand("pisa_iit_softhand", o.side)
        if world is not None and callable(getattr(world, "attach", None)):
            world.attach(hand)
        return hand
