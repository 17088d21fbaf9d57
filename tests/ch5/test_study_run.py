"""The FingerPen protocols run end to end through the engine (reduced participant counts), then
`softlab compare`, `softlab power` and the method's summary read the store."""

import json
import re
import sqlite3
from pathlib import Path

import pytest
import yaml

from softlab.cli.app import main
from softlab.engine.runner import start_run
from softlab.protocol.loader import load_protocol
from softlab.store.read import read_store

ROOT = Path(__file__).resolve().parents[2]
PROTOCOLS = ["ch5_exp1_workspace.yaml", "ch5_exp2_precision.yaml", "ch5_pen_comparison.yaml"]


def run_reduced(name, store, seed=None, **overrides):
    from softlab.cli.power import apply_overrides

    path = ROOT / "protocols" / name
    data = apply_overrides(yaml.safe_load(path.read_text()), overrides)
    handle = start_run(load_protocol(path, text=yaml.safe_dump(data, sort_keys=False)), store=store, seed=seed)
    assert handle.wait() == "done"
    return handle.run_id


from cli_run import cli


@pytest.mark.parametrize("name", PROTOCOLS)
def test_protocols_validate(name):
    loaded = load_protocol(ROOT / "protocols" / name)
    assert loaded.protocol.method.plugin == "fingerpen_study"
    assert loaded.rig.devices["screen"].plugin == "touchscreen"


