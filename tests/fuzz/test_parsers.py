"""Property-based fuzzing of the parsers that meet outside bytes: TRC and long CSV, qbAPI serial frames, rig YAML.

Whatever the bytes, a parser either returns finite data or raises the
project's own error with the file named; never another exception, never a
hang, and its buffers stay bounded. The default run keeps these short;
``pytest -m fuzz --hypothesis-profile=fuzz`` runs them long.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from softlab.errors import ProtocolError, SoftlabError

pytestmark = pytest.mark.fuzz
SHORT = settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**40, 10**40).map(str),
    st.sampled_from(["", "nan", "NA", "-", "inf", "-inf", "1e999", "-1e400", "0x10", "1_0", " 3 ", "1.5.2", "١٢"]),
    st.text(max_size=6),
)


def _check_marker_data(data):
    assert np.isfinite(data.positions).all()
    assert data.positions.ndim == 3 and data.positions.shape[2] == 3
    assert len(data.names) == data.positions.shape[1]


def _read(fn, path):
    try:
        data = fn(path)
    except SoftlabError as exc:
        assert exc.where.file == str(path)
        return None
    _check_marker_data(data)
    return data


@st.composite
def trc_text(draw):
    n = draw(st.integers(0, 3))
    names = [draw(st.sampled_from(["M1", "M2", "thumb", ""])) for _ in range(n)]
    header = "\t".join(draw(NUMBERS) if draw(st.booleans()) else v for v in ["100", "100", "5", str(n), "mm"])
    if draw(st.booleans()):
        header = "\t".join(["100", "100", "5", str(n), draw(st.sampled_from(["mm", "m", "cm", "in", ""]))])
    lines = ["PathFileType\t4\t(X/Y/Z)\tf.trc",
             "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits", header,
             "Frame#\tTime\t" + "\t\t\t".join(names), "\t\t" + "\t".join("X1 Y1 Z1".split() * n)]
    rows = draw(st.integers(0, 6))
    for i in range(rows):
        cells = [str(i + 1) if draw(st.integers(0, 5)) else draw(NUMBERS), f"{i / 100:.2f}"]
        cells += [f"{draw(st.floats(-1e3, 1e3)):.3f}" if draw(st.integers(0, 4)) else draw(NUMBERS)
                  for _ in range(3 * n + draw(st.integers(-1, 1)))]
        lines.append("\t".join(cells))
    return "\n".join(lines) + "\n"


@SHORT
@given(trc_text())
def test_trc_reader_on_damaged_files(tmp_path, text):
    from softlab_plugins.methods.closure_signature.io import read_trc

    p = tmp_path / "f.trc"
    p.write_text(text, encoding="utf-8")
    _read(read_trc, p)


@SHORT
@given(st.binary(max_size=300))
def test_trc_and_csv_readers_on_random_bytes(tmp_path, raw):
    from softlab_plugins.methods.closure_signature.io import read_csv, read_motion, read_trc

    for fn, name in ((read_trc, "r.trc"), (read_csv, "r.csv"), (read_motion, "r.dat")):
        p = tmp_path / name
        p.write_bytes(b"PathFileType\t4\n" + raw if fn is read_trc and raw[:1] == b"P" else raw)
        _read(fn, p)


@st.composite
def csv_text(draw):
    head = draw(st.permutations(["frame", "point", "x", "y", "z"] + (["t"] if draw(st.booleans()) else [])))
    lines = [",".join(head)]
    for _ in range(draw(st.integers(0, 8))):
        row = {"frame": str(draw(st.integers(0, 4))) if draw(st.integers(0, 5)) else draw(NUMBERS),
               "point": draw(st.sampled_from(["a", "b", "c", ""])),
               "t": draw(NUMBERS)}
        for c in "xyz":
            row[c] = f"{draw(st.floats(-5, 5)):.4f}" if draw(st.integers(0, 4)) else draw(NUMBERS)
        lines.append(",".join(row[h].replace(",", ";").replace("\n", " ") for h in head))
    return "\n".join(lines) + "\n"


@SHORT
@given(csv_text())
def test_csv_reader_on_damaged_files(tmp_path, text):
    from softlab_plugins.methods.closure_signature.io import read_csv

    p = tmp_path / "f.csv"
    p.write_text(text, encoding="utf-8")
    _read(read_csv, p)


@pytest.mark.parametrize("value", ["inf", "1e999", "-inf"])
def test_an_infinite_coordinate_is_an_error_not_a_gap(tmp_path, value):
    """A gap (empty, nan) is interpolated; an infinite number is a damaged file and is refused."""
    from softlab_plugins.methods.closure_signature.io import read_csv

    rows = [f"{f},a,{x},0,0" for f, x in enumerate([0.0, 0.1, value, 0.3, 0.4])]
    p = tmp_path / "f.csv"
    p.write_text("frame,point,x,y,z\n" + "\n".join(rows) + "\n")
    with pytest.raises(SoftlabError, match="finite") as exc:
        read_csv(p)
    assert exc.value.where.line == 4


@pytest.mark.parametrize("rate", ["nan", "inf", "0", "-100"])
def test_a_trc_data_rate_must_be_positive_and_finite(tmp_path, rate):
    from softlab_plugins.methods.closure_signature.io import read_trc

    text = ("PathFileType\t4\t(X/Y/Z)\tf.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
            f"{rate}\t100\t2\t1\tmm\nFrame#\tTime\tM1\n\t\tX1\tY1\tZ1\n1\t0\t1\t2\t3\n2\t0.01\t1\t2\t3\n")
    p = tmp_path / "f.trc"
    p.write_text(text)
    with pytest.raises(SoftlabError) as exc:
        read_trc(p)
    assert exc.value.where.line == 3


def test_a_frame_number_beyond_any_recording_is_an_error(tmp_path):
    from softlab_plugins.methods.closure_signature.io import read_csv

    p = tmp_path / "f.csv"
    p.write_text("frame,point,x,y,z\n0,a,0,0,0\n1e300,a,0,0,0\n")
    with pytest.raises(SoftlabError, match="frame number"):
        read_csv(p)


@SHORT
@given(st.lists(st.binary(max_size=64), max_size=30))
def test_qbapi_frame_parser_never_raises_and_keeps_its_buffer_bounded(chunks):
    from softlab_plugins.hands.pisa_iit_softhand.qbapi import FrameParser, lrc

    parser = FrameParser()
    for chunk in chunks:
        for dev, payload in parser.feed(chunk):
            assert 0 <= dev <= 255 and isinstance(payload, bytes)
        # at most one incomplete frame is held: header (4) + the longest payload (255)
        assert len(parser.buf) <= 4 + 255
    assert parser.bad >= 0
    assert lrc(b"") == 0 or isinstance(lrc(b""), int)


@SHORT
@given(st.lists(st.tuples(st.integers(0, 255), st.binary(min_size=1, max_size=40)), max_size=6),
       st.binary(max_size=30), st.integers(1, 7))
def test_qbapi_valid_frames_survive_garbage_and_any_chunking(frames, garbage, step):
    from softlab_plugins.hands.pisa_iit_softhand.qbapi import FrameParser, frame

    stream = garbage.replace(b":", b"") + b"".join(frame(d, p) for d, p in frames)
    parser = FrameParser()
    got = []
    for i in range(0, len(stream), step):
        got += parser.feed(stream[i:i + step])
    assert got == [(d, p) for d, p in frames]


RIG_KEYS = ["format", "name", "backend", "devices", "arm", "ft", "plugin", "options", "limits", "sim", "real",
            "max_force", "workspace_min", "workspace_max", "host", "port", "rate_hz", "<<"]
rig_docs = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20), st.floats(allow_nan=True),
              st.sampled_from(["velocity_arm", "ati_netft", "sim", "real", "*a", "&a x", ".nan", ".inf"]),
              st.text(max_size=8)),
    lambda ch: st.one_of(st.lists(ch, max_size=4), st.dictionaries(st.sampled_from(RIG_KEYS), ch, max_size=5)),
    max_leaves=30,
)


@SHORT
@given(rig_docs)
def test_rig_files_give_located_problems_or_a_rig(tmp_path, doc):
    import yaml

    from softlab.protocol.loader import load_rig

    p = tmp_path / "r.yaml"
    try:
        p.write_text(yaml.safe_dump(doc), encoding="utf-8")
    except (ValueError, yaml.YAMLError):
        return
    try:
        rig, _ = load_rig(p)
    except ProtocolError as exc:
        assert exc.problems and all(pr.where.file == str(p) or pr.where.file is None for pr in exc.problems)
        return
    for spec in rig.devices.values():
        if spec.limits is not None:
            for f in ("max_force", "max_linear_velocity"):
                v = getattr(spec.limits, f)
                assert v is None or math.isfinite(v)


def _netft_receiver():
    """A NetFTReal's datagram handling without its socket and thread (the parser under test)."""
    import threading

    from softlab_plugins.sensors.netft import NetFTReal, NetFTRealOptions

    ft = object.__new__(NetFTReal)
    ft.o = NetFTRealOptions(contact_offset=0.02)
    ft.scale = np.array([1e-6] * 3 + [1e-6] * 3)
    ft._lock, ft._seq, ft._latest, ft._stamp, ft._t0 = threading.Lock(), None, None, 0.0, 0.0
    ft.lost = ft.received = ft.short = ft.status = 0
    return ft


