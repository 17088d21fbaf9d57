"""`softlab cs plan-grasp`: a planned, aligned grasp from a depth file, its overlay plot, and bad files
refused with the file's name (error line, exit 2, no traceback)."""

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cli_run import cli
from softlab_plugins.grasp_planning.synthetic import camera, render

BOX = [{"kind": "box", "size": (0.2, 0.1, 0.04), "centre": (0.02, -0.01), "yaw": 0.5}]


@pytest.fixture()
def box_npy(tmp_path):
    K, pose = camera()
    p = tmp_path / "box.npy"
    np.save(p, render(K, pose, BOX))
    return p


def test_json_grasp_and_wrist_pose(capsys, box_npy):
    code, out, err = cli(capsys, "cs", "plan-grasp", box_npy, "--hand", "rbo_hand2", "--json", "--seed", "3")
    assert code == 0, err
    r = json.loads(out)
    g = r["grasp"]
    yaw = 0.5
    short = np.array([-math.sin(yaw), math.cos(yaw)])
    assert abs(abs(np.dot(g["axis"][:2], short)) - 1) < 1 - math.cos(math.radians(10))
    assert abs(r["hand"]["actual_width"] - 0.1) < 0.008
    assert r["hand"]["closure"] in ("heavy_wrap", "lateral_pinch") and r["hand"]["alignment"]["method"] == "cs"
    q = np.asarray(r["hand"]["wrist_quat_wxyz"])
    assert abs(np.linalg.norm(q) - 1) < 1e-9 and len(r["hand"]["wrist_pos"]) == 3


