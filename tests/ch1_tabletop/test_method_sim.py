"""The ch. 1 tabletop protocols run headless on the real parts (tabletop world, planner, arms, F/T, camera).

Reduced runs (a trial or two each): every trial ends with one of the method's outcome labels and its
reason, never a crash of the run; an object the arm cannot reach is ``unreachable`` before any move;
no object in the camera's view is ``no_grasp_found``; a hand whose closure reading stays open (an
injected freeze of its ``closure``) is ``hand_cannot_close``; ``softlab show`` and the report's section
give the per-object, per-alignment table with the labels.
"""

import json
from pathlib import Path

import pytest
import yaml

pytest.importorskip("mujoco")

from cli_run import cli  # noqa: E402
from softlab.engine.campaign import apply_overrides  # noqa: E402
from softlab.engine.runner import run_protocol  # noqa: E402
from softlab.protocol.loader import load_protocol  # noqa: E402
from softlab.store.read import read_store  # noqa: E402
from softlab_plugins.methods.tabletop_grasp.judge import LABELS  # noqa: E402
from softlab_plugins.methods.tabletop_grasp.tables import TITLE  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PROTOCOLS = ("ch1_exp1_softhand.yaml", "ch1_exp2_rbo_cs_vs_s.yaml", "ch1_exp3_pinch_precision.yaml",
             "ch1_exp3_precision_iiwa.yaml")


def _run(tmp_path, name, overrides):
    p = tmp_path / name
    p.write_text(apply_overrides((ROOT / "protocols" / name).read_text(), overrides))
    store = tmp_path / "s.sqlite"
    run_id = run_protocol(p, store=store)
    return store, run_id, read_store(store).trial_rows(run_id)


@pytest.mark.parametrize("name", PROTOCOLS)
def test_protocols_validate_with_the_thesis_counts(name):
    loaded = load_protocol(ROOT / "protocols" / name)
    p = loaded.protocol
    assert p.method.plugin == "tabletop_grasp" and p.world.plugin == "tabletop"
    n = {"ch1_exp1_softhand.yaml": 110, "ch1_exp2_rbo_cs_vs_s.yaml": 80, "ch1_exp3_pinch_precision.yaml": 15,
         "ch1_exp3_precision_iiwa.yaml": 20}[name]
    cells = 1
    for v in p.variables.values():
        cells *= len(v.levels)
    assert cells * p.phases[0].repetitions == n  # 225 trials over the four (§1.3)


def test_a_level_the_hand_has_no_closure_for_is_refused_at_validation(tmp_path):
    from softlab.errors import ProtocolError

    p = tmp_path / "bad.yaml"
    p.write_text(apply_overrides((ROOT / "protocols/ch1_exp3_pinch_precision.yaml").read_text(),
                                 {"variables.closure.levels": ["precision"]}))
    with pytest.raises(ProtocolError, match="no closure 'precision'"):
        load_protocol(p)


def test_cs_and_s_trials_end_with_a_label_and_a_frozen_hand_cannot_close(tmp_path, capsys):
    store, run_id, rows = _run(tmp_path, "ch1_exp2_rbo_cs_vs_s.yaml", {
        "phases.0.repetitions": 1, "variables.object.levels": ["cuboid_box"],
        # the freeze in the CS trial: the S trial's grasp holds the box whatever the reading says (a held
        # object outranks the closure reading in the judge), since the world's friction no longer creeps
        "faults.inject": {"hand": [{"kind": "freeze", "methods": ["closure"], "trials": [0]}]}})
    assert [r["status"] for r in rows] == ["done", "done"]
    assert [r["levels"]["alignment"] for r in rows] == ["cs", "s"]
    for r in rows:
        assert r["outcome"] in LABELS and r["notes"], r
        assert r["data"]["label"] == r["outcome"] and r["success"] == (r["outcome"] == "success")
        assert r["metrics"]["planned"] == 1.0 and r["data"]["grasp"]["quality"] > 0
    assert rows[0]["outcome"] == "hand_cannot_close" and rows[0]["metrics"]["closed_fraction"] < 0.8
    reader = read_store(store)
    depth = reader.stream(run_id, "depth", index=0)
    assert len(depth) == 120 and "u159" in depth.columns and (depth["u80"] > 0.4).all()  # the table, 0.6 m down
    code, out, err = cli(capsys, "show", run_id, "--json", "--store", store)
    assert code == 0, err
    tables = json.loads(out)["method"]
    got = {(r["object"], r["alignment"]): r for r in tables[TITLE]}
    assert set(got) == {("cuboid_box", "cs"), ("cuboid_box", "s")}
    assert got[("cuboid_box", "cs")]["hand_cannot_close"] == 1
    assert [r["alignment"] for r in tables["per alignment"]] == ["cs", "s"]
    from softlab.report.build import build_report

    with read_store(store) as rd:
        report = build_report(rd, [run_id])
    (section,) = [s for s in report.runs[0].sections if s.title.startswith("Tabletop grasps")]
    assert section.figures and section.figures[0].alt and section.figures[0].png_bytes()[:4] == b"\x89PNG"
    assert section.tables[0].rows[0][:2] == ["cuboid_box", "cs"]


def test_an_object_out_of_the_arms_reach_is_unreachable_before_any_move(tmp_path):
    rig = yaml.safe_load((ROOT / "devices/rigs/ch1_softhand_tabletop.yaml").read_text())
    rig["devices"]["arm"]["options"]["base_pos"] = [-2.5, 0.0, 0.0]  # 2.5 m away: beyond the Sawyer's 1.26 m
    _, _, rows = _run(tmp_path, "ch1_exp1_softhand.yaml", {
        "phases.0.repetitions": 1, "variables.object.levels": ["pudding_box"], "rig": rig})
    (r,) = rows
    assert (r["status"], r["success"], r["outcome"]) == ("done", False, "unreachable")
    assert "out of reach" in r["notes"] or "alignment" in r["notes"]
    assert r["metrics"]["sim_seconds"] < 0.1  # decided before the arm moved


def test_no_object_in_the_cameras_view_is_no_grasp_found(tmp_path):
    _, _, rows = _run(tmp_path, "ch1_exp1_softhand.yaml", {
        "phases.0.repetitions": 1, "variables.object.levels": ["pudding_box"],
        "world.options.object_center": [0.45, 0.35], "world.options.object_region": 0.0})  # beside the image
    (r,) = rows
    assert (r["status"], r["success"], r["outcome"]) == ("done", False, "no_grasp_found")
    assert r["metrics"]["planned"] == 0.0
