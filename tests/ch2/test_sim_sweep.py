"""The design sweep (cheap Eq. 2.2 model, Monte-Carlo): more magnet means more success, no current none,
bad designs are one clear error, and `softlab magnet chart` plots a run (and refuses one that is not a sweep)."""

from pathlib import Path

import numpy as np
import pytest

from softlab.engine.campaign import apply_overrides
from softlab.engine.runner import run_protocol
from softlab.errors import SoftlabError
from softlab_plugins.methods.magnetic_actuation.sweep import DesignSweepOptions, guidance_probability, parse_magnet
from tests.cli_run import cli

ROOT = Path(__file__).resolve().parents[2]


def _p(seed=7, **kw):
    return guidance_probability(DesignSweepOptions(samples=48, duration_s=0.5, **kw), np.random.default_rng(seed))


def test_no_current_never_succeeds_and_more_current_never_hurts():
    # the same seed draws the same displacements: P can only grow with the electromagnet's moment
    ps = [_p(current=i)["p_success"] for i in (0.0, 0.1, 0.41, 1.0, 3.0)]
    assert ps[0] == 0.0
    assert all(a <= b for a, b in zip(ps, ps[1:]))
    assert ps[-1] > ps[1]  # and it does grow over this range
    near, far = _p(displacement_mm=18)["p_success"], _p(displacement_mm=40)["p_success"]
    assert near > far


def test_stronger_magnet_grade_and_size_help():
    weak = _p(grade="N35", magnet="10x1")
    strong = _p(grade="N52", magnet="10x5")
    assert strong["moment_pm"] > weak["moment_pm"] and strong["p_success"] >= weak["p_success"]
    assert strong["moment_pm"] == pytest.approx(1.42 / (4e-7 * np.pi) * np.pi * 0.01 ** 2 / 4 * 0.005, rel=1e-9)


def test_bad_designs_are_clear_errors():
    with pytest.raises(SoftlabError, match="unknown magnet grade 'N99'"):
        _p(grade="N99")
    for bad in ("10by5", "0x5", "nanx5", "infx1"):
        with pytest.raises(SoftlabError, match="magnet size"):
            parse_magnet(bad)


def test_sweep_runs_headless_and_charts(tmp_path, capsys, monkeypatch):
    text = (ROOT / "protocols/ch2_design_sweep.yaml").read_text()
    small = {"variables.current.levels": [0.41, 1.0], "variables.turns.levels": [1200],
             "variables.grade.levels": ["N52_thesis"], "variables.magnet.levels": ["10x5"],
             "variables.displacement_mm.levels": [20, 35], "method.options.samples": 16}
    p = tmp_path / "sweep.yaml"
    p.write_text(apply_overrides(text, small))
    store = tmp_path / "s.sqlite"
    run_id = run_protocol(p, store=store)
    out = tmp_path / "chart.png"
    code, stdout, err = cli(capsys, "magnet", "chart", run_id, "--out", out, "--store", store)
    assert code == 0, err
    assert "4 designs" in stdout and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a run that is not a sweep, a bad suffix: one error line, exit 2
    g = tmp_path / "g.yaml"
    g.write_text(apply_overrides((ROOT / "protocols/ch2_noncontact.yaml").read_text(),
                                 {"variables.force_model.levels": ["ucore"], "variables.gap_mm.levels": [80],
                                  "method.options.duration_s": 0.05}))
    other = run_protocol(g, store=store)
    code, _, err = cli(capsys, "magnet", "chart", other, "--out", tmp_path / "x.png", "--store", store)
    assert code == 2 and "is not a design sweep" in err and len(err.strip().splitlines()) <= 2
    code, _, err = cli(capsys, "magnet", "chart", run_id, "--out", tmp_path / "x.txt", "--store", store)
    assert code == 2 and "must be .png, .pdf or .svg" in err
