"""The Mag-Gripper's serial line protocol, host side: frames, CRC-8, and the checked parse of every line.

A frame is ``$BODY*CK\\n``: BODY comma-separated ASCII fields, CK the CRC-8
(polynomial 0x07, init 0) of BODY as two upper-case hex digits. Host →
device: ``$SEQ,CMD[,ARG...]*CK``. Device → host: ``$SEQ,ACK,CMD[,...]``,
``$SEQ,NAK,REASON[,...]``, telemetry ``$T,MS,STATE,POS,TARGET,FSR,MAG,MOTOR,HEAT,FLAGS``
and events ``$E,MS,NAME,ARG``. The firmware's twin is
``devices/mag_gripper/firmware/link.c``; docs/ch3_mag_gripper.md is the reference.

Every number from the device is ASCII digits only (``int()`` would take
``"1_0"``, ``" 7"`` or Arabic-Indic digits; a float field would take
``nan``) and checked against its range here, at the boundary: a line that
fails is a :class:`FrameError`, never a value.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

MAX_LINE = 64
STATES = ("IDLE", "PRE", "GRASP", "REL", "FAULT")
NAK_REASONS = frozenset({"CK", "SEQ", "FMT", "LEN", "CMD", "ARG", "STATE", "FAULT"})
EVENTS = frozenset({"BOOT", "CONTACT", "TIMEOUT", "DUTY", "STALL", "WDOG", "POT"})
FLAG_DUTY, FLAG_STALL, FLAG_ARMED = 1, 2, 4
ADC_MAX = 1023
_DIGITS = re.compile(r"[0-9]{1,10}")
_FRAME = re.compile(rb"\$([\x20-\x7e]*)\*([0-9A-F]{2})\r?\n?")


class FrameError(ValueError):
    """A line that is not a well-formed, in-range frame (kept short: it goes into a DeviceFault message)."""


class CorruptLine(FrameError):
    """Not a frame, or its CRC fails: the line was damaged on the way (noise), the device said nothing."""


def crc8(data: bytes) -> int:
    """CRC-8/SMBUS (poly 0x07, init 0), as the firmware's link_crc8."""
    crc = 0
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def encode(seq: int, cmd: str, *args: int | str) -> bytes:
    """One host → device frame. ``seq`` 1..65535; arguments are decimal integers 0..65535 or names."""
    if not 1 <= int(seq) <= 65535:
        raise ValueError(f"sequence number {seq} outside 1..65535")
    fields = [str(int(seq)), cmd]
    for a in args:
        if isinstance(a, bool) or not isinstance(a, (int, str)):
            raise ValueError(f"frame arguments are integers or names, got {a!r}")
        if isinstance(a, int) and not 0 <= a <= 65535:
            raise ValueError(f"frame argument {a} outside 0..65535")
        fields.append(str(a))
    body = ",".join(fields).encode("ascii")
    if any(c in body for c in b"$*\n\r") or len(body) + 4 > MAX_LINE:
        raise ValueError(f"frame body {body!r} too long or holds a reserved character")
    return b"$" + body + b"*" + f"{crc8(body):02X}".encode() + b"\n"


def _uint(text: str, lo: int, hi: int, what: str) -> int:
    if not _DIGITS.fullmatch(text):
        raise FrameError(f"{what} {text[:12]!r} is not a decimal number")
    v = int(text)
    if not lo <= v <= hi:
        raise FrameError(f"{what} {v} outside {lo}..{hi}")
    return v


@dataclass(frozen=True)
class Ack:
    seq: int
    cmd: str
    values: tuple[str, ...]


@dataclass(frozen=True)
class Nak:
    seq: int  # 0 when the firmware could not read the frame's number (a checksum or format error)
    reason: str
    last_seq: int | None = None  # NAK SEQ: the last sequence number the firmware accepted


@dataclass(frozen=True)
class Telemetry:
    """One status report: STATE, actuator position and target and FSR (ADC counts), magnet, motor, heat (ms)."""

    ms: int
    state: str
    pos: int
    target: int
    fsr: int
    magnet: bool
    motor: int
    heat: int
    flags: int


@dataclass(frozen=True)
class Event:
    ms: int
    name: str
    arg: int


