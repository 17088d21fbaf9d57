"""The Mag-Gripper firmware itself, run in simavr with the harness's plant: the driver over the harness's pty.

Every assertion on the magnet and the motor reads the simulated chip's pins
(the harness's GPIO state), not what the firmware says about them.
"""

import subprocess
import time

import pytest
import serial

from softlab.errors import DeviceFault
from softlab_plugins.grippers.mag_gripper import protocol as pr
from softlab_plugins.grippers.mag_gripper.linkage import HALF_OPENING, OPEN_WIDTH


def until(pred, timeout=3.0, every=0.02):
    """Poll ``pred`` until it is true (returns True) or ``timeout`` s pass (returns False). Not a timed assertion:
    the bound only ends a test that would otherwise hang."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(every)
    return bool(pred())


def raw_reply(port, frame: bytes, timeout=1.0):
    """Write one frame, return the first ACK/NAK that comes back (telemetry and events skipped)."""
    port.write(frame)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        line = port.readline()
        if not line:
            continue
        try:
            msg = pr.parse_line(line)
        except pr.FrameError:
            continue
        if isinstance(msg, (pr.Ack, pr.Nak)):
            return msg
    raise AssertionError(f"no reply to {frame!r}")


def test_firmware_builds_with_werror_and_fits_the_atmega328p(firmware):
    elf, _ = firmware
    out = subprocess.run(["avr-size", str(elf)], capture_output=True, text=True, check=True).stdout.split("\n")[1]
    text, data, bss = (int(v) for v in out.split()[:3])
    assert text + data <= 30 * 1024  # 32 KiB flash less the 2 KiB Arduino bootloader
    assert data + bss <= 1536  # of 2 KiB SRAM: the rest is the stack


def test_command_round_trip_and_status(gripper, emu):
    s = gripper.status()
    assert s["state"] == "IDLE" and s["magnet"] is False
    gripper.set_opening(0.10)
    assert until(lambda: abs(gripper.opening() - 0.10) < 0.004)
    assert emu.pins()["mag"] == 0


def test_pre_grasp_contact_grasp_release(gripper, emu):
    gripper.pre_grasp()
    assert gripper.configuration() == "pre_grasping"
    assert until(lambda: gripper.opening() > OPEN_WIDTH - 0.004)  # jaws fully open, magnet most prominent
    assert emu.pins()["mag"] == 1
    emu.force(2.0)  # the plate meets the FSR
    assert gripper.wait_contact(2.0)
    assert gripper.configuration() == "grasping"
    assert emu.pins()["mag"] == 0  # magnet off on contact
    assert until(lambda: gripper.opening() < 0.004)  # jaws closed
    assert until(lambda: any(name == "CONTACT" for _, name, _ in gripper.events()), 1.0)
    emu.force(0.0)
    gripper.release()
    assert until(lambda: abs(gripper.opening() - HALF_OPENING) < 0.004)
    # the servo stops inside its dead band (6 counts), which it may reach a few ticks after the opening is
    # within this test's 4 mm: wait for the motor pins, then the magnet must still be off
    assert until(lambda: emu.pins()["in1"] == 0 and emu.pins()["in2"] == 0, 1.0)
    assert abs(gripper.opening() - HALF_OPENING) < 0.004
    assert emu.pins()["mag"] == 0


def test_duty_limit_turns_the_magnet_off(gripper, emu):
    gripper.configure("DUTY", 300)
    gripper.pre_grasp()
    assert until(lambda: emu.pins()["mag"] == 1, 1.0)
    assert until(lambda: emu.pins()["mag"] == 0, 2.0)  # forced off by the heat budget, still pre-grasping
    assert gripper.state() == "PRE"
    assert until(lambda: any(name == "DUTY" for _, name, _ in gripper.events()), 1.0)
    # then it cycles between half and all of the budget (hysteresis), never past it
    for _ in range(10):
        assert gripper.status()["heat_ms"] <= 300
        time.sleep(0.05)


def test_duty_limit_cannot_be_loosened(gripper):
    with pytest.raises(DeviceFault, match="ARG") as exc:
        gripper._send("CFG", "DUTY", 20000)  # past the firmware's compiled maximum
    assert exc.value.kind == "nak"


def test_link_drop_mid_grasp_the_watchdog_releases_the_magnet(gripper, emu):
    gripper.pre_grasp()
    assert until(lambda: emu.pins()["mag"] == 1 and emu.pins()["in1"] == 1, 1.0)  # magnet on, jaws opening
    emu.drop()
    assert until(lambda: emu.pins()["led"] == 1, 2.0)  # the firmware's fault LED: its watchdog tripped
    pins = emu.pins()
    assert pins["mag"] == 0 and pins["in1"] == 0 and pins["in2"] == 0
    with pytest.raises(DeviceFault) as exc:
        assert until(lambda: gripper.state() is None, 2.0)  # the driver notices: the heartbeat went unanswered
    assert exc.value.kind == "connection"


def test_fsr_never_triggers_times_out(gripper, emu):
    gripper.pre_grasp(timeout=0.3)
    assert gripper.wait_contact(3.0) is False
    assert gripper.configuration() == "idle"
    assert emu.pins()["mag"] == 0
    assert until(lambda: any(name == "TIMEOUT" for _, name, _ in gripper.events()), 1.0)
    gripper.grasp()  # then the blind grasp (§3.4.4): the jaws close without a contact
    assert gripper.configuration() == "grasping"
    assert until(lambda: gripper.opening() < 0.004)
    assert emu.pins()["mag"] == 0


def test_corrupted_line_refused_by_checksum(emu):
    with serial.Serial(emu.port, 115200, timeout=0.05) as port:
        good = pr.encode(7, "PRE")
        bad = good.replace(b"PRE", b"PRF")  # one bit flipped on the way, the checksum left as it was
        reply = raw_reply(port, bad)
        assert isinstance(reply, pr.Nak) and reply.reason == "CK"
        time.sleep(0.1)
        assert emu.pins()["mag"] == 0  # the corrupted PRE did nothing
        assert isinstance(raw_reply(port, good), pr.Ack)
        assert until(lambda: emu.pins()["mag"] == 1, 1.0)
        raw_reply(port, pr.encode(8, "BYE"))


def test_stale_and_replayed_sequence_numbers_refused(emu):
    with serial.Serial(emu.port, 115200, timeout=0.05) as port:
        first = pr.encode(10, "PING")
        assert isinstance(raw_reply(port, first), pr.Ack)
        replay = raw_reply(port, first)
        assert isinstance(replay, pr.Nak) and replay.reason == "SEQ" and replay.last_seq == 10
        stale = raw_reply(port, pr.encode(5, "PRE"))
        assert isinstance(stale, pr.Nak) and stale.reason == "SEQ"
        time.sleep(0.1)
        assert emu.pins()["mag"] == 0  # the stale PRE did nothing
        ack = raw_reply(port, pr.encode(11, "PING"))
        assert isinstance(ack, pr.Ack) and ack.values == ("MG1",)
        raw_reply(port, pr.encode(12, "BYE"))


def test_driver_resynchronises_after_an_earlier_session(emu):
    from softlab_plugins.grippers.mag_gripper.real import SerialMagGripper

    with serial.Serial(emu.port, 115200, timeout=0.05) as port:
        raw_reply(port, pr.encode(40000, "PING"))  # the firmware's last number is now far ahead of a new driver's 1
    g = SerialMagGripper(emu.port, timeout=1.0)
    try:
        assert g.state() in ("IDLE", "FAULT")
    finally:
        g.close()


def test_broken_potentiometer_is_a_device_fault(gripper, emu):
    emu.pot(1023)  # a broken wiper reads the rail
    assert until(lambda: emu.pins()["led"] == 1, 2.0)
    with pytest.raises(DeviceFault) as exc:
        until(lambda: gripper.state() is None, 1.0)
    assert exc.value.kind == "device"
    assert emu.pins()["mag"] == 0


def test_garbage_on_the_line_never_breaks_the_firmware(emu):
    """Random lines (seeded): every one refused, none turns the magnet on, and the firmware answers afterwards."""
    import numpy as np

    rng = np.random.default_rng(14)
    alphabet = np.frombuffer(b"$*,\r0123456789ABCDEFPRETHGSLMQ\x00\xff ", dtype=np.uint8)
    with serial.Serial(emu.port, 115200, timeout=0.05) as port:
        for _ in range(10):
            lines = []
            for _ in range(10):
                n = int(rng.integers(0, 90))
                lines.append(bytes(rng.choice(alphabet, n)) + b"\n")
            port.write(b"".join(lines))
            time.sleep(0.1)  # what the 115200-baud line carries in that time
        time.sleep(0.2)
        assert emu.pins()["mag"] == 0
        port.reset_input_buffer()
        ack = raw_reply(port, pr.encode(60000, "PING"))
        assert isinstance(ack, pr.Ack) and ack.values == ("MG1",)
        raw_reply(port, pr.encode(60001, "BYE"))


def test_sim_backend_opens_the_jaws_as_the_firmware_does(emu):
    """The sim backend's plant and servo are the harness's and the firmware's: the jaws take the same (simulated)
    time to open from half, read from the firmware's own 10 ms telemetry stamps."""
    from softlab_plugins.grippers.mag_gripper.sim import SimMagGripper

    with serial.Serial(emu.port, 115200, timeout=0.05) as port:
        assert isinstance(raw_reply(port, pr.encode(1, "CFG", "TEL", 10)), pr.Ack)
        assert isinstance(raw_reply(port, pr.encode(2, "PRE")), pr.Ack)
        t_pre = t_open = None
        end = time.monotonic() + 3.0
        seq = 3
        while t_open is None and time.monotonic() < end:
            try:
                msg = pr.parse_line(port.readline())
            except pr.FrameError:
                continue
            if isinstance(msg, pr.Telemetry) and msg.state == "PRE":
                t_pre = msg.ms if t_pre is None else t_pre
                if msg.pos >= 950:
                    t_open = msg.ms
                port.write(pr.encode(seq, "HB"))
                seq += 1
        port.write(pr.encode(seq, "BYE"))
    assert t_pre is not None and t_open is not None
    firmware_ms = t_open - t_pre  # the first PRE line comes up to 10 ms after the command: +-10 ms

    sim = SimMagGripper()
    sim.pre_grasp()
    sim_ms = 0
    while sim.pot() < 950 and sim_ms < 3000:
        sim.step(0.001)
        sim_ms += 1
    assert sim_ms > 300, sim_ms  # a real stroke, not an instant
    assert abs(firmware_ms - sim_ms) <= 30, (firmware_ms, sim_ms)
