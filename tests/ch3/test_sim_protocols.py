"""The ch. 3 garment protocols (mag_gripper_table world, mag_gripper_grasp method): they validate and run
headless; the trajectory senses the contact and lifts; a target estimate 3 cm off runs the blind grasp."""

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from softlab.engine.campaign import apply_overrides  # noqa: E402
from softlab.engine.runner import run_protocol  # noqa: E402
from softlab.errors import ProtocolError  # noqa: E402
from softlab.protocol.loader import load_protocol  # noqa: E402
from softlab.store.read import read_store  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SIM_PROTOCOLS = ("ch3_plate_size.yaml", "ch3_garments.yaml", "ch3_uncertainty.yaml", "ch3_magnet_on_off.yaml",
                 "ch3_small_objects.yaml")


# the descent starts 2 cm above the target instead of 4 (the magnet reaches under 1.5 cm): half the time
FAST = {"method.options.approach_m": 0.02}


def _run(tmp_path, name, overrides):
    overrides = {**FAST, **overrides}
    p = tmp_path / name
    p.write_text(apply_overrides((ROOT / "protocols" / name).read_text(), overrides))
    store = tmp_path / "s.sqlite"
    run_id = run_protocol(p, store=store)
    r = read_store(store)
    return r, run_id, r.trials(run_id)


@pytest.mark.parametrize("name", SIM_PROTOCOLS)
def test_protocols_validate(name):
    loaded = load_protocol(ROOT / "protocols" / name)
    assert loaded.protocol.method.plugin == "mag_gripper_grasp"
    assert loaded.protocol.world.plugin == "mag_gripper_table"


