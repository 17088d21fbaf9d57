"""Questionnaires: put to each participant at the end of a phase, of their session, or of the run.

Virtual participants answer through the method's optional
``answer_questionnaire(questionnaire, participant) -> dict`` (item id ->
answer), or the questionnaire is recorded unanswered. For human
participants the operator enters the answers through the prompt mechanism
(an event of kind "questionnaire", answered with ``EngineControl.answer(id,
{item: value})``); a headless run, with nobody to answer, records it
unanswered. Every outcome is an event of kind
"questionnaire-answer" whose ``key`` (name:participant:phase) lets a resumed
run skip the ones already given.
"""

from __future__ import annotations

from typing import Any


def check_answers(q: Any, answers: Any) -> list[str]:
    """Problems with answers against the items (unknown ids, choices, scale points)."""
    if answers is None:
        return []
    if not isinstance(answers, dict):
        return [f"answers must be a mapping item id -> answer, got {type(answers).__name__}"]
    items = {it.id: it for it in q.items}
    problems = [f"unknown item '{k}'" for k in answers if k not in items]
    for k, v in answers.items():
        it = items.get(k)
        if it is None or v is None:
            continue
        if it.type == "categorical" and str(v) not in (it.choices or []):
            problems.append(f"{k}: '{v}' is not one of {it.choices}")
        elif it.type in ("likert", "bipolar"):
            try:
                iv = int(v)
            except (TypeError, ValueError):
                problems.append(f"{k}: '{v}' is not a scale point")
                continue
            if not 1 <= iv <= (it.points or 0) or iv != v:
                problems.append(f"{k}: {v} is outside 1..{it.points}")
    return problems


def administer(engine: Any, q: Any, participant: str, phase: str | None, key: str) -> bool:
    """Put one questionnaire; True when its outcome was recorded (False: the run was stopped meanwhile)."""
    pi = engine.schedule.participants.index(participant)
    from softlab.api import TrialSpec

    probe = TrialSpec(index=-1, phase=phase or "", participant=participant, levels={}, codes={}, seed=0,
                      participant_index=pi)
    state = engine.participant_state(probe)
    answers, source, who = None, "none", None
    answerer = getattr(engine.method, "answer_questionnaire", None)
    virtual = engine.protocol.participants.kind == "virtual"
    if virtual and callable(answerer):
        answers, source = answerer(q, state), "virtual"
    elif not virtual and not engine.headless:
        qid = f"questionnaire-{key}"
        from softlab.engine.documents import doc

        d = doc("event", engine.run_id, engine.clock.now(), index=None, attempt=None, kind="questionnaire",
                message=q.name, data={"id": qid, "questionnaire": q.name, "participant": participant, "phase": phase,
                                      "when": q.when, "items": [it.model_dump() for it in q.items]})
        with engine._cv:
            engine._pending[qid] = d
        engine._emit(d)
        from softlab.api import EmergencyStop, TrialAborted

        try:
            answers = engine._wait_for(lambda: (qid in engine._answers, engine._answers.get(qid)))
        except (TrialAborted, EmergencyStop):
            return False  # stopped while waiting: not recorded, so a resumed run asks again
        finally:
            with engine._cv:
                engine._pending.pop(qid, None)
                engine._answers.pop(qid, None)
                who = engine._origins.pop(qid, None)
        source = "operator"
    problems = check_answers(q, answers)
    engine.emit_event(
        "questionnaire-answer", f"{q.name} ({participant}): {'answered' if answers is not None else 'unanswered'}",
        key=key, questionnaire=q.name, participant=participant, phase=phase, when=q.when,
        answers=answers, answered=answers is not None, source=source, problems=problems,
        **({"origin": who} if who else {}),
    )
    return True