def status_from(fields: list[str], ms: int) -> Telemetry:
    """The eight status fields (STATE..FLAGS) of a telemetry line or a STAT answer, range-checked."""
    if len(fields) != 8:
        raise FrameError(f"a status has 8 fields, got {len(fields)}")
    state = fields[0]
    if state not in STATES:
        raise FrameError(f"unknown state {state[:12]!r}")
    motor_text = fields[5]
    motor = -_uint(motor_text[1:], 1, 1, "motor") if motor_text.startswith("-") else _uint(motor_text, 0, 1, "motor")
    return Telemetry(
        ms=ms, state=state,
        pos=_uint(fields[1], 0, ADC_MAX, "position"),
        target=_uint(fields[2], 0, ADC_MAX, "target"),
        fsr=_uint(fields[3], 0, ADC_MAX, "FSR"),
        magnet=bool(_uint(fields[4], 0, 1, "magnet")),
        motor=motor,
        heat=_uint(fields[6], 0, 65535, "heat"),
        flags=_uint(fields[7], 0, 7, "flags"),
    )


def parse_line(line: bytes) -> Ack | Nak | Telemetry | Event:
    """One device → host line, checked: raises FrameError for anything but a well-formed in-range frame
    (CorruptLine when the line itself is damaged: no frame, or a CRC that fails)."""
    if not isinstance(line, (bytes, bytearray)):
        raise CorruptLine("a line is bytes")
    if len(line) > MAX_LINE + 2:
        raise CorruptLine(f"line of {len(line)} bytes is longer than {MAX_LINE}")
    m = _FRAME.fullmatch(bytes(line).strip(b"\x00"))
    if m is None:
        raise CorruptLine(f"not a frame: {bytes(line)[:24]!r}")
    body, ck = m.group(1), int(m.group(2), 16)
    if crc8(body) != ck:
        raise CorruptLine(f"checksum {ck:02X} does not match the body's {crc8(body):02X}")
    if b"$" in body or b"*" in body:
        raise FrameError("reserved character inside the body")
    fields = body.decode("ascii").split(",")
    if any(f == "" for f in fields):
        raise FrameError("empty field")
    head = fields[0]
    if head == "T":
        if len(fields) != 10:
            raise FrameError(f"telemetry has 10 fields, got {len(fields)}")
        return status_from(fields[2:], _uint(fields[1], 0, 2**32 - 1, "time"))
    if head == "E":
        if len(fields) != 4:
            raise FrameError(f"an event has 4 fields, got {len(fields)}")
        if fields[2] not in EVENTS:
            raise FrameError(f"unknown event {fields[2][:12]!r}")
        return Event(_uint(fields[1], 0, 2**32 - 1, "time"), fields[2], _uint(fields[3], 0, 2**32 - 1, "event argument"))
    seq = _uint(head, 0, 65535, "sequence number")
    if len(fields) < 3:
        raise FrameError("a reply has a kind and a command or reason")
    if fields[1] == "ACK":
        return Ack(seq, fields[2], tuple(fields[3:]))
    if fields[1] == "NAK":
        if fields[2] not in NAK_REASONS:
            raise FrameError(f"unknown NAK reason {fields[2][:12]!r}")
        last = _uint(fields[3], 0, 65535, "last sequence number") if len(fields) == 4 and fields[2] == "SEQ" else None
        if len(fields) > (4 if fields[2] == "SEQ" else 3):
            raise FrameError("too many fields in a NAK")
        return Nak(seq, fields[2], last)
    raise FrameError(f"unknown reply kind {fields[1][:12]!r}")


# device paths only (no pyserial URL: spy:// writes files, socket:// connects anywhere). The RN42's
# SPP is /dev/rfcommN on Linux, /dev/cu.RN42-XXXX-SPP on macOS, COMn on Windows; the simavr harness is a pty.
_PORT = re.compile(r"/dev/(tty[A-Za-z0-9_.:-]+|rfcomm[0-9]{1,3}|pts/[0-9]{1,6}|cu\.[A-Za-z0-9_.:-]+|"
                   r"serial/by-(id|path)/[A-Za-z0-9_.:+-]+)")
_COM = re.compile(r"(\\\\\.\\)?COM[1-9][0-9]{0,2}", re.IGNORECASE)


def check_port(port: str) -> str:
    """The port if it names a serial device; ValueError otherwise."""
    if isinstance(port, str) and 0 < len(port) <= 256 and ".." not in port and (
            _PORT.fullmatch(port) or _COM.fullmatch(port)):
        return port
    raise ValueError(f"{port!r} is not a serial device: use /dev/rfcomm<N> or /dev/tty* (the RN42's Bluetooth "
                     "serial port), /dev/pts/<N> (the simavr harness), /dev/serial/by-id/*, or COM<n>")