def test_a_misspelt_world_level_is_refused(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text(apply_overrides((ROOT / "protocols/ch3_garments.yaml").read_text(),
                                 {"world.options.garmnet": "tshirt"}))
    with pytest.raises(ProtocolError):
        load_protocol(p)


def test_plate_size_runs_senses_contact_and_lifts(tmp_path):
    r, run_id, trials = _run(tmp_path, "ch3_plate_size.yaml", {"phases.0.repetitions": 1})
    assert len(trials) == 3 and set(trials["level.plate_side_mm"]) == {10, 18, 25}
    assert (trials["m.contact"] == 1).all() and (trials["m.blind"] == 0).all()
    assert (trials["m.lift_mm"] > 100).all()  # the jaws held the plate through the 20 cm lift
    assert trials["success"].notna().all() and trials["success"].any()
    d = trials["m.attraction_distance_mm"]
    assert d.notna().all() and ((d > 1) & (d < 40)).all()  # attracted from a distance, before the face met it
    s = r.stream(run_id, "grasp", index=int(trials["index"].iloc[0]))
    assert {"face_z", "plate_z", "fsr", "opening"} <= set(s.columns)
    from softlab_plugins.methods.mag_gripper_grasp.method import MagGripperGrasp

    ((title, rows),) = MagGripperGrasp.__new__(MagGripperGrasp).summarize(trials, None).items()
    assert title.startswith("Table 3.1")
    assert [row["plate_side_mm"] for row in rows] == [10, 18, 25]
    assert [row["successes"] for row in rows] == [f"{int(bool(x))}/1" for x in trials["success"]]
    assert [row["thesis successes"] for row in rows] == ["8/10", "9/10", "9/10"]  # beside the thesis's
    # one print per plate: at least the face's own print cut to the plate, at most the face's diameter
    for row, side in zip(rows, (10, 18, 25)):
        assert min(side * 2 ** 0.5, 20) - 0.5 < row["mark spread (mm)"] <= 20.01


def test_garments_run(tmp_path):
    _, _, trials = _run(tmp_path, "ch3_garments.yaml", {"phases.0.repetitions": 1})
    assert list(trials["level.garment"]) == ["tshirt", "pullover", "bib", "towel"]
    assert (trials["m.contact"] == 1).all()
    assert np.isfinite(trials["m.garment_clearance_mm"]).all()


def test_an_estimate_3_cm_off_runs_the_blind_grasp(tmp_path):
    _, _, trials = _run(tmp_path, "ch3_garments.yaml", {"phases.0.repetitions": 1, "variables.garment.levels": ["bib"],
                                                        "method.options.error_y_mm": 30, "method.options.lift_m": 0.05})
    t = trials.iloc[0]
    assert t["m.blind"] == 1 and t["m.contact"] == 0
    assert t["m.lift_mm"] < 20  # the jaws closed beside the plate: it stays on the table


def test_uncertainty_runs_both_axes_with_and_without_the_blind_grasp(tmp_path):
    _, _, trials = _run(tmp_path, "ch3_uncertainty.yaml", {"phases.0.repetitions": 1, "phases.1.repetitions": 1,
                                                           "method.options.lift_m": 0.05})  # success is not asserted
    cells = set(zip(trials["phase"], trials["level.error_x_mm"], trials["level.error_y_mm"], trials["level.blind_grasp"]))
    assert cells == {("error_x", 10, 0, "on"), ("error_x", 10, 0, "off"), ("error_y", 0, 10, "on"),
                     ("error_y", 0, 10, "off")}
    off = trials[trials["level.blind_grasp"] == "off"]
    assert (off["m.blind"] == 0).all()  # never the square pattern when it is off
    assert (trials[trials["m.blind"] == 1]["level.blind_grasp"] == "on").all()


@pytest.mark.parametrize("override", [{"variables.blind_grasp.levels": ["on", "off", "maybe"]},
                                      {"variables.error_x_mm.levels": [10, 0, float("nan")]},
                                      {"variables.error_x_mm.levels": [10, 0, 500]}])
def test_bad_levels_are_located_problems(tmp_path, override):
    p = tmp_path / "u.yaml"
    p.write_text(apply_overrides((ROOT / "protocols/ch3_uncertainty.yaml").read_text(), override))
    with pytest.raises(ProtocolError) as err:
        load_protocol(p)
    (key,) = override
    name = key.split(".")[1]
    assert f"variables.{name}.levels[2]" in str(err.value)  # file, line and key of the bad level


def test_magnet_on_off_attracts_only_with_the_magnet(tmp_path):
    r, run_id, trials = _run(tmp_path, "ch3_magnet_on_off.yaml", {"phases.0.repetitions": 1})
    on = trials[trials["level.magnet"] == "on"].iloc[0]
    off = trials[trials["level.magnet"] == "off"].iloc[0]
    assert on["m.contact"] == 1 and off["m.contact"] == 1  # without the magnet the face touches the plate
    assert on["m.attraction_distance_mm"] > 1 and np.isnan(off["m.attraction_distance_mm"])
    s = r.stream(run_id, "grasp", index=int(off["index"]))
    assert (s["magnet"] == 0).all()  # the magnet never came on
    # §3.3.3's measures: both tips marked the fabric inside the open jaws' 13 cm; with the magnet the plate
    # tents the cloth and the face stops higher, so the closing tips meet the fabric nearer the plate
    for t in (on, off):
        assert 20 < t["m.jaw_mark_distance_mm"] < 130
        assert t["m.fabric_caught_cm2"] == pytest.approx(t["m.jaw_mark_distance_mm"] * 0.3, rel=0.02)  # 3 cm tips
        assert 0 < t["m.wrinkle_deg"] < 180
    assert on["m.jaw_mark_distance_mm"] < off["m.jaw_mark_distance_mm"]


def test_small_objects_run_and_show_success_per_object(tmp_path):
    _, _, trials = _run(tmp_path, "ch3_small_objects.yaml", {"phases.0.repetitions": 1,
                                                             "method.options.approach_m": 0.04})  # the clip: 22 mm
    assert list(trials["level.object"]) == ["box", "comb", "barrette", "paper_clip"]
    assert (trials["m.contact"] == 1).all()
    lifted = trials["m.lift_mm"] > 100
    assert (trials["success"] == lifted).all()  # success: the object's lowest point left the table
    from softlab_plugins.methods.mag_gripper_grasp.method import MagGripperGrasp

    ((title, rows),) = MagGripperGrasp.__new__(MagGripperGrasp).summarize(trials, None).items()
    assert title.startswith("§3.3.5")
    assert [row["object"] for row in rows] == ["box", "comb", "barrette", "paper_clip"]
    assert [row["successes"] for row in rows] == [f"{int(x)}/1" for x in lifted]
    assert all("mark spread (mm)" not in row for row in rows)  # no plate of known side on these
