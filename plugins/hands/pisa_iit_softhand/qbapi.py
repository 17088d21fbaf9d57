"""The qbrobotics serial protocol (qbAPI) of the qb SoftHand, and a firmware emulator for tests.

Frame: ``::`` (0x3a 0x3a), device id, length (payload + 1), payload, LRC
(XOR of the payload bytes). Integers are int16 big-endian. Commands used:

- ACTIVATE 128 with one byte: 3 turns the motors on, 0 off (no reply);
- SET_INPUTS 130 with two int16 (motor references, ticks; the SoftHand uses
  the first) (no reply);
- GET_MEASUREMENTS 132: the reply is a frame with payload 132 followed by
  three int16 (motor 1, motor 2, the closure encoder; softlab reads motor 1).

Example (published): set closure 9500 for id 1 is
``3a 3a 01 06 82 25 1c 00 00 bb``; the line runs at 2 Mbaud 8N1.

Assumptions of softlab, written in the docs: full closure is 19000 ticks
(``MAX_POSITION``), replies come within the serial timeout or the device is
faulty, and the emulator moves the motor to its reference at a fixed speed
(instantly by default) while it is active.
"""

from __future__ import annotations

import socket
import struct
import threading

ACTIVATE = 128
SET_INPUTS = 130
GET_MEASUREMENTS = 132
MAX_POSITION = 19000
BAUDRATE = 2_000_000


def lrc(payload: bytes) -> int:
    """XOR of the payload bytes."""
    out = 0
    for b in payload:
        out ^= b
    return out


def frame(device_id: int, payload: bytes) -> bytes:
    """A complete qbAPI frame for ``payload`` (command byte first)."""
    if not 0 <= device_id <= 255:
        raise ValueError(f"device id {device_id} out of 0..255")
    return b"::" + bytes([device_id, len(payload) + 1]) + payload + bytes([lrc(payload)])


def set_inputs(device_id: int, motor1: int, motor2: int = 0) -> bytes:
    return frame(device_id, bytes([SET_INPUTS]) + struct.pack(">hh", motor1, motor2))


def activate(device_id: int, on: bool = True) -> bytes:
    return frame(device_id, bytes([ACTIVATE, 3 if on else 0]))


def get_measurements(device_id: int) -> bytes:
    return frame(device_id, bytes([GET_MEASUREMENTS]))


def measurements_reply(device_id: int, positions: tuple[int, int, int]) -> bytes:
    return frame(device_id, bytes([GET_MEASUREMENTS]) + struct.pack(">hhh", *positions))


class FrameParser:
    """Incremental frame decoder: ``feed(bytes)`` returns complete (id, payload) frames.

    A frame whose LRC does not match is dropped and counted in ``bad``; the
    decoder resynchronises on the next ``::``.
    """

    def __init__(self) -> None:
        self.buf = bytearray()
        self.bad = 0

    def feed(self, data: bytes) -> list[tuple[int, bytes]]:
        self.buf += data
        out = []
        while True:
            start = self.buf.find(b"::")
            if start < 0:
                # keep a trailing ':' that may begin the next header
                self.buf = self.buf[-1:] if self.buf.endswith(b":") else bytearray()
                return out
            del self.buf[:start]
            if len(self.buf) < 4:
                return out
            dev, length = self.buf[2], self.buf[3]
            if length < 1:
                self.bad += 1
                del self.buf[:2]
                continue
            total = 4 + length
            if len(self.buf) < total:
                return out
            payload = bytes(self.buf[4 : 4 + length - 1])
            check = self.buf[4 + length - 1]
            if lrc(payload) == check:
                out.append((dev, payload))
                del self.buf[:total]
            else:
                self.bad += 1
                del self.buf[:2]


class SoftHandEmulator:
    """A qb SoftHand firmware emulator on a loopback TCP port (``socket://127.0.0.1:PORT`` for pyserial).

    It speaks the frames above for one device id. ``speed`` is ticks per
    reply-exchange step (None: the motor reaches its reference at once).
    ``mute`` makes it stop answering (a dead device); ``log`` keeps every
    frame received, for byte-level checks.
    """

    def __init__(self, device_id: int = 1, speed: int | None = None):
        self.device_id = device_id
        self.speed = speed
        self.active = False
        self.reference = 0
        self.position = 0
        self.mute = False
        self.log: list[bytes] = []
        self._srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._srv.bind(("127.0.0.1", 0))
        self._srv.listen(1)
        self.port = self._srv.getsockname()[1]
        self._stop = threading.Event()
        self.disconnected = threading.Event()  # set when a client has closed its connection
        self._thread = threading.Thread(target=self._serve, name="qb-softhand-emulator", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"socket://127.0.0.1:{self.port}"

    def _move(self) -> None:
        if not self.active:
            return
        if self.speed is None:
            self.position = self.reference
        else:
            step = max(-self.speed, min(self.speed, self.reference - self.position))
            self.position += step

    def _serve(self) -> None:
        self._srv.settimeout(0.2)
        while not self._stop.is_set():
            try:
                conn, _ = self._srv.accept()
            except OSError:
                continue
            conn.settimeout(0.2)
            parser = FrameParser()
            with conn:
                while not self._stop.is_set():
                    try:
                        data = conn.recv(4096)
                    except socket.timeout:
                        continue
                    except OSError:
                        break
                    if not data:
                        break
                    for dev, payload in parser.feed(data):
                        self.log.append(frame(dev, payload))
                        if dev != self.device_id or not payload:
                            continue
                        self._handle(conn, payload)
            self.disconnected.set()

    def _handle(self, conn: socket.socket, payload: bytes) -> None:
        cmd = payload[0]
        if cmd == ACTIVATE and len(payload) >= 2:
            self.active = payload[1] == 3
        elif cmd == SET_INPUTS and len(payload) >= 5:
            self.reference = struct.unpack(">h", payload[1:3])[0]
        elif cmd == GET_MEASUREMENTS:
            self._move()
            if not self.mute:
                conn.sendall(measurements_reply(self.device_id, (self.position, self.position, self.position)))

    def close(self) -> None:
        self._stop.set()
        try:
            self._srv.close()
        finally:
            self._thread.join(timeout=2)
