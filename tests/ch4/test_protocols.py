"""The ch. 4 protocol and rig files: they validate, expand to the thesis's designs, and run end to end (reduced)."""

from __future__ import annotations

from pathlib import Path

import pytest

from softlab.errors import ProtocolError
from softlab.protocol.loader import load_protocol
from softlab.protocol.schedule import expand

ROOT = Path(__file__).resolve().parents[2]
PROTOCOLS = ["ch4_characterization.yaml", "ch4_pick_and_place.yaml", "ch4_sensitivity.yaml"]


@pytest.mark.parametrize("name", PROTOCOLS)
def test_protocol_validates(name):
    loaded = load_protocol(ROOT / "protocols" / name)
    assert loaded.protocol.method.plugin == "cooperative_transport"
    assert loaded.protocol.world.plugin == "cooperative_transport_world"


def test_rig_file_validates():
    import yaml

    from softlab.protocol.schema import Rig

    rig = Rig.model_validate(yaml.safe_load((ROOT / "devices" / "rigs" / "ch4_sawyer_ft.yaml").read_text()))
    assert {r: d.plugin for r, d in rig.devices.items()} == {
        "arm": "velocity_arm", "ft": "ati_netft", "box": "mocap_pose", "operator": "virtual_operator",
        "contact": "patch_contact"}
    from softlab_plugins.arms.velocity_arm import VelocityArm
    from softlab_plugins.sensors.mocap import MocapPose
    from softlab_plugins.sensors.netft import NetFT

    VelocityArm.Options.model_validate(rig.devices["arm"].options)
    NetFT.Options.model_validate(rig.devices["ft"].options)
    MocapPose.Options.model_validate(rig.devices["box"].options)


def test_characterization_design():
    """One skilled operator; tasks x, y, z; 5 trials per task and controller (§4.4.1): 30 trials."""
    loaded = load_protocol(ROOT / "protocols" / "ch4_characterization.yaml")
    trials = expand(loaded.protocol).trials
    assert len(trials) == 30
    cells = {(t.levels["task"], t.levels["controller"]) for t in trials}
    assert cells == {(a, c) for a in "xyz" for c in ("sp", "ep")}
    w = loaded.protocol.world.options
    assert w["box"] == {"size": [0.33, 0.25, 0.15], "mass": 0.5}


def test_pick_and_place_design():
    """10 naive participants; training 2 EP + 2 SP alternating, test 1 each; half start with EP; blinded."""
    loaded = load_protocol(ROOT / "protocols" / "ch4_pick_and_place.yaml")
    trials = expand(loaded.protocol).trials
    assert len(trials) == 60
    by_p: dict[str, list] = {}
    for t in trials:
        by_p.setdefault(t.participant, []).append(t)
    assert len(by_p) == 10
    firsts = []
    for pid, ts in by_p.items():
        ctrls = [t.levels["controller"] for t in ts]
        phases = [t.phase for t in ts]
        assert phases == ["training"] * 4 + ["test"] * 2
        assert ctrls[0] != ctrls[1] and ctrls[:2] == ctrls[2:4] == ctrls[4:6]  # alternating
        firsts.append(ctrls[0])
        # blinded: the participant-facing code is not the level name
        assert all(t.codes["controller"] not in ("sp", "ep") for t in ts)
    assert firsts.count("ep") == 5
    w = loaded.protocol.world.options
    assert w["box"] == {"size": [0.365, 0.34, 0.11], "mass": 0.4}
    from softlab_plugins.methods.cooperative_grasp.method import TransportOptions

    opts = TransportOptions(**loaded.protocol.method.options)
    task = opts.tasks[opts.task]
    assert task.displacement == [0.47, -0.27, 0.0] and task.rotation_deg == 35.0


def _write(tmp_path, text):
    p = tmp_path / "p.yaml"
    p.write_text(text)
    return p


def _variant(old: str, new: str) -> str:
    text = (ROOT / "protocols" / "ch4_characterization.yaml").read_text()
    text = text.replace("rig: ch4_sawyer_ft", f"rig: {ROOT / 'devices' / 'rigs' / 'ch4_sawyer_ft.yaml'}")
    assert old in text
    return text.replace(old, new)


def test_unknown_controller_level_is_reported_with_its_location(tmp_path):
    p = _write(tmp_path, _variant("levels: [sp, ep]", "levels: [sp, epp]"))
    with pytest.raises(ProtocolError) as err:
        load_protocol(p)
    msgs = [str(x) for x in err.value.problems]
    assert any("epp" in m and "variables.controller.levels[1]" in m for m in msgs), msgs


def test_patch_mismatch_between_world_and_controller_is_reported(tmp_path):
    p = _write(tmp_path, _variant("patch: {size: [0.10, 0.10]}", "patch: {size: [0.15, 0.15]}"))
    with pytest.raises(ProtocolError) as err:
        load_protocol(p)
    assert any("patch" in str(x) for x in err.value.problems)


def test_characterization_runs_end_to_end_reduced(tmp_path):
    """The README's main job, reduced: task x shortened to 10 cm, one trial per controller, through the engine."""
    text = _variant("levels: [x, y, z]", "levels: [x]")
    text = text.replace("repetitions: 5", "repetitions: 1")
    text = text.replace("    timeout_s: 90", "    timeout_s: 60\n    tasks: {x: {displacement: [0.1, 0.0, 0.0]}}")
    p = _write(tmp_path, text)
    from softlab.engine.runner import run_protocol
    from softlab.store.read import read_store

    store = tmp_path / "s.sqlite"
    rid = run_protocol(p, store=store)
    reader = read_store(store)
    df = reader.trials(rid)
    assert list(df["status"]) == ["done", "done"]
    assert set(df["outcome"]) == {"placed"}
    assert (df["m.diff_x"] > 0.07).all()
    assert len(reader.stream(rid, "plate", index=0)) > 100
    from softlab.cli.results import summary

    s = summary(reader, rid)
    rows = s["method"]["characterization"]
    assert {r["controller"] for r in rows} == {"sp", "ep"}


def test_sensitivity_sweep_jobs_are_valid_campaign_jobs():
    """Every job of the sweep loads and validates with its overrides applied (before any run starts)."""
    from softlab.engine.campaign import prepare
    from softlab_plugins.methods.cooperative_grasp.transport_sweep import SWEEP, jobs

    js = jobs()
    assert len(js) == len(SWEEP) and js[0].label == "base"
    for job in js:
        loaded = prepare(job)
        ctrl = loaded.protocol.method.options.get("controller", {})
        for key, value in job.overrides.items():
            if key.startswith("method.options.controller."):
                assert ctrl[key.rsplit(".", 1)[1]] == value
