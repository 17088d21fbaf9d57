"""The Mag-Gripper's ``real`` backend: the firmware over a serial port (the RN42's Bluetooth SPP) through pyserial.

One reader thread reads every line the firmware sends and parses it with
:func:`.protocol.parse_line` (checked CRC, digits, ranges): telemetry keeps
the latest status, events queue up, ACK/NAK wake the request waiting for
their sequence number. One request is in flight at a time. A heartbeat
thread sends ``HB`` every ``heartbeat`` seconds so that the firmware's
watchdog (``hb_ms``) stays quiet while the link lives.

Faults, each a DeviceFault after the gripper was sent to its safe state
(``IDLE``; the firmware's own watchdog is the backstop when even that
cannot get through):

- no answer within ``timeout`` or a failed heartbeat: kind ``connection``;
- a checksummed line whose numbers are out of range, or telemetry older than
  ``stale_after``: kind ``reading`` / ``stale``;
- the firmware reporting WDOG or POT (its watchdog or a broken potentiometer):
  kind ``watchdog`` / ``device``;
- a NAK: kind ``nak`` (with the reason).

A line that fails its CRC is dropped and counted (Bluetooth noise), not a fault.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque

from softlab.errors import DeviceFault, SoftlabError

from . import protocol as pr
from .gripper import MagGripperBase


class SerialMagGripper(MagGripperBase):
    """The Mag-Gripper's firmware on a serial line."""

    def __init__(self, port: str, baudrate: int = 115200, timeout: float = 0.5, heartbeat: float = 0.15,
                 stale_after: float = 0.5, role: str = "mag_gripper"):
        import serial

        try:
            pr.check_port(port)
        except ValueError as exc:
            raise SoftlabError(f"refusing the Mag-Gripper port: {exc}",
                               hint="give the gripper's serial device in the rig file's port option") from None
        self.role, self.timeout, self.stale_after = role, float(timeout), float(stale_after)
        try:
            self.port = serial.Serial(port, baudrate=baudrate, timeout=0.02, write_timeout=self.timeout)
        except (serial.SerialException, ValueError, OSError) as exc:
            raise DeviceFault(f"cannot open the Mag-Gripper at {port}: {exc}", device=role, kind="connection") from None
        self.port.reset_input_buffer()
        self._cv = threading.Condition()
        self._write_lock = threading.Lock()
        self._request_lock = threading.Lock()
        self._replies: dict[int, pr.Ack | pr.Nak] = {}
        self._pending = 0
        self._seq = 0
        self._latest: pr.Telemetry | None = None
        self._latest_at = 0.0
        self._events: deque[pr.Event] = deque(maxlen=256)
        self._fault: DeviceFault | None = None
        self.dropped_lines = 0
        self._closing = False
        self._reader = threading.Thread(target=self._read_loop, name="mag_gripper-reader", daemon=True)
        self._reader.start()
        try:
            self._hello()
        except DeviceFault:
            self._closing = True
            self.port.close()
            raise
        self._hb_period = float(heartbeat)
        self._hb = threading.Thread(target=self._heartbeat_loop, name="mag_gripper-heartbeat", daemon=True)
        self._hb.start()

    # -- the link ------------------------------------------------------------------------------
    def _hello(self) -> None:
        """PING until answered; a NAK SEQ (firmware still up from an earlier session) moves our numbers past its."""
        for _ in range(3):
            try:
                ack = self._request("PING")
                if ack.values[:1] != ("MG1",):
                    raise DeviceFault(f"unknown firmware {ack.values!r}", device=self.role, kind="device")
                return
            except DeviceFault as exc:
                if exc.kind != "seq":
                    raise
        raise DeviceFault("the firmware refused every sequence number", device=self.role, kind="connection")

    def _read_loop(self) -> None:
        buf = b""
        while not self._closing:
            try:
                # what is waiting, or block for one byte: read(256) would wait for 256 bytes or the timeout
                chunk = self.port.read(self.port.in_waiting or 1)
            except Exception as exc:  # the port went away
                self._set_fault(DeviceFault(f"Mag-Gripper read failed: {exc}", device=self.role, kind="connection"))
                return
            if not chunk:
                continue
            buf += chunk
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                self._on_line(line + b"\n")
            if len(buf) > 4 * pr.MAX_LINE:  # no newline in a long run: noise
                buf, self.dropped_lines = b"", self.dropped_lines + 1

    def _on_line(self, line: bytes) -> None:
        try:
            msg = pr.parse_line(line)
        except pr.CorruptLine:
            self.dropped_lines += 1
            return
        except pr.FrameError as exc:
            # a frame whose CRC holds but whose numbers do not: the device, not the line, is wrong
            self._set_fault(DeviceFault(f"Mag-Gripper sent a bad reading: {exc}", device=self.role, kind="reading"))
            return
        if isinstance(msg, pr.Telemetry):
            with self._cv:
                self._latest, self._latest_at = msg, time.monotonic()
        elif isinstance(msg, pr.Event):
            self._events.append(msg)
            if msg.name in ("WDOG", "POT"):
                kind = "watchdog" if msg.name == "WDOG" else "device"
                self._set_fault(DeviceFault(f"Mag-Gripper firmware fault {msg.name} ({msg.arg}) at {msg.ms} ms: "
                                            "magnet off, actuator stopped", device=self.role, kind=kind))
        else:
            with self._cv:
                seq = msg.seq if msg.seq else self._pending  # NAK 0: the frame in flight could not be read
                if seq == self._pending:
                    self._replies[seq] = msg
                    self._cv.notify_all()

    def _set_fault(self, fault: DeviceFault) -> None:
        with self._cv:
            if self._fault is None:
                self._fault = fault
            self._cv.notify_all()

    def _raise_fault(self) -> None:
        fault = self._fault
        if fault is not None:
            self.safe_state()
            raise fault

    def _request(self, cmd: str, *args: int, timeout: float | None = None) -> pr.Ack:
        with self._request_lock:
            with self._cv:
                self._seq = self._seq % 65535 + 1
                seq = self._pending = self._seq
                self._replies.pop(seq, None)
            frame = pr.encode(seq, cmd, *args)
            try:
                with self._write_lock:
                    self.port.write(frame)
            except Exception as exc:
                raise DeviceFault(f"Mag-Gripper write failed: {exc}", device=self.role, kind="connection") from None
            wait = self.timeout if timeout is None else timeout
            deadline = time.monotonic() + wait
            with self._cv:
                while seq not in self._replies:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        self._pending = 0
                        raise DeviceFault(f"no answer to {cmd} within {wait:g} s: the link is down",
                                          device=self.role, kind="connection")
                    self._cv.wait(left)
                reply = self._replies.pop(seq)
                self._pending = 0
                if cmd not in ("HB", "PING", "STAT"):
                    # telemetry sent before the command no longer tells the state: the next read asks (STAT)
                    self._latest = None
        if isinstance(reply, pr.Nak):
            if reply.reason == "SEQ" and reply.last_seq is not None:
                with self._cv:
                    self._seq = reply.last_seq  # the next request continues after the firmware's last
                raise DeviceFault(f"{cmd} refused: stale sequence number {seq}", device=self.role, kind="seq")
            raise DeviceFault(f"{cmd} refused by the firmware: {reply.reason}", device=self.role, kind="nak")
        return reply

    def _heartbeat_loop(self) -> None:
        while not self._closing:
            time.sleep(self._hb_period)
            if self._closing or self._fault is not None:
                continue
            try:
                self._request("HB")
            except DeviceFault as exc:
                if exc.kind == "connection":
                    self._set_fault(DeviceFault(f"heartbeat lost: {exc}", device=self.role, kind="connection"))

    # -- MagGripperBase ---------------------------------------------------------------------------
    def _send(self, cmd: str, *args: int) -> tuple[str, ...]:
        self._raise_fault()
        try:
            return self._request(cmd, *args).values
        except DeviceFault as exc:
            if exc.kind == "connection":
                self.safe_state()
            raise

    def _status(self) -> pr.Telemetry:
        self._raise_fault()
        with self._cv:
            latest, at = self._latest, self._latest_at
        if latest is None or time.monotonic() - at > self.stale_after:
            # telemetry off or late: ask
            values = self._send("STAT")
            try:
                latest = pr.status_from(list(values[:8]), 0)
            except pr.FrameError as exc:
                self.safe_state()
                raise DeviceFault(f"Mag-Gripper sent a bad status: {exc}", device=self.role, kind="reading") from None
        return latest

    def events(self) -> list[tuple[int, str, int]]:
        return [(e.ms, e.name, e.arg) for e in list(self._events)]

    def wait_contact(self, timeout: float) -> bool:
        """Wait until the FSR closes the jaws (True), or ``timeout`` s / the firmware's pre-grasp timeout (False)."""
        t = float(timeout)
        if math.isnan(t) or not 0.0 <= t <= 600.0:
            raise ValueError(f"timeout {t!r} s outside [0, 600] s")
        deadline = time.monotonic() + t
        while True:
            st = self._status().state
            if st != "PRE":
                return st == "GRASP"
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.01)

    def safe_state(self) -> None:
        """Magnet off, actuator stopped (IDLE), best effort with a short timeout; never raises."""
        try:
            if not self._closing:
                self._request("IDLE", timeout=0.2)
        except Exception:
            pass

    def close(self) -> None:
        try:
            if not self._closing and self._fault is None:
                self._request("BYE", timeout=0.2)  # disarms the firmware's watchdog: a clean goodbye
        except Exception:
            pass
        self._closing = True
        try:
            self._reader.join(0.5)
            self.port.close()
        except Exception:
            pass