def test_text_report_s_alignment_and_plot(capsys, box_npy, tmp_path):
    png = tmp_path / "plan.png"
    code, out, err = cli(capsys, "cs", "plan-grasp", box_npy, "--hand", "pisa_iit_softhand", "--side", "left",
                         "--alignment", "s", "--plot", png)
    assert code == 0, err
    assert "S-alignment" in out and "actual width" in out and str(png) in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_intrinsics_file_with_a_camera_pose(capsys, box_npy, tmp_path):
    K, pose = camera()
    f = tmp_path / "cam.json"
    f.write_text(json.dumps({"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy, "camera_pose": pose.tolist()}))
    code, out, err = cli(capsys, "cs", "plan-grasp", box_npy, "--hand", "rbo_hand2", "--intrinsics", f, "--json")
    assert code == 0, err
    assert json.loads(out)["camera_pose"] == pose.tolist()


def test_an_empty_image_is_no_grasp_exit_1(capsys, tmp_path):
    p = tmp_path / "empty.npy"
    np.save(p, np.zeros((120, 160), np.float32))
    code, out, err = cli(capsys, "cs", "plan-grasp", p, "--hand", "rbo_hand2")
    assert code == 1 and "no grasp: the depth image has no returns" in out


def _bad_files(tmp_path):
    ok = render(*camera(), BOX)
    cases = {}
    p = tmp_path / "text.npy"
    p.write_text("not an array\n")
    cases["text"] = (p, "not a .npy array file (no NumPy header)")
    p = tmp_path / "nan.npy"
    d = ok.copy()
    d[10, 10] = np.nan
    np.save(p, d)
    cases["nan"] = (p, "NaN or infinite")
    p = tmp_path / "cube.npy"
    np.save(p, np.stack([ok, ok]))
    cases["ndim"] = (p, "expected a 2-D array")
    p = tmp_path / "mm.npy"
    np.save(p, ok * 1000)
    cases["mm"] = (p, "expected metres")
    p = tmp_path / "obj.npy"
    np.save(p, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    cases["pickle"] = (p, "expected numbers, the header says dtype object")
    p = tmp_path / "two.npz"
    np.savez(p, a=ok)
    cases["npz"] = (p, "an .npz archive")
    cases["missing"] = (tmp_path / "absent.npy", "no such depth file")
    return cases


@pytest.mark.parametrize("case", ["text", "nan", "ndim", "mm", "pickle", "npz", "missing"])
def test_bad_depth_files_are_one_error_line_naming_the_file(capsys, tmp_path, case):
    path, what = _bad_files(tmp_path)[case]
    code, out, err = cli(capsys, "cs", "plan-grasp", path, "--hand", "rbo_hand2")
    assert code == 2
    assert err.startswith("error: ") and str(path) in err and what in err, err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("content, what", [
    ('{"fx": 145, "fy": 145, "cx": 79.5}', "(cy)"),
    ('{"fx": NaN, "fy": 145, "cx": 79.5, "cy": 59.5}', "(fx)"),
    ('{"fx": 145, "fy": 145, "cx": 79.5, "cy": 59.5, "width": 320}', "(width)"),
    ('{"fx": 145, "fy": 145, "cx": 79.5, "cy": 59.5, "camera_pose": [[1, 0], [0, 1]]}', "(camera_pose)"),
    ('{"fx": 145, "fy": 145, "cx": 79.5, "cy": 59.5, "skew": 0}', "unknown key 'skew'"),
    ('{"fx": 145,\n "fy": }', ":2"),
    ('{"fx": 1' + '0' * 400 + ', "fy": 145, "cx": 79.5, "cy": 59.5}', "(fx)"),
    ('[' * 100000, "not JSON"),
    ('{"fx": 145, "fy": 145, "cx": 79.5, "cy": 59.5, "camera_pose": [[1e999, 0, 0, 0]]}', "(camera_pose)"),
])
def test_bad_intrinsics_files_name_the_file_and_key(capsys, box_npy, tmp_path, content, what):
    f = tmp_path / "cam.json"
    f.write_text(content)
    code, out, err = cli(capsys, "cs", "plan-grasp", box_npy, "--hand", "rbo_hand2", "--intrinsics", f)
    assert code == 2 and err.startswith(f"error: {f}") and what in err, err


@pytest.mark.parametrize("args, what", [
    (["--camera-height", "nan"], "--camera-height"), (["--fovy", "0"], "--fovy"), (["--width", "1e9"], "--width"),
    (["--alignment", "x"], "--alignment"), (["--closure", "fist"], "no closure 'fist'"),
    (["--gqcnn", "absent.pt"], "no such GQ-CNN weights file"),
])
def test_bad_options_are_refused(capsys, box_npy, args, what):
    code, out, err = cli(capsys, "cs", "plan-grasp", box_npy, "--hand", "rbo_hand2", *args)
    assert code == 2 and what in err, err


def _good_npy() -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, np.full((6, 8), 0.6, np.float32))
    return buf.getvalue()


GOOD = _good_npy()


@pytest.mark.fuzz
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(st.tuples(st.integers(0, len(GOOD) - 1), st.integers(0, 255)), min_size=1, max_size=6),
       cut=st.one_of(st.none(), st.integers(0, len(GOOD))))
def test_damaged_npy_files_are_a_softlab_error_or_a_checked_image(tmp_path, edits, cut):
    """Whatever the bytes (a damaged header, a header that claims any shape, a short body), the depth reader
    returns a finite, non-negative 2-D image or refuses the file by name; never another exception."""
    from softlab.errors import SoftlabError
    from softlab_plugins.grasp_planning.command import load_depth

    b = bytearray(GOOD)
    for i, x in edits:
        b[i] = x
    p = tmp_path / "fuzz.npy"
    p.write_bytes(bytes(b[:cut]) if cut is not None else bytes(b))
    try:
        d = load_depth(p)
    except SoftlabError as exc:
        assert str(p) in str(exc)
        return
    assert d.ndim == 2 and np.all(np.isfinite(d)) and np.all(d >= 0)


def test_a_header_that_claims_a_huge_image_is_refused_before_reading(tmp_path):
    """10^10 pixels claimed by a 300-byte file: refused from the header, nothing allocated."""
    from softlab.errors import SoftlabError
    from softlab_plugins.grasp_planning.command import load_depth

    header = b"{'descr': '<f4', 'fortran_order': False, 'shape': (100000, 100000), }"
    header += b" " * (117 - len(header)) + b"\n"
    p = tmp_path / "huge.npy"
    p.write_bytes(b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header + GOOD[128:])
    with pytest.raises(SoftlabError, match=r"header says shape \(100000, 100000\)"):
        load_depth(p)
