"""`softlab contact pressure|correction`: values, JSON, and bad input → message and exit 2, no traceback."""

import json

import pytest

from softlab.cli.app import main


def run(capsys, *args):
    with pytest.raises(SystemExit) as info:
        main(["contact", *args])
    out = capsys.readouterr()
    return info.value.code, out.out, out.err


def test_pressure_json(capsys):
    """Rectangle 0.1 × 0.08 m, f_z = 10 N, m_x = 0.1 N·m: p = 1250 + 23437.5 y (corrected Eq. 4.8)."""
    code, out, err = run(capsys, "pressure", "--wrench", "0,0,10,0.1,0,0", "--patch", "0.1,0.08", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert data["pressure"] == pytest.approx([2187.5, 2187.5, 312.5, 312.5])
    assert data["p_min"] == pytest.approx(312.5) and data["contact"] is True


def test_pressure_text_and_lift_off(capsys):
    code, out, _ = run(capsys, "pressure", "--wrench", "0,0,10,0,0.2,0", "--patch", "0.1,0.1")
    assert code == 0
    assert "contact lost" in out and "p_min = -200 Pa" in out
    code, out, _ = run(capsys, "pressure", "--wrench", "0,0,-10,0,-0.2,0", "--load-on-plate", "--json")
    assert json.loads(out)["p_min"] == pytest.approx(-200)


def test_pressure_polygon(capsys):
    code, out, _ = run(capsys, "pressure", "--wrench", "0,0,6,0,0,0", "--polygon", "0,0;0.1,0;0,0.1", "--json")
    assert code == 0
    # a triangle's centroid is not at the origin: a pure normal force at the origin tilts the pressure
    p = json.loads(out)["pressure"]
    assert sum(p) / 3 == pytest.approx(6 / 0.005)


def test_correction_sp_and_ep(capsys):
    code, out, _ = run(capsys, "correction", "--method", "sp", "--wrench", "0,3,2,0.1,0,0",
                       "--fmin", "5", "--fmax", "25", "--mu-s", "0.5", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["e_f"] == pytest.approx([0, -2, 3])  # e_n = 3 n; e_t = -(3 - 0.5*2) t
    assert data["e_m"] == pytest.approx([-0.1, 0, 0])
    code, out, _ = run(capsys, "correction", "--method", "ep", "--wrench", "0,0,10,0.2,0,-0.5",
                       "--fmin", "5", "--fmax", "25", "--mu-s", "0.5", "--mu-t", "0.02", "--kmb", "1e-4")
    assert code == 0
    # p_min = 1000 - 12*0.2*0.05/1e-4 = -200 Pa; e_mb = -1e-4*200*x̂; e_mz = -(0.5 - 0.02*10)*sign(-0.5) ẑ
    assert "p_min = -200 Pa" in out
    assert "e_m = [-0.02, 0, 0.3] N*m" in out


@pytest.mark.parametrize(
    "args, message",
    [
        (["--fmin", "25", "--fmax", "5"], "below f_max"),
        (["--fmin", "5", "--fmax", "5"], "below f_max"),
        (["--mu-s", "0"], "positive"),
        (["--mu-s", "-1"], "positive"),
        (["--cs", "0"], "(0, 1]"),
        (["--cs", "1.5"], "(0, 1]"),
        (["--ct", "2"], "(0, 1]"),
        (["--patch", "0.1,0"], "patch sides"),
        (["--patch", "0.1"], "2 comma-separated"),
        (["--wrench", "1,2,3"], "6 comma-separated"),
        (["--wrench", "a,b,c,d,e,f"], "must be numbers"),
        (["--wrench", "1,2,3,4,5,nan"], "finite"),
        (["--normal", "0,0,0"], "zero vector"),
        (["--method", "xp"], "unknown method"),
        (["--mu-t", "-0.01"], "positive"),
        (["--polygon", "0,0;1,0;0.2,0.2;0,1"], "convex"),
    ],
)
def test_bad_values_exit_2(capsys, args, message):
    base = {"--method": "ep", "--wrench": "0,0,10,0,0,0", "--normal": "0,0,1", "--fmin": "5", "--fmax": "25", "--mu-s": "0.5"}
    for flag, value in zip(args[::2], args[1::2]):
        base[flag] = value
    argv = ["correction"] + [x for kv in base.items() for x in kv]
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert message in err
    assert "Traceback" not in err


def test_pressure_bad_patch_exit_2(capsys):
    code, _, err = run(capsys, "pressure", "--wrench", "0,0,10,0,0,0", "--patch", "-0.1,0.1")
    assert code == 2 and "patch sides" in err


@pytest.mark.parametrize(
    "args, message",
    [
        (["--param", "k_fx", "--values", "1"], "unknown controller option"),
        (["--param", "c_s", "--values", "1.5"], "c_s"),
        (["--param", "k_f"], "go together"),
        (["--method", "xx"], "unknown method"),
    ],
)
def test_sweep_bad_values_exit_2(capsys, args, message):
    code, _, err = run(capsys, "sweep", *args)
    assert code == 2 and message in err and "Traceback" not in err
