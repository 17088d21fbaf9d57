"""`softlab hand …`: outputs, the figure, and bad input → a message and exit 2."""

import json
import subprocess
import sys

import pytest

from softlab.cli.app import main


def run(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def test_freefinger_json_golden(capsys):
    """--q for FreeFinger takes the index's four angles (rad); semi-axes from facts' golden σ (m/s per rad/s)."""
    code, out, _ = run(["hand", "manipulability", "--posture", "freefinger", "--q", "0.1,0.5,0.5,0.5", "--json"], capsys)
    assert code == 0
    rep = json.loads(out)
    assert rep["ellipsoid"]["semi_axes"] == pytest.approx([0.0881892, 0.0497407, 0.0139388], abs=5e-7)
    assert set(rep) >= {"section", "projection", "writing_plane"}


def test_fingerpen_text_and_plot(capsys, tmp_path):
    png = tmp_path / "fig53.png"
    code, out, _ = run(["hand", "manipulability", "--posture", "fingerpen", "--plot", str(png)], capsys)
    assert code == 0
    assert "section" in out and "projection" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["hand", "manipulability", "--posture", "freefinger", "--q", "0.1,0.5"], "4 joint angles"),
        (["hand", "manipulability", "--posture", "freefinger", "--q", "a,b,c,d"], "must be numbers"),
        (["hand", "manipulability", "--posture", "pen"], "pen"),
        (["hand", "manipulability", "--scale", "9"], "scale"),
        (["hand", "manipulability", "--posture", "freefinger", "--plot", "/nonexistent-dir/x.png"], "does not exist"),
        (["hand", "sensitivity", "--n", "0"], "--n"),
        (["hand", "manipulability", "--model", "twist", "--char-length-mm", "nan"], "--char-length-mm"),
        (["hand", "manipulability", "--model", "twist", "--char-length-mm", "0"], "--char-length-mm"),
        (["hand", "manipulability", "--char-length-mm", "15"], "twist"),
    ],
)
def test_bad_input_exits_2_without_traceback(capsys, argv, needle):
    code, out, err = run(argv, capsys)
    assert code == 2
    assert needle in err
    assert "Traceback" not in err + out


def test_twist_model_reports_its_characteristic_length(capsys):
    """--char-length-mm (mm on the flag) reaches the model as metres and is echoed in the report."""
    code, out, _ = run(["hand", "manipulability", "--model", "twist", "--json"], capsys)
    assert code == 0
    default = json.loads(out)
    assert default["characteristic_length_m"] == pytest.approx(0.015)
    code, out, _ = run(["hand", "manipulability", "--model", "twist", "--char-length-mm", "100", "--json"], capsys)
    rep = json.loads(out)
    assert rep["characteristic_length_m"] == pytest.approx(0.1)
    assert rep["ellipsoid"]["semi_axes"] != pytest.approx(default["ellipsoid"]["semi_axes"], rel=1e-3)


def test_posture_and_sensitivity(capsys):
    code, out, _ = run(["hand", "posture", "--json"], capsys)
    assert code == 0
    assert json.loads(out)["success"] is True
    code, out, _ = run(["hand", "sensitivity", "--n", "500", "--json"], capsys)
    assert code == 0
    rep = json.loads(out)
    assert rep["n"] == 500 and rep["section_major_m_per_s"]["mean"] > rep["section_minor_m_per_s"]["mean"]


def test_cli_and_plugin_modules_import_light():
    """plugin.py and cli.py must not pull numpy-heavy stacks (torch, scipy, matplotlib, pytorch_kinematics)."""
    code = (
        "import sys, softlab_plugins.hands.human_hand.plugin, softlab_plugins.hands.human_hand.cli;"
        "heavy=[m for m in ('torch','scipy','matplotlib','pytorch_kinematics','pandas') if m in sys.modules];"
        "print(heavy); sys.exit(1 if heavy else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
