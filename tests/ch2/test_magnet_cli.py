"""``softlab magnet``: the design calculator prints facts.md's worked values, and bad values are one error line (exit 2)."""

import json

import numpy as np
import pytest

from tests.cli_run import cli


def run_json(capsys, *args):
    code, out, err = cli(capsys, "magnet", *args, "--json")
    assert code == 0, err
    return json.loads(out)


def test_dipole_prints_the_worked_example(capsys):
    """facts.md: m1 = 0.065436, m2 = 0.3125 A·m² along z, r = [25, 10, 4] mm."""
    d = run_json(capsys, "dipole", "--m1", "0,0,0.065436", "--m2", "0,0,0.3125", "--r", "0.025,0.01,0.004")
    np.testing.assert_allclose(d["B"], [1.3133863e-4, 5.2535452e-5, -3.0339223e-4], rtol=1e-6)
    np.testing.assert_allclose(d["F"], [9.1530484e-3, 3.6612194e-3, 4.7479535e-3], rtol=1e-6)
    np.testing.assert_allclose(d["tau"][:2], [-1.6417e-5, 4.1043e-5], rtol=1e-4)
    assert d["U"] == pytest.approx(-0.3125 * d["B"][2], rel=1e-9)
    assert d["F_radial"] > 0  # side by side, parallel: they repel
    assert d["units"]["F"] == "N"


def test_dipole_text_states_the_convention_and_attraction(capsys):
    code, out, _ = cli(capsys, "magnet", "dipole", "--m1", "0,0,0.3", "--m2", "0,0,0.07", "--r", "0,0,-0.03")
    assert code == 0
    assert "on 2" in out and "attract" in out
    code, out, _ = cli(capsys, "magnet", "dipole", "--help")
    assert code == 0
    text = " ".join(out.split())  # help is wrapped to the terminal's width
    assert "relative to dipole 1" in text and "act on dipole 2" in text and "SI units" in text


def test_moments(capsys):
    assert run_json(capsys, "moment", "electromagnet", "--turns", "1200", "--current", "0.41", "--area", "133e-6")["moment"] == pytest.approx(0.065436, rel=1e-6)
    cored = run_json(capsys, "moment", "electromagnet", "--turns", "1200", "--current", "-0.41", "--area", "133e-6",
                     "--core-br", "0.49", "--core-volume", "2e-6")
    assert cored["core"] == pytest.approx(-0.49 / (4e-7 * np.pi) * 2e-6, rel=1e-9)
    cyl = run_json(capsys, "moment", "permanent", "--shape", "cylinder", "--br", "1", "--diameter", "0.01", "--height", "0.005")
    assert cyl["moment"] == pytest.approx(0.3125, rel=1e-6)
    box = run_json(capsys, "moment", "permanent", "--shape", "box", "--br", "1.3", "--a", "0.01", "--b", "0.02", "--c", "0.003")
    assert box["moment"] == pytest.approx(1.3 / (4e-7 * np.pi) * 6e-7, rel=1e-9)


def test_ucore_worked_example(capsys):
    """facts.md: 1.1882289e-3 N at 8 cm, 0.48 % of 25 g, lifted from about 5.57 mm; a note on fringing."""
    d = run_json(capsys, "ucore", "--turns", "1200", "--current", "0.41", "--gap-area", "1e-4", "--gap", "0.08", "--mass", "0.025")
    assert d["F"] == pytest.approx(1.1882289e-3, rel=1e-6)
    assert d["ratio"] == pytest.approx(0.0048, rel=1e-2)
    assert d["lifts"] is False
    assert d["lift_gap"] == pytest.approx(5.57e-3, rel=1e-3)
    assert "fringing" in d["note"]
    close = run_json(capsys, "ucore", "--turns", "1200", "--current", "0.41", "--gap-area", "1e-4", "--gap", "0.005", "--mass", "0.025")
    assert close["lifts"] is True and "note" not in close


