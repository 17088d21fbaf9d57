"""Questionnaire summaries: percentages per item from answer events, and `softlab show` carrying them."""

import math
import shutil
from pathlib import Path

import pytest
import yaml

from softlab.analysis.questionnaires import answer_rows, item_percentages, summarize_questionnaires

ITEMS = [
    {"id": "Q1", "text": "Was it easy?", "type": "categorical", "choices": ["yes", "no"]},
    {"id": "Q2", "text": "Precision", "type": "bipolar", "points": 5, "anchors": ["worse", "better"]},
    {"id": "Q3", "text": "Comments", "type": "text"},
]


def event(participant, answers, q="ux"):
    return {"kind": "questionnaire-answer", "data": {"questionnaire": q, "participant": participant, "answers": answers}}


def test_percentages_count_every_row_in_the_denominator():
    rows = [{"Q1": "yes", "Q2": 5}, {"Q1": "yes", "Q2": 4}, {"Q1": "no"}, {"Q2": "5"}]
    pct = item_percentages(rows, ITEMS)
    assert pct["Q1"] == {"yes": 50.0, "no": 25.0}  # one row did not answer Q1
    assert pct["Q2"] == {"1": 0.0, "2": 0.0, "3": 0.0, "4": 25.0, "5": 50.0}
    assert "Q3" not in pct  # free text is not tabulated
    assert math.isnan(item_percentages([], ITEMS)["Q1"]["yes"])


def test_summary_reads_only_its_questionnaire_and_answered_events():
    events = [
        event("P01", {"Q1": "yes", "Q2": 2}),
        event("P02", {"Q1": "no", "Q2": 2}),
        event("P03", None),  # recorded unanswered
        event("P01", {"Q1": "no"}, q="other"),
        {"kind": "note", "data": {}},
    ]
    assert [r["participant"] for r in answer_rows(events, "ux")] == ["P01", "P02"]
    rows = summarize_questionnaires(events, [{"name": "ux", "items": ITEMS}])
    by_item = {r["item"]: r for r in rows}
    assert by_item["Q1"]["n"] == 2 and by_item["Q1"]["percent"] == {"yes": 50.0, "no": 50.0}
    assert by_item["Q2"]["percent"]["2"] == 100.0
    assert by_item["Q3"]["n"] == 0


@pytest.mark.slow
def test_show_carries_the_questionnaire_of_a_run(tmp_path, capsys):
    """A reduced FingerPen precision study: its FP/C questionnaire appears in `softlab show --json`."""
    import json

    from softlab.cli.app import main
    from softlab.engine.runner import run_protocol

    root = Path(__file__).resolve().parents[2]
    doc = yaml.safe_load((root / "protocols" / "ch5_exp2_precision.yaml").read_text())
    doc["participants"]["count"] = 2
    for phase in doc["phases"]:
        phase["repetitions"] = 1
        if phase.get("gate"):
            phase["gate"] = {**phase["gate"], "min_trials": 3, "max_trials": 3}
    shutil.copytree(root / "devices", tmp_path / "devices")
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(doc))
    store = tmp_path / "s.sqlite"
    run_id = run_protocol(tmp_path / "p.yaml", store=store)
    capsys.readouterr()
    with pytest.raises(SystemExit) as code:
        main(["show", run_id, "--store", str(store), "--json"])
    assert code.value.code == 0
    shown = json.loads(capsys.readouterr().out)
    items = {r["item"]: r for r in shown["questionnaires"]}
    assert {"FP1", "FP2", "FP3", "FP4", "C1", "C2", "C3", "C4"} <= set(items)
    for r in items.values():
        assert r["n"] == 2  # both virtual participants answered every item
        assert sum(r["percent"].values()) == pytest.approx(100.0)