def test_exp1_runs_and_compare_prints_the_test(tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    rid = run_reduced("ch5_exp1_workspace.yaml", store, **{"participants.count": 8})
    df = read_store(store).trials(rid)
    assert len(df) == 16 and set(df["level.posture"]) == {"fingerpen", "freefinger"}
    assert df["m.width"].notna().all() and df["m.height"].notna().all()
    touch = read_store(store).stream(rid, "touch", index=0)
    assert {"t", "x", "y", "stroke", "pointer"} <= set(touch.columns)
    code, out, err = cli(capsys, "compare", rid, "--metric", "height", "--within", "posture",
                         "--paired-by", "participant", "--levels", "fingerpen,freefinger", "--store", str(store),
                         "--json")
    assert code == 0, err
    (row,) = json.loads(out)
    assert row["n"] == 8 and row["test"] in ("paired_t", "wilcoxon_signed_rank")
    assert row["a"] == "fingerpen" and "Shapiro" in row["reason"] or "outlier" in row["reason"]
    # by hand from the table: mean of per-participant differences
    w = df.pivot(index="participant", columns="level.posture", values="m.height")
    assert row["mean_diff"] == pytest.approx((w["fingerpen"] - w["freefinger"]).mean())
    code, out, _ = cli(capsys, "compare", rid, "--metric", "height", "--within", "posture", "--store", str(store))
    assert code == 0 and "why:" in out and "phase=workspace" in out
    # bad input: exit 2 with a hint, no traceback
    code, _, err = cli(capsys, "compare", rid, "--metric", "heigth", "--within", "posture", "--store", str(store))
    assert code == 2 and "did you mean 'height'" in err and "Traceback" not in err


def test_exp2_runs_with_training_questionnaire_and_summary(tmp_path):
    store = tmp_path / "s.sqlite"
    rid = run_reduced("ch5_exp2_precision.yaml", store, **{"participants.count": 2})
    reader = read_store(store)
    df = reader.trials(rid)
    assert set(df["phase"]) >= {"pre_training", "training", "post_training"}
    assert set(df[df["phase"] == "training"]["level.posture"]) == {"fingerpen"}
    done = df[df["status"] == "done"]
    assert done["m.mean_err"].notna().all()
    from softlab_plugins.methods.fingerpen.questionnaire import answers_from_events

    answers = answers_from_events(reader.events(rid), "user_experience")
    assert len(answers) == 2 and {"FP1", "C4"} <= set(answers[0])
    from softlab_plugins.methods.fingerpen.method import FingerPenStudy

    loaded = load_protocol(ROOT / "protocols" / "ch5_exp2_precision.yaml")
    tables = FingerPenStudy(loaded.method_options).summarize(df, loaded.protocol)
    comp = tables["posture comparison (FingerPen − FreeFinger, paired)"]
    cells = {(r["phase"], r["figure"], r["metric"]) for r in comp}
    assert ("pre_training", "triangle", "mean_err") in cells and ("post_training", "puzzle", "time") in cells
    assert not any(r["phase"] == "training" for r in comp)  # FingerPen only: nothing to pair


def test_participant_records_hold_pseudonyms_only(tmp_path):
    """No field for a name: not in the protocol schema, not in the store's participants table."""
    from pydantic import ValidationError

    from softlab.protocol.schema import Participants

    assert not any("name" in f for f in Participants.model_fields)
    with pytest.raises(ValidationError):
        Participants.model_validate({"count": 1, "names": ["Mario Rossi"]})
    with pytest.raises(ValidationError):
        Participants.model_validate({"ids": ["Mario Rossi"]})
    store = tmp_path / "s.sqlite"
    rid = run_reduced("ch5_exp1_workspace.yaml", store, **{"participants.count": 2})
    con = sqlite3.connect(store)
    cols = [r[1] for r in con.execute("PRAGMA table_info(participants)")]
    assert not any("name" in c for c in cols)
    ids = [r[0] for r in con.execute("SELECT id FROM participants WHERE run=?", (rid,))]
    assert ids and all(re.fullmatch(r"P\d{2}", i) for i in ids)


def test_between_groups_compare_across_runs(tmp_path, capsys):
    """Pen group (its own run) against the FingerPen group of Experiment 1: Welch's t, n = 6 + 4."""
    store = tmp_path / "s.sqlite"
    r1 = run_reduced("ch5_exp1_workspace.yaml", store, **{"participants.count": 6})
    r2 = run_reduced("ch5_pen_comparison.yaml", store, **{"participants.ids": ["S01", "S02", "S03", "S04"]})
    code, out, err = cli(capsys, "compare", r1, r2, "--metric", "width", "--between", "posture",
                         "--levels", "fingerpen,pen", "--by", "figure", "--store", str(store), "--json")
    assert code == 0, err
    rows = json.loads(out)
    ciao = [r for r in rows if r["cell"].get("figure") in ("ciao", None)]
    assert ciao and ciao[0]["test"] == "welch_t" and (ciao[0]["n_a"], ciao[0]["n_b"]) == (6, 4)


def test_power_command_runs_the_protocol(tmp_path, capsys):
    code, out, err = cli(capsys, "power", str(ROOT / "protocols" / "ch5_exp1_workspace.yaml"),
                         "--metric", "height", "--within", "posture", "--participants", "6:8:2", "--seeds", "2",
                         "--effect", "participants.model.postures.fingerpen.size_y=0.7",
                         "--executor", "inprocess", "--json")
    assert code == 0, err
    res = json.loads(out)
    assert [r["participants"] for r in res["rows"]] == [6, 8]
    assert all(r["runs"] == 2 and 0 <= r["power"] <= 1 for r in res["rows"])
    assert res["effect"] == {"participants.model.postures.fingerpen.size_y": 0.7}
    code, _, err = cli(capsys, "power", str(ROOT / "protocols" / "ch5_exp1_workspace.yaml"), "--metric", "height",
                       "--within", "posture", "--participants", "9:3")
    assert code == 2 and "start:stop" in err


def test_unknown_figure_and_writer_option_are_located_errors(tmp_path):
    from softlab.errors import ProtocolError

    path = ROOT / "protocols" / "ch5_exp2_precision.yaml"
    text = path.read_text().replace("ellipse", "elipse")  # consistent design, unknown stimulus
    with pytest.raises(ProtocolError) as exc:
        load_protocol(path, text=text)
    (p,) = [p for p in exc.value.problems if "elipse" in p.message]
    assert p.where.line is not None and "did you mean 'ellipse'" in p.hint
    text = path.read_text().replace("speed: 0.85", "sped: 0.85", 1)
    with pytest.raises(ProtocolError) as exc:
        load_protocol(path, text=text)
    assert any("sped" in p.message and p.where.line for p in exc.value.problems)


def test_stopped_and_resumed_run_writes_what_an_uninterrupted_one_would(tmp_path):
    """Virtual participants are a pure function of their seed and completed trials: stop a run
    after a few trials, resume it, and every trial's metrics equal those of an uninterrupted run
    with the same seed (FingerPen is `unfamiliar`, so practice counts enter the noise)."""
    from softlab.cli.power import apply_overrides
    from softlab.engine.runner import resume_run

    path = ROOT / "protocols" / "ch5_exp2_precision.yaml"
    data = apply_overrides(yaml.safe_load(path.read_text()), {"participants.count": 1})
    loaded = load_protocol(path, text=yaml.safe_dump(data, sort_keys=False))
    whole = tmp_path / "whole.sqlite"
    h = start_run(loaded, store=whole, seed=77)
    assert h.wait() == "done"
    ref = read_store(whole).trials(h.run_id)
    part = tmp_path / "part.sqlite"
    seen = []

    def stop_after_some(doc):
        if doc["type"] == "trial-stop":
            seen.append(doc["index"])
            if len(seen) == 14:  # inside the training phase
                h2.stop()

    h2 = start_run(loaded, store=part, seed=77, observers=[stop_after_some])
    h2.wait()
    first = read_store(part).trials(h2.run_id)
    assert 0 < (first["status"] == "done").sum() < (ref["status"] == "done").sum()
    h3 = resume_run(h2.run_id, store=part)
    assert h3.wait() == "done"
    got = read_store(part).trials(h2.run_id)
    got = got[got["final"].astype(bool)].set_index("index").sort_index()
    want = ref[ref["final"].astype(bool)].set_index("index").sort_index()
    assert list(got["status"]) == list(want["status"])
    for col in ("m.mean_err", "m.max_err", "m.time"):
        assert got[col].fillna(-1).tolist() == pytest.approx(want[col].fillna(-1).tolist(), rel=1e-12)
