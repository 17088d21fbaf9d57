"""Prompts, verdicts, questionnaires and gated phases through EngineControl (interactive and headless)."""

import fakes_engine
from softlab.store.read import read_store

from engine_helpers import Box, final_rows

QUESTIONNAIRES = """questionnaires:
  - name: effort
    when: end_of_participant
    items:
      - {id: effort, text: "How hard was it?", type: likert, points: 7}
  - name: pref
    when: end_of_phase
    phase: train
    items:
      - {id: pref, text: "Which felt better?", type: categorical, choices: [a, b]}
  - name: final
    when: end_of_run
    items:
      - {id: comment, text: "Anything else?", type: text}
"""


def _events(tmp_path, run_id, kind):
    return read_store(tmp_path / "store.sqlite").events(run_id, kind=kind)


def test_prompt_answered_by_the_operator(start, tmp_path):
    box = Box()

    def answer(d):
        if d["type"] == "event" and d["kind"] == "prompt":
            assert [p["data"]["id"] for p in box["h"].pending()] == [d["data"]["id"]]
            box["h"].answer(d["data"]["id"], "no")

    h = start(method_options="{ask: true}", headless=False, observers=[answer])
    box["h"] = h
    assert h.wait(30) == "done"
    with read_store(tmp_path / "store.sqlite") as r:
        assert [x["data"]["answer"] for x in r.trial_rows(h.run_id)] == ["no"] * 8
        answers = r.events(h.run_id, kind="answer")
    assert {a["data"]["source"] for a in answers} == {"operator"}


def test_prompt_headless_takes_the_default(start, tmp_path):
    h = start(method_options="{ask: true}")
    assert h.wait(30) == "done"
    rows = final_rows(tmp_path / "store.sqlite", h.run_id)
    assert [x["data"]["answer"] for x in rows] == ["yes"] * 8


def test_operator_verdicts_decide_success(start, tmp_path):
    box = Box()

    def judge(d):
        if d["type"] == "event" and d["kind"] == "verdict-needed":
            box["h"].verdict(d["data"]["index"], d["data"]["index"] % 3 == 0)

    h = start(success="operator", headless=False, observers=[judge])
    box["h"] = h
    assert h.wait(30) == "done"
    rows = final_rows(tmp_path / "store.sqlite", h.run_id)
    assert [r["success"] for r in rows] == [i % 3 == 0 for i in range(8)]


def test_headless_verdicts_are_undecided_and_late_verdicts_update_the_store(start, tmp_path):
    box = Box()

    def late(d):
        if d["type"] == "trial-stop" and d["index"] == 2:
            box["h"].verdict(0, True)

    h = start(success="operator", observers=[late])
    box["h"] = h
    assert h.wait(30) == "done"
    rows = final_rows(tmp_path / "store.sqlite", h.run_id)
    assert rows[0]["success"] is True and all(r["success"] is None for r in rows[1:])
    assert [e["index"] for e in _events(tmp_path, h.run_id, "verdict") if e["data"].get("late")] == [0]


def test_virtual_participants_answer_questionnaires_once_each(start, tmp_path):
    h = start(extra=QUESTIONNAIRES)
    assert h.wait(30) == "done"
    ev = _events(tmp_path, h.run_id, "questionnaire-answer")
    keys = [e["data"]["key"] for e in ev]
    assert sorted(keys) == sorted(["pref:P01:train", "effort:P01:", "pref:P02:train", "effort:P02:",
                                   "final:P01:", "final:P02:"])
    assert all(e["data"]["answered"] and e["data"]["source"] == "virtual" and not e["data"]["problems"] for e in ev)
    effort = [e["data"]["answers"]["effort"] for e in ev if e["data"]["questionnaire"] == "effort"]
    assert all(1 <= x <= 7 for x in effort)
    # end_of_participant comes after that participant's last trial: P01's before P02's first trial
    with read_store(tmp_path / "store.sqlite") as r:
        all_ev = r.events(h.run_id)
    order = [(e["kind"], e["index"]) for e in all_ev if e["kind"] in ("questionnaire-answer", "state")]
    first_p02 = next(i for i, (k, idx) in enumerate(order) if k == "state" and idx == 4)
    assert sum(1 for k, _ in order[:first_p02] if k == "questionnaire-answer") == 2


