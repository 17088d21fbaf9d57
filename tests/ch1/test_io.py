"""TRC and long-CSV readers: units to SI, gap filling, clear errors."""

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.methods.closure_signature.io import read_csv, read_motion, read_trc, write_trc

TRC = (
    "PathFileType\t4\t(X/Y/Z)\tsample.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
    "100.00\t100.00\t4\t2\tmm\t100.00\t1\t4\n"
    "Frame#\tTime\ttip\t\t\tpalm\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
    "\n"
    "1\t0.00\t100.0\t0.0\t0.0\t10.0\t20.0\t30.0\n"
    "2\t0.01\t\t\t\t10.0\t20.0\t30.0\n"
    "3\t0.02\t80.0\t0.0\t-20.0\t10.0\t20.0\t30.0\n"
    "4\t0.03\t70.0\t0.0\t-30.0\t10.0\t20.0\n"
)


def test_trc_reads_in_metres_and_fills_a_short_gap(tmp_path):
    p = tmp_path / "s.trc"
    p.write_text(TRC)
    with pytest.raises(SoftlabError, match=r"'palm' is missing at the end, frames 4-4"):
        read_trc(p)
    d = read_trc(p, points=["tip"])
    assert d.rate == 100.0 and d.names == ["tip"]
    assert np.allclose(d.positions[0, 0], [0.1, 0, 0])
    assert np.allclose(d.positions[1, 0], [0.09, 0, -0.01])  # linear between frames 1 and 3
    assert d.filled == {"tip": [(2, 2)]}


def test_trc_gap_longer_than_the_limit_names_marker_and_frames(tmp_path):
    names = ["a", "b", "c", "d"]
    pos = np.random.default_rng(1).normal(size=(20, 4, 3)) * 0.05
    pos[5:12, 2] = np.nan
    p = tmp_path / "g.trc"
    write_trc(p, names, pos)
    with pytest.raises(SoftlabError, match=r"'c' is missing for 7 frames \(6-12\)"):
        read_trc(p, max_gap=5)
    d = read_trc(p, max_gap=7)
    assert np.isfinite(d.positions).all()


def test_trc_roundtrip_in_cm(tmp_path):
    pos = np.random.default_rng(2).normal(size=(5, 3, 3))
    p = tmp_path / "c.trc"
    write_trc(p, ["x", "y", "z"], pos, units="cm")
    assert np.allclose(read_motion(p).positions, pos, atol=1e-6)


def test_long_csv_units_and_missing_rows(tmp_path):
    p = tmp_path / "m.csv"
    rows = ["Frame,Marker,X,Y,Z"]
    for f in range(1, 6):
        for name, base in (("a", 0.0), ("b", 10.0)):
            if name == "b" and f == 3:
                continue  # a missing row is a gap
            rows.append(f"{f},{name},{base + f},{2 * f},{0}")
    p.write_text("\n".join(rows) + "\n")
    d = read_csv(p, units="cm")
    assert d.names == ["a", "b"]
    assert np.allclose(d.positions[2, 1], [0.13, 0.06, 0])
    assert d.filled == {"b": [(3, 3)]}


def test_wrong_formats_are_clear_errors(tmp_path):
    p = tmp_path / "x.trc"
    p.write_text("hello\n")
    with pytest.raises(SoftlabError, match="not a TRC file") as e:
        read_motion(p)
    assert e.value.where.line == 1
    q = tmp_path / "y.csv"
    q.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(SoftlabError, match="lacks column"):
        read_motion(q)
    r = tmp_path / "z.trc"
    r.write_text(TRC.replace("\tmm\t", "\tinch\t"))
    with pytest.raises(SoftlabError, match="unknown length unit"):
        read_motion(r)
    with pytest.raises(SoftlabError, match="did you mean 'tip'"):
        read_motion(tmp_path / "s.trc" if False else _write(tmp_path, TRC), points=["tipp"])


def _write(tmp_path, text):
    p = tmp_path / "w.trc"
    p.write_text(text)
    return p