def test_funnel_json_and_plot(capsys, tmp_path):
    out = tmp_path / "funnel.png"
    d = run_json(capsys, "funnel", "--m-moving", "0,0,0.065", "--m-fixed", "0,0,0.3125", "--start", "0.02,-0.01,0.04",
                 "--contact", "0.005", "--plot", str(out))
    assert d["stopped"] and d["steps"] > 10
    assert (np.diff(d["energy"]) < 0).all()
    assert 0.005 <= d["final_distance"] < 0.006
    assert out.stat().st_size > 1000 and out.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    "args, words",
    [
        (["dipole", "--m1", "0,0,1", "--m2", "0,0,1", "--r", "0,0,0"], "--r must not be zero"),
        (["dipole", "--m1", "0,0,nan", "--m2", "0,0,1", "--r", "0,0,1"], "--m1 must be finite"),
        (["dipole", "--m1", "0,0,1", "--m2", "0,0,1", "--r", "0,inf,1"], "--r must be finite"),
        (["dipole", "--m1", "0,1", "--m2", "0,0,1", "--r", "0,0,1"], "--m1 needs 3"),
        (["dipole", "--m1", "0,0,1", "--m2", "0,0,1,2", "--r", "0,0,1"], "--m2 needs 3"),
        (["dipole", "--m1", "a,b,c", "--m2", "0,0,1", "--r", "0,0,1"], "--m1 must be numbers"),
        (["dipole", "--m1", "0,0,1", "--m2", "0,0,1", "--r", "0,0,1e-120"], "overflows"),
        (["moment", "electromagnet", "--turns", "abc", "--current", "1", "--area", "1e-4"], "--turns must be a number"),
        (["moment", "electromagnet", "--turns", "-1200", "--current", "1", "--area", "1e-4"], "--turns must be positive"),
        (["moment", "electromagnet", "--turns", "1200", "--current", "nan", "--area", "1e-4"], "--current must be a finite"),
        (["moment", "electromagnet", "--turns", "1200", "--current", "1", "--area", "0"], "--area must be positive"),
        (["moment", "electromagnet", "--turns", "1200", "--current", "1", "--area", "1e-4", "--core-br", "0.5"], "go together"),
        (["moment", "permanent", "--shape", "cylinder", "--br", "1", "--a", "0.01"], "--diameter and --height"),
        (["moment", "permanent", "--shape", "box", "--br", "1", "--diameter", "0.01"], "--a, --b and --c"),
        (["moment", "permanent", "--shape", "sphere", "--br", "1"], "cylinder or box"),
        (["moment", "permanent", "--shape", "box", "--br", "1000", "--a", "1", "--b", "1", "--c", "1"], "--br 1000 T is out of range"),
        (["moment", "permanent", "--shape", "cylinder", "--br", "-1", "--diameter", "0.01", "--height", "0.01"], "--br must be positive"),
        (["ucore", "--turns", "1200", "--current", "0.41", "--gap-area", "1e-4", "--gap", "0"], "--gap must be positive"),
        (["ucore", "--turns", "1200", "--current", "0.41", "--gap-area", "1e-4", "--gap", "0.01", "--mass", "-1"], "--mass must be positive"),
        (["ucore", "--turns", "1200", "--current", "0.41", "--gap-area", "nan", "--gap", "0.01"], "--gap-area must be a finite"),
        (["funnel", "--m-moving", "0,0,1", "--m-fixed", "0,0,1", "--start", "0,0,0.0005"], "within the contact distance"),
        (["funnel", "--m-moving", "0,0,1", "--m-fixed", "0,0,1", "--start", "0,0,0.05", "--step", "0"], "--step must be positive"),
        (["funnel", "--m-moving", "0,0,1", "--m-fixed", "0,0,1", "--start", "0,0,0.05", "--max-steps", "2.5"], "--max-steps"),
        (["funnel", "--m-moving", "0,0,1", "--m-fixed", "0,0,1", "--start", "0,0,0.05", "--plot", "x.txt"], ".png, .pdf or .svg"),
    ],
)
def test_bad_values_are_one_error_line(capsys, args, words):
    code, out, err = cli(capsys, "magnet", *args)
    assert code == 2
    assert err.startswith("error: ") and words in err, err
    assert len(err.strip().splitlines()) == 1
    assert out == ""


def test_lengths_in_millimetres_get_a_warning(capsys):
    code, out, err = cli(capsys, "magnet", "moment", "permanent", "--shape", "cylinder", "--br", "1", "--diameter", "10", "--height", "5")
    assert code == 0
    assert "warning: --diameter 10 m is over a metre" in err


def test_the_cli_module_imports_no_numpy_or_matplotlib():
    """Only typer at import: `softlab magnet --help` stays fast (numpy loads inside the commands)."""
    import subprocess
    import sys

    code = "import sys, softlab_plugins.magnetics.cli; print(sorted(m for m in ('numpy', 'matplotlib') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