@SHORT
@given(st.lists(st.binary(max_size=80), max_size=40))
def test_netft_datagrams_of_any_shape_give_finite_readings_or_are_ignored(datagrams):
    ft = _netft_receiver()
    for d in datagrams:
        took = ft.on_datagram(d)
        assert took in (True, False)
        if took:
            assert ft._latest.shape == (6,) and np.isfinite(ft._latest).all()
    assert ft.received + ft.short <= len(datagrams)


@SHORT
@given(st.lists(st.integers(0, 2**32 - 1), min_size=1, max_size=30))
def test_netft_keeps_the_newest_record_whatever_the_arrival_order(seqs):
    import struct

    from softlab_plugins.sensors.netft import seq_diff

    ft = _netft_receiver()
    newest = None
    for s in seqs:
        # record = rdt_sequence, ft_sequence, status, Fx..Tz (big-endian, ATI's RDT record), Fx carries s's low bits
        ft.on_datagram(struct.pack("!3I6i", s, 0, 0, s % 1000, 0, 0, 0, 0, 0))
        if newest is None or seq_diff(s, newest) > 0:
            newest = s
    assert ft._seq == newest


json_docs = st.recursive(
    st.one_of(st.none(), st.booleans(), st.floats(allow_nan=False), st.integers(-10**30, 10**30), st.text(max_size=8)),
    lambda ch: st.one_of(st.lists(ch, max_size=4), st.dictionaries(
        st.sampled_from(["op", "topic", "msg", "pose", "position", "orientation", "x", "y", "z", "w", "header"]),
        ch, max_size=5)),
    max_leaves=25,
)


@SHORT
@given(st.one_of(json_docs.map(lambda d: __import__("json").dumps(d)), st.text(max_size=60), st.binary(max_size=20),
                 st.just("[" * 5000 + "]" * 5000)))
def test_rosbridge_messages_of_any_shape_never_kill_the_link_or_the_pose(raw):
    import logging
    import threading

    from softlab_plugins.arms.velocity_arm import RosbridgeArmOptions, RosbridgeVelocityArm

    arm = object.__new__(RosbridgeVelocityArm)
    arm.o = RosbridgeArmOptions(pose_topic="/pose")
    arm._lock, arm._pose, arm._pose_stamp = threading.Lock(), None, 0.0
    arm.received = arm.malformed = arm._malformed_run = 0
    arm.last_malformed, arm.error = "", None
    logging.getLogger("softlab_plugins.arms.velocity_arm").disabled = True
    try:
        arm.on_message(raw)
    finally:
        logging.getLogger("softlab_plugins.arms.velocity_arm").disabled = False
    if arm._pose is not None:
        assert arm._pose.shape == (4, 4) and np.isfinite(arm._pose).all()
