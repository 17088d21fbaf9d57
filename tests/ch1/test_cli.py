"""`softlab cs ...` through softlab.cli.app.main: results, and bad input as exit 2 without a traceback."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from softlab.cli.app import main
from softlab_plugins.methods.closure_signature.io import write_trc
from softlab_plugins.methods.closure_signature.model import line_angle


def run(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return exc.value.code, out.out, out.err


def affine_motion(n_points=7, n_frames=40, seed=3):
    """A known affine closure (its CS is Q[:, 0]); the same points for the same seed, in any test order."""
    r_in = np.random.default_rng(seed).normal(scale=0.04, size=(n_points, 3)) + [0.1, 0, 0]
    Q = Rotation.from_rotvec([0.2, -0.3, 0.4]).as_matrix()
    U = Q @ np.diag([0.5, 0.9, 1.0]) @ Q.T
    s = np.linspace(0, 1, n_frames)[:, None, None]
    return (1 - s) * r_in + s * (r_in @ U.T), Q[:, 0]


def test_compute_json_gives_back_the_known_cs(tmp_path, capsys):
    traj, v = affine_motion()
    p = tmp_path / "m.trc"
    write_trc(p, [f"p{i}" for i in range(7)], traj)
    code, out, _ = run(["cs", "compute", str(p), "--json", "--plot", str(tmp_path / "cs.png")], capsys)
    assert code == 0
    d = json.loads(out)
    assert line_angle(d["v_cs"], v) < 1e-4
    assert d["length_unit"] == "mm" and not d["planar"] and d["frames"] == [1, 40]
    assert np.allclose(d["o_h"], traj.reshape(-1, 3).mean(axis=0) * 1000, atol=1e-3)
    assert (tmp_path / "cs.png").stat().st_size > 1000


def test_points_and_frames_select_the_sub_motion(tmp_path, capsys):
    traj, _ = affine_motion()
    p = tmp_path / "m.trc"
    write_trc(p, [f"p{i}" for i in range(7)], traj)
    code, out, _ = run(["cs", "compute", str(p), "--points", "p0,p1,p2,p3,p4", "--frames", "11:30", "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and d["points"] == ["p0", "p1", "p2", "p3", "p4"] and d["frames"] == [11, 30]


def test_three_points_and_coplanar_points_fall_back_to_planar(tmp_path, capsys):
    traj, _ = affine_motion(3)
    p = tmp_path / "three.trc"
    write_trc(p, ["a", "b", "c"], traj)
    code, out, _ = run(["cs", "compute", str(p)], capsys)
    assert code == 0 and "planar transform (6 unknowns)" in out
    flat = affine_motion(6)[0]
    flat[..., 2] = 0.01
    q = tmp_path / "flat.trc"
    write_trc(q, list("abcdef"), flat)
    code, out, _ = run(["cs", "compute", str(q), "--json"], capsys)
    assert code == 0 and json.loads(out)["planar"]


def test_nan_frames_beyond_the_gap_limit_exit_2(tmp_path, capsys):
    traj, _ = affine_motion()
    traj[10:25, 3] = np.nan
    p = tmp_path / "gap.trc"
    write_trc(p, [f"p{i}" for i in range(7)], traj)
    code, _, err = run(["cs", "compute", str(p)], capsys)
    assert code == 2 and "'p3' is missing for 15 frames (11-25)" in err
    code, _, _ = run(["cs", "compute", str(p), "--max-gap", "15"], capsys)
    assert code == 0


def test_trc_with_a_missing_marker_exits_2_naming_it(tmp_path, capsys):
    traj, _ = affine_motion()
    traj[:, 6] = np.nan
    p = tmp_path / "missing.trc"
    write_trc(p, [f"p{i}" for i in range(7)], traj)
    code, _, err = run(["cs", "compute", str(p)], capsys)
    assert code == 2 and "marker 'p6' has no samples" in err
    code, _, _ = run(["cs", "compute", str(p), "--points", "p0,p1,p2,p3,p4,p5"], capsys)
    assert code == 0


@pytest.mark.parametrize("text,message", [
    ("just words\n", "not a TRC file"),
    ("frame,point,x\n1,a,2\n", "lacks column"),
])
def test_wrong_format_exits_2(tmp_path, capsys, text, message):
    p = tmp_path / ("bad.trc" if "TRC" in message else "bad.csv")
    p.write_text(text)
    code, _, err = run(["cs", "compute", str(p)], capsys)
    assert code == 2 and message in err


def test_bad_frames_option_and_unknown_hand_exit_2(tmp_path, capsys):
    traj, _ = affine_motion()
    p = tmp_path / "m.trc"
    write_trc(p, [f"p{i}" for i in range(7)], traj)
    assert run(["cs", "compute", str(p), "--frames", "5-9"], capsys)[0] == 2
    assert run(["cs", "compute", str(p), "--frames", "30:10"], capsys)[0] == 2
    code, _, err = run(["cs", "simulate", "--hand", "rbo_hand", "--closure", "heavy_wrap"], capsys)
    assert code == 2 and "did you mean 'rbo_hand2'" in err


def test_simulate_json_reports_the_thesis_comparison(capsys):
    code, out, _ = run(["cs", "simulate", "--hand", "pisa_iit_softhand", "--closure", "precision", "--side", "left", "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and d["settled"] and d["cs"]["n_points"] == 4
    assert 0 <= d["thesis_comparison"]["angle_deg"] <= 90


def test_select_by_object(capsys):
    code, out, _ = run(["cs", "select", "--hand", "rbo_hand2", "--object", "small_cube", "--rule", "thesis"], capsys)
    assert code == 0 and "lateral_pinch" in out.splitlines()[-1]


def test_subprocess_bad_file_exits_2_without_traceback(tmp_path):
    p = tmp_path / "x.trc"
    p.write_text("garbage\n")
    exe = Path(sys.executable).with_name("softlab")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "softlab"]
    r = subprocess.run(cmd + ["cs", "compute", str(p)], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert r.returncode == 2
    assert "not a TRC file" in r.stderr and "Traceback" not in r.stderr


def test_align_prints_both_alignments_and_honours_no_tilt(capsys):
    argv = ["cs", "align", "--hand", "rbo_hand2", "--closure", "heavy_wrap", "--grasp", "500,0,40", "--angle", "30", "--json"]
    code, out, _ = run(argv, capsys)
    d = json.loads(out)
    assert code == 0 and d["s_alignment"]["theta_deg"] == pytest.approx(30.0)
    R = np.array(d["cs_alignment"]["T"])[:3, :3]
    v_nn = [np.cos(np.radians(30)), np.sin(np.radians(30)), 0]
    assert line_angle(R @ np.array(d["v_cs"]), v_nn) < 1e-6
    code, out, _ = run(argv + ["--no-tilt"], capsys)
    assert json.loads(out)["cs_alignment"]["alpha_dropped"]
    assert run(argv[:6] + ["--grasp", "5,0", "--angle", "0"], capsys)[0] == 2


def test_simulate_start_tracks_the_whole_precision_closure(capsys):
    code, out, _ = run(["cs", "simulate", "--hand", "pisa_iit_softhand", "--closure", "precision", "--start", "0", "--json"], capsys)
    assert code == 0 and json.loads(out)["cs"]["n_points"] == 4
    assert run(["cs", "simulate", "--hand", "pisa_iit_softhand", "--closure", "precision", "--start", "1.0"], capsys)[0] == 2


def test_cli_and_plugin_modules_import_no_heavy_library():
    """`softlab --help` and the registries must stay fast: no numpy/scipy/mujoco/matplotlib at import."""
    code = ("import sys, softlab_plugins.methods.closure_signature.cli, softlab_plugins.methods.closure_signature.plugin, "
            "softlab_plugins.hands.pisa_iit_softhand.device, softlab_plugins.hands.rbo_hand2.device; "
            "print(','.join(m for m in ('numpy', 'scipy', 'mujoco', 'matplotlib', 'torch', 'pandas') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "", r.stdout + r.stderr


def test_compute_on_a_simulated_closure_saved_as_trc_gives_the_simulated_cs(tmp_path, capsys):
    """Round trip: simulate --save-trc, then compute on the file (mm, 5 decimals) — same CS."""
    trc = tmp_path / "pinch.trc"
    code, out, _ = run(["cs", "simulate", "--hand", "rbo_hand2", "--closure", "lateral_pinch", "--json",
                        "--save-trc", str(trc)], capsys)
    sim = json.loads(out)["cs"]
    code, out, _ = run(["cs", "compute", str(trc), "--json"], capsys)
    got = json.loads(out)
    assert code == 0 and got["points"] == sim["points"]
    assert np.degrees(line_angle(got["v_cs"], sim["v_cs"])) < 0.01
    assert np.allclose(got["o_h"], sim["o_h"], atol=1e-3)
