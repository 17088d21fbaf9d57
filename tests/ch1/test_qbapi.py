"""qbAPI frames and the SoftHand's real backend against a firmware emulator on loopback."""

import pytest

from softlab.errors import DeviceFault
from softlab_plugins.hands.pisa_iit_softhand import qbapi
from softlab_plugins.hands.pisa_iit_softhand.device import PisaIitSoftHand, QbSoftHand


def test_set_closure_9500_frame_bytes():
    """facts.md (qbAPI): set closure 9500 for id 1 = 3a 3a 01 06 82 25 1c 00 00 bb."""
    assert qbapi.set_inputs(1, 9500, 0) == bytes.fromhex("3a3a010682251c0000bb")


def test_activate_and_measurement_frames():
    """ACTIVATE 128 with [128, 3] on; GET_MEASUREMENTS 132; len = payload + 1, lrc = XOR of payload."""
    assert qbapi.activate(1, True) == bytes([0x3A, 0x3A, 1, 3, 128, 3, 128 ^ 3])
    assert qbapi.get_measurements(2) == bytes([0x3A, 0x3A, 2, 2, 132, 132])


def test_parser_resynchronises_after_garbage_and_bad_lrc():
    p = qbapi.FrameParser()
    good = qbapi.measurements_reply(1, (100, -5, 7))
    bad = bytearray(good)
    bad[-1] ^= 0xFF
    frames = p.feed(b"\x00\x3a" + bytes(bad) + good[:5])
    assert frames == [] and p.bad == 1
    frames = p.feed(good[5:])
    assert frames == [(1, good[4:-1])]


@pytest.fixture
def emulator():
    emu = qbapi.SoftHandEmulator(device_id=1)
    yield emu
    emu.close()


def test_real_backend_closes_and_reads_back_through_the_emulator(emulator):
    opts = PisaIitSoftHand.Options(port=emulator.url, timeout=0.5, allow_emulator=True)
    hand = PisaIitSoftHand.build(opts, "real", None, "hand")
    try:
        hand.set_closure(0.5)
        assert hand.closure() == pytest.approx(9500 / 19000)
        assert emulator.active and emulator.reference == 9500
        assert bytes.fromhex("3a3a010682251c0000bb") in emulator.log
        hand.safe_state()
        hand.closure()  # a round trip orders the emulator's log after the safe-state frame
        assert not emulator.active and qbapi.activate(1, False) in emulator.log
    finally:
        hand.close()


def test_a_mute_device_is_a_device_fault_and_safe_state_never_raises(emulator):
    hand = QbSoftHand(emulator.url, timeout=0.05, allow_emulator=True)
    emulator.mute = True
    with pytest.raises(DeviceFault, match="did not answer"):
        hand.closure()
    hand.close()
    hand.safe_state()  # port closed: still no exception


def test_out_of_range_closure_is_refused(emulator):
    hand = QbSoftHand(emulator.url, timeout=0.5, allow_emulator=True)
    with pytest.raises(ValueError):
        hand.set_closure(1.5)
    hand.close()


def test_unreachable_port_is_a_device_fault():
    with pytest.raises(DeviceFault, match="cannot open"):
        QbSoftHand("socket://127.0.0.1:1", timeout=0.05, allow_emulator=True)