def test_human_questionnaire_answered_by_operator_or_left_unanswered(start, tmp_path):
    box = Box()

    def fill(d):
        if d["type"] == "event" and d["kind"] == "questionnaire":
            items = {i["id"]: i for i in d["data"]["items"]}
            ans = {k: (3 if v["type"] == "likert" else v["choices"][0] if v["choices"] else "ok")
                   for k, v in items.items()}
            box["h"].answer(d["data"]["id"], ans)

    h = start(extra=QUESTIONNAIRES, kind="human", headless=False, observers=[fill])
    box["h"] = h
    assert h.wait(30) == "done"
    ev = _events(tmp_path, h.run_id, "questionnaire-answer")
    assert len(ev) == 6 and all(e["data"]["source"] == "operator" and e["data"]["answered"] for e in ev)
    h2 = start(extra=QUESTIONNAIRES, kind="human", store=tmp_path / "b.sqlite")
    assert h2.wait(30) == "done"
    ev2 = read_store(tmp_path / "b.sqlite").events(h2.run_id, kind="questionnaire-answer")
    assert len(ev2) == 6 and not any(e["data"]["answered"] for e in ev2)


GATED = """  - name: train
    repetitions: 1
    gate: {until: successes_in_row, k: 2, max_trials: 10}"""


def test_successes_in_row_gate_skips_the_rest_of_the_phase(start, tmp_path):
    h = start(phases=GATED)
    assert h.wait(30) == "done"
    with read_store(tmp_path / "store.sqlite") as r:
        rows = [x for x in r.trial_rows(h.run_id) if x["final"]]
        sched = r.run(h.run_id)["schedule"]
    required = sum(1 for s in sched if s["participant"] == "P01" and not s["optional"])
    for pid in ("P01", "P02"):
        mine = [x for x in rows if x["participant"] == pid]
        done = [x["success"] for x in mine if x["status"] == "done"]
        skipped = [x for x in mine if x["status"] == "skipped"]
        assert len(done) + len(skipped) == 10
        # the gate opens at the first point (≥ the required trials) with two successes in a row
        opened = next((n for n in range(max(required, 2), 11) if done[n - 2:n] == [True, True]), 10)
        assert len(done) == opened
        assert all(x["optional"] for x in skipped)


def test_operator_ready_gate(start, tmp_path):
    phases = """  - name: train
    repetitions: 1
    gate: {until: operator_ready, max_trials: 6}"""
    box = Box()
    done = []

    def ready_after_three(d):
        if d["type"] == "trial-stop" and d["status"] == "done":
            done.append(d["index"])
            if len([i for i in done if (i < 6) == (d["index"] < 6)]) == 3:
                box["h"].ready()

    h = start(phases=phases, headless=False, observers=[ready_after_three])
    box["h"] = h
    assert h.wait(30) == "done"
    rows = final_rows(tmp_path / "store.sqlite", h.run_id)
    assert [r["status"] for r in rows] == ["done"] * 3 + ["skipped"] * 3 + ["done"] * 3 + ["skipped"] * 3
    # headless: ready as soon as the minimum is done
    h2 = start(phases=phases, store=tmp_path / "b.sqlite")
    h2.wait(30)
    rows2 = final_rows(tmp_path / "b.sqlite", h2.run_id)
    n_req = sum(1 for r in rows2 if not r["optional"])
    assert [r["status"] for r in rows2].count("done") == n_req


def test_a_verdict_after_the_run_ended_still_reaches_the_store(start, tmp_path):
    h = start(success="operator")
    assert h.wait(30) == "done"
    h.verdict(3, False)
    rows = final_rows(tmp_path / "store.sqlite", h.run_id)
    assert rows[3]["success"] is False and rows[2]["success"] is None


def test_emergency_stop_while_waiting_for_a_verdict_pauses_not_fails(start, tmp_path):
    import threading

    box = Box()

    def obs(d):
        if d["type"] == "event" and d["kind"] == "verdict-needed":
            if d["data"]["index"] == 1:
                threading.Thread(target=box["h"].emergency_stop).start()
            else:
                box["h"].verdict(d["data"]["index"], True)
        if d["type"] == "event" and d["kind"] == "pause":
            threading.Thread(target=box["h"].resume).start()

    h = start(success="operator", headless=False, observers=[obs])
    box["h"] = h
    assert h.wait(30) == "done"
    rows = final_rows(tmp_path / "store.sqlite", h.run_id)
    assert [r["success"] for r in rows] == [True, None] + [True] * 6


def test_virtual_participants_without_an_answerer_leave_questionnaires_unanswered(pm, start, tmp_path):
    orig = fakes_engine.FakeMethod.answer_questionnaire
    del fakes_engine.FakeMethod.answer_questionnaire
    try:
        h = start(extra=QUESTIONNAIRES, headless=False)  # an operator is there, but not asked for a virtual one
        assert h.wait(30) == "done"
    finally:
        fakes_engine.FakeMethod.answer_questionnaire = orig
    ev = _events(tmp_path, h.run_id, "questionnaire-answer")
    assert len(ev) == 6 and not any(e["data"]["answered"] for e in ev)
    assert not _events(tmp_path, h.run_id, "questionnaire")
