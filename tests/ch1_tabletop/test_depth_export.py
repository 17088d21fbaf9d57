"""`softlab cs depth RUN`: a tabletop run's recorded depth images as PNG (mm) and NPY (m) files, equal to the
recorded stream; a run without images and a bad option are one error line with exit code 2."""

from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("mujoco")

from cli_run import cli  # noqa: E402
from softlab.engine.campaign import apply_overrides  # noqa: E402
from softlab.engine.runner import run_protocol  # noqa: E402
from softlab.store.read import read_store  # noqa: E402
from softlab_plugins.worlds.tabletop.depth import depth_from_rows, load_depth_npy, load_depth_png  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One quick trial (the arm's base 2.5 m away: captured and planned, then unreachable before any move)."""
    tmp = tmp_path_factory.mktemp("depth")
    rig = yaml.safe_load((ROOT / "devices/rigs/ch1_softhand_tabletop.yaml").read_text())
    rig["devices"]["arm"]["options"]["base_pos"] = [-2.5, 0.0, 0.0]
    p = tmp / "p.yaml"
    p.write_text(apply_overrides((ROOT / "protocols/ch1_exp1_softhand.yaml").read_text(), {
        "phases.0.repetitions": 1, "variables.object.levels": ["pudding_box"], "rig": rig}))
    store = tmp / "s.sqlite"
    return store, run_protocol(p, store=store)


def test_png_and_npy_files_hold_the_recorded_image(run, tmp_path, capsys):
    store, run_id = run
    with read_store(store) as r:
        recorded = depth_from_rows(r.stream(run_id, "depth", index=0))
    assert recorded.shape == (120, 160) and recorded.max() > 0.5
    for fmt in ("npy", "png"):
        code, out, err = cli(capsys, "cs", "depth", run_id, "--store", store, "--out", tmp_path / fmt, "--format", fmt)
        assert code == 0, err
        (path,) = [Path(x) for x in out.split()]
        assert path.name == f"trial-0000-0.{fmt}"
        img = (load_depth_npy if fmt == "npy" else load_depth_png)(path)
        assert img.shape == recorded.shape
        # npy keeps the float32 metres; the PNG rounds to whole millimetres (16-bit)
        assert np.max(np.abs(img - recorded)) <= (0.0 if fmt == "npy" else 0.0005 + 1e-6)


def test_a_run_without_depth_images_and_a_bad_format_are_one_line_errors(run, tmp_path, capsys):
    store, run_id = run
    code, _, err = cli(capsys, "cs", "depth", run_id, "--store", store, "--out", tmp_path, "--format", "tiff")
    assert code == 2 and "unknown --format" in err
    code, _, err = cli(capsys, "cs", "depth", run_id, "--store", store, "--out", tmp_path, "--trial", "7")
    assert code == 2 and "no depth image of trial 7" in err
    other = tmp_path / "other.sqlite"
    other_id = run_protocol(ROOT / "protocols/templates/minimal.yaml", store=other)
    code, _, err = cli(capsys, "cs", "depth", other_id, "--store", other, "--out", tmp_path)
    assert code == 2 and "recorded no depth images" in err
