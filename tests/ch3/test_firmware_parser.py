"""The firmware's own frame parser (devices/mag_gripper/firmware/link.c), built for the host and fuzzed through ctypes.

What the host encodes, the firmware's C parses to the same fields; random
bytes never make it accept a frame whose CRC fails, nor read or write past
the line (the line sits in a buffer with guard bytes that must stay intact).
"""

import ctypes

import pytest
from hypothesis import given, settings, strategies as st

from softlab_plugins.grippers.mag_gripper import protocol as pr

LINK_OK, LINK_ERR_FORMAT, LINK_ERR_CK, LINK_ERR_SEQ_FMT = range(4)


class Frame(ctypes.Structure):
    _fields_ = [("seq", ctypes.c_uint16), ("nfields", ctypes.c_uint8), ("field", ctypes.c_char_p * 6)]


@pytest.fixture(scope="module")
def link(firmware):
    lib = ctypes.CDLL(str(firmware[0].parent / "liblink_host.so"))
    lib.link_parse.argtypes = [ctypes.c_char_p, ctypes.POINTER(Frame)]
    lib.link_crc8.argtypes = [ctypes.c_char_p, ctypes.c_uint8]
    lib.link_crc8.restype = ctypes.c_uint8
    return lib


GUARD = b"\xa5" * 16


def parse(lib, line: bytes):
    """link_parse on ``line`` (NUL-terminated) inside a buffer with guard bytes; returns (status, seq, fields)."""
    buf = ctypes.create_string_buffer(GUARD + line + b"\x00" + GUARD)
    f = Frame()
    start = ctypes.cast(ctypes.byref(buf, len(GUARD)), ctypes.c_char_p)
    status = lib.link_parse(start, ctypes.byref(f))
    raw = buf.raw
    assert raw[:len(GUARD)] == GUARD and raw[len(GUARD) + len(line) + 1:][:len(GUARD)] == GUARD
    fields = [f.field[i] for i in range(f.nfields)] if status == LINK_OK else []
    return status, f.seq, fields


def test_c_crc_matches_python(link):
    for data in (b"123456789", b"1,PING", b"T,50,PRE,960,960,12,1,0,50,4"):
        assert link.link_crc8(data, len(data)) == pr.crc8(data)


_name = st.sampled_from(["PING", "HB", "STAT", "PRE", "GRASP", "REL", "IDLE", "POS", "MAG", "THR", "CFG", "DUTY"])


@pytest.mark.fuzz
@settings(max_examples=300, deadline=None)
@given(st.integers(1, 65535), _name, st.lists(st.one_of(st.integers(0, 65535), _name), max_size=4))
def test_what_the_host_encodes_the_firmware_parses(link, seq, cmd, args):
    try:
        line = pr.encode(seq, cmd, *args)
    except ValueError:
        return  # too long for a frame: the host never sends it
    status, got_seq, fields = parse(link, line.rstrip(b"\n"))
    assert status == LINK_OK
    assert got_seq == seq and fields == [cmd.encode(), *(str(a).encode() for a in args)]


@pytest.mark.fuzz
@settings(max_examples=500, deadline=None)
@given(st.binary(max_size=100))
def test_random_bytes_never_pass_a_bad_checksum(link, data):
    line = data.replace(b"\x00", b"").replace(b"\n", b"")
    status, _, _ = parse(link, line)
    if status == LINK_OK:
        body, ck = line[1:].rstrip(b"\r").rsplit(b"*", 1)
        assert pr.crc8(body) == int(ck, 16)


def test_a_flipped_byte_is_a_checksum_error(link):
    line = pr.encode(7, "PRE", 300, 1).rstrip(b"\n")
    assert parse(link, line)[0] == LINK_OK
    assert parse(link, line.replace(b"PRE", b"PRF"))[0] == LINK_ERR_CK
    assert parse(link, line.replace(b"300", b"030"))[0] == LINK_ERR_CK  # XOR would have missed this swap
    assert parse(link, b"$0,PING*" + f"{pr.crc8(b'0,PING'):02X}".encode())[0] == LINK_ERR_SEQ_FMT
    assert parse(link, b"$" + b"1," + b"A" * 70 + b"*00")[0] == LINK_ERR_FORMAT  # over 64 bytes
