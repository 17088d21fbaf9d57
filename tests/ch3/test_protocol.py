"""The driver's line parser: known frames, malformed and out-of-range lines refused, fuzzed with hypothesis."""

import pytest
from hypothesis import given, settings, strategies as st

from softlab_plugins.grippers.mag_gripper import protocol as pr


def frame(body: str) -> bytes:
    return b"$" + body.encode() + b"*" + f"{pr.crc8(body.encode()):02X}".encode() + b"\n"


def test_crc8_check_value():
    assert pr.crc8(b"123456789") == 0xF4  # CRC-8/SMBUS's catalogue check value


def test_known_frames_parse():
    t = pr.parse_line(frame("T,50,PRE,960,960,12,1,0,50,4"))
    assert t == pr.Telemetry(50, "PRE", 960, 960, 12, True, 0, 50, 4)
    assert pr.parse_line(frame("T,9,GRASP,500,60,700,0,-1,0,4")).motor == -1
    assert pr.parse_line(frame("3,ACK,PING,MG1")) == pr.Ack(3, "PING", ("MG1",))
    assert pr.parse_line(frame("0,NAK,CK")) == pr.Nak(0, "CK")
    assert pr.parse_line(frame("5,NAK,SEQ,10")) == pr.Nak(5, "SEQ", 10)
    assert pr.parse_line(frame("E,307,DUTY,300")) == pr.Event(307, "DUTY", 300)


def test_encode_matches_the_firmware_grammar():
    assert pr.encode(7, "PRE", 300, 1) == frame("7,PRE,300,1")
    for bad in ((0, "PING"), (65536, "PING"), (1, "POS", -1), (1, "POS", 70000), (1, "POS", 1.5), (1, "MAG", True)):
        with pytest.raises(ValueError):
            pr.encode(*bad)


@pytest.mark.parametrize("body", [
    "T,50,PRE,nan,960,12,1,0,50,4",     # NaN is an input, not a value
    "T,50,PRE,inf,960,12,1,0,50,4",
    "T,50,PRE,1024,960,12,1,0,50,4",    # past the 10-bit ADC
    "T,50,PRE,960,960,12,2,0,50,4",     # magnet neither 0 nor 1
    "T,50,PRE,960,960,12,1,-2,50,4",    # motor -1..1
    "T,50,PRE,960,960,12,1,0,70000,4",  # heat past 16 bits
    "T,50,PRE,960,960,12,1,0,50,8",     # unknown flags
    "T,50,HOVER,960,960,12,1,0,50,4",   # unknown state
    "T,50,PRE,9_60,960,12,1,0,50,4",    # int() would take it
    "T,50,PRE, 960,960,12,1,0,50,4",
    "T,50,PRE,+960,960,12,1,0,50,4",
    "T,50,PRE,١٢,960,12,1,0,50,4",      # Arabic-Indic digits: int() would take them
    "T,50,PRE,960,960,12,1,0,50",       # a field short
    "T,-5,PRE,960,960,12,1,0,50,4",
    "E,5,MELT,1",
    "3,NAK,BECAUSE",
    "3,WHAT,PING",
    "3,ACK",
    "3,,ACK,PING",
])
def test_out_of_range_or_malformed_readings_refused(body):
    try:
        line = frame(body)
    except UnicodeEncodeError:
        line = b"$" + body.encode() + b"*00\n"
    with pytest.raises(pr.FrameError):
        pr.parse_line(line)


def test_checksum_mismatch_refused():
    good = frame("T,50,PRE,960,960,12,1,0,50,4")
    with pytest.raises(pr.FrameError, match="checksum"):
        pr.parse_line(good.replace(b"960,960", b"960,961"))


@pytest.mark.fuzz
@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=120))
def test_fuzz_arbitrary_bytes_never_crash(data):
    try:
        msg = pr.parse_line(data)
    except pr.FrameError:
        return
    assert isinstance(msg, (pr.Ack, pr.Nak, pr.Telemetry, pr.Event))


_field = st.one_of(st.integers(-5, 70000).map(str), st.sampled_from(["nan", "inf", "-inf", "1e3", "", " ", "PRE",
                                                                    "IDLE", "FAULT", "-1", "0x10", "1.5"]))


@pytest.mark.fuzz
@settings(max_examples=400, deadline=None)
@given(st.lists(_field, min_size=1, max_size=12), st.sampled_from(["T", "E", "1", "0"]))
def test_fuzz_checksummed_lines_in_range_or_refused(fields, head):
    """A line whose CRC holds is still refused unless every number is in range (CRC proves the link, not the device)."""
    try:
        msg = pr.parse_line(frame(",".join([head, *fields])))
    except pr.FrameError:
        return
    if isinstance(msg, pr.Telemetry):
        assert 0 <= msg.pos <= 1023 and 0 <= msg.fsr <= 1023 and 0 <= msg.target <= 1023
        assert msg.motor in (-1, 0, 1) and 0 <= msg.heat <= 65535 and 0 <= msg.flags <= 7
        assert msg.state in pr.STATES


def test_check_port_refuses_urls_and_paths():
    for ok in ("/dev/rfcomm0", "/dev/ttyUSB0", "/dev/pts/7", "COM3", "/dev/cu.RN42-1234-SPP"):
        assert pr.check_port(ok) == ok
    for bad in ("spy:///dev/ttyUSB0?file=/etc/x", "socket://10.0.0.1:7", "/dev/pts/../sda", "/etc/passwd", ""):
        with pytest.raises(ValueError):
            pr.check_port(bad)


def test_missing_toolchain_skips_outside_ci_and_fails_under_ci():
    from .toolchain import require_tools

    require_tools([], {"CI": "true"})  # all there: nothing happens
    with pytest.raises(pytest.skip.Exception, match="avr-gcc"):
        require_tools(["avr-gcc"], {})
    with pytest.raises(pytest.fail.Exception, match="under CI"):
        require_tools(["avr-gcc"], {"CI": "1"})
