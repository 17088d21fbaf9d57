"""Questionnaire answers summarised as percentages of participants per choice, per item.

Generic over the protocol's questionnaire items (categorical, Likert, bipolar;
free-text items are counted, not tabulated). Answers come from the run's
``questionnaire-answer`` events, one per participant and administration.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping


def _field(item: Any, name: str) -> Any:
    return item.get(name) if isinstance(item, Mapping) else getattr(item, name, None)


def item_percentages(answers: Iterable[Mapping[str, Any]], items: Iterable[Any]) -> dict[str, dict[str, float]]:
    """Percent of answer rows per choice (categorical) or scale point 1..points (Likert, bipolar), per item id.

    The denominator is every row, so unanswered items lower every share and
    the percentages of an item sum to the share who answered it.
    """
    rows = list(answers)
    n = len(rows)
    out: dict[str, dict[str, float]] = {}
    for item in items:
        kind = _field(item, "type")
        if kind == "categorical":
            keys = [str(c) for c in _field(item, "choices") or []]
        elif kind in ("likert", "bipolar"):
            keys = [str(k) for k in range(1, int(_field(item, "points")) + 1)]
        else:
            continue
        counts = dict.fromkeys(keys, 0)
        iid = _field(item, "id")
        for row in rows:
            value = row.get(iid)
            if value is not None and str(value) in counts:
                counts[str(value)] += 1
        out[iid] = {k: (100.0 * c / n if n else float("nan")) for k, c in counts.items()}
    return out


def answer_rows(events: Iterable[Mapping[str, Any]], questionnaire: str) -> list[dict]:
    """One dict (item id -> answer, plus 'participant') per answered administration of a questionnaire."""
    rows = []
    for e in events:
        if e.get("kind") != "questionnaire-answer":
            continue
        data = e.get("data") or {}
        if data.get("questionnaire") == questionnaire and data.get("answers"):
            rows.append({"participant": data.get("participant"), **data["answers"]})
    return rows


def summarize_questionnaires(events: Iterable[Mapping[str, Any]], questionnaires: Iterable[Any]) -> list[dict]:
    """Per questionnaire and item: type, text, n answered, and the percentages of ``item_percentages``."""
    events = list(events)
    out = []
    for q in questionnaires:
        name = _field(q, "name")
        items = list(_field(q, "items") or [])
        rows = answer_rows(events, name)
        pct = item_percentages(rows, items)
        for item in items:
            iid = _field(item, "id")
            out.append({
                "questionnaire": name,
                "item": iid,
                "type": _field(item, "type"),
                "text": _field(item, "text"),
                "n": sum(1 for r in rows if r.get(iid) is not None),
                "percent": pct.get(iid, {}),
            })
    return out
