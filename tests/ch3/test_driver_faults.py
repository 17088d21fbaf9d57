"""The serial driver against a scripted device on a pty pair: what the device sends is checked at the boundary.

A line whose CRC holds but whose numbers are out of range (or NaN) is a
DeviceFault of kind "reading", and the driver sends the gripper to its
safe state (IDLE) before raising. A line that fails its CRC is dropped.
"""

import os
import threading
import time
import tty

import pytest

from softlab.errors import DeviceFault
from softlab_plugins.grippers.mag_gripper import protocol as pr
from softlab_plugins.grippers.mag_gripper.real import SerialMagGripper


def frame(body: str) -> bytes:
    return b"$" + body.encode() + b"*" + f"{pr.crc8(body.encode()):02X}".encode() + b"\n"


class ScriptedDevice:
    """Answers every request with ACK (STAT with ``status``); records the commands it got."""

    def __init__(self, status="IDLE,500,500,0,0,0,0,4"):
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.port = os.ttyname(slave)
        self._slave = slave
        self.status, self.commands, self.stop, self.mute = status, [], False, False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        buf = b""
        while not self.stop:
            try:
                buf += os.read(self.master, 256)
            except OSError:
                return
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                body = line[1:line.index(b"*")].decode()
                seq, cmd = body.split(",")[:2]
                self.commands.append(cmd)
                if self.mute:  # the link is gone: nothing comes back
                    continue
                extra = {"PING": ",MG1", "STAT": f",{self.status},300"}.get(cmd, "")
                os.write(self.master, frame(f"{seq},ACK,{cmd}{extra}"))

    def send(self, line: bytes):
        os.write(self.master, line)

    def close(self):
        self.stop = True
        os.close(self.master)
        os.close(self._slave)


@pytest.fixture
def device():
    d = ScriptedDevice()
    yield d
    d.close()


@pytest.mark.parametrize("bad", ["T,99,PRE,nan,960,0,1,0,0,4", "T,99,PRE,2000,960,0,1,0,0,4",
                                 "T,99,PRE,500,960,0,7,0,0,4"])
def test_out_of_range_reading_is_a_fault_and_the_gripper_goes_safe(device, bad):
    g = SerialMagGripper(device.port, timeout=0.5, heartbeat=0.5)
    try:
        assert g.state() == "IDLE"
        device.send(frame(bad))
        time.sleep(0.15)
        with pytest.raises(DeviceFault) as exc:
            g.opening()
        assert exc.value.kind == "reading"
        assert "IDLE" in device.commands[-2:]  # safe state sent before the fault was raised
    finally:
        g.close()


def test_line_failing_its_crc_is_dropped_not_a_value(device):
    g = SerialMagGripper(device.port, timeout=0.5, heartbeat=0.5)
    try:
        good = frame("T,99,PRE,960,960,0,1,0,0,4")
        device.send(good.replace(b"960,960", b"100,960"))  # corrupted on the way
        time.sleep(0.15)
        assert g.dropped_lines >= 1
        assert g.status()["pos"] == 500  # the STAT answer, not the corrupted line's 100
    finally:
        g.close()


def test_no_answer_is_a_connection_fault(device):
    g = SerialMagGripper(device.port, timeout=0.3, heartbeat=0.5)
    try:
        device.mute = True
        with pytest.raises(DeviceFault) as exc:
            g.pre_grasp()
        assert exc.value.kind == "connection"
        assert device.commands[-2:] == ["PRE", "IDLE"]  # the safe state was tried before raising
    finally:
        g.close()
