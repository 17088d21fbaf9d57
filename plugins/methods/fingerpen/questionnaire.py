"""The FingerPen questionnaire (thesis §5.4.3): items FP1–FP4 and C1–C4, virtual answers, percentage summaries.

Item wordings are the thesis's. FP1–FP4 are categorical; C1–C4 are bipolar
5-point items between the two postures (Fig. 5.8: 1 and 5 are the postures,
2 and 4 intermediate scores, 3 a tie).

Virtual participants answer from what they experienced: their own writer
parameters (``writer.writer_params``) in each posture, before and after the
practice they actually had, plus a seeded perception noise (sd 0.12 in log
units). So the null writer answers the comparison items symmetrically, and
nothing here builds in the thesis's percentages. The mapping (assumptions):

- precision advantage P = ln(noise_FF / noise_FP) at the end of the session;
  practice relief R = ln(noise_FP before practice / noise_FP at the end);
- FP1: "at the beginning" if R > 0.15, else "during all the experiments" if
  FingerPen stayed > 25 % noisier, else "no";
- FP2: "not relevant" without a difficulty; otherwise physical / mental /
  both with probabilities 0.75 / 0.10 / 0.15 (the posture is a physical
  arrangement of the hand; the split is an assumption);
- FP3: very / quite / a little / not useful for R > 0.3 / > 0.1 / > 0 / else;
- FP4: natural if P > 0.05, artificial if P < −0.05, else neutral;
- C1, C2: 5-point score 3 − P/0.1 (1 = FingerPen), clipped; C3 uses
  (P + ln(speed_FP / speed_FF))/2 (precise and fast is pleasing); C4 uses −P
  (the posture with *more* errors).
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping

import numpy as np

#: the items as protocol `questionnaires:` entries (also in protocols/ch5_exp2_precision.yaml)
FP_ITEMS: list[dict] = [
    {"id": "FP1", "text": "I felt difficult to keep the FP configuration", "type": "categorical",
     "choices": ["at the beginning", "during all the experiments", "no"]},
    {"id": "FP2", "text": "The difficulty I felt was especially", "type": "categorical",
     "choices": ["mental", "physical", "both mental and physical", "not relevant"]},
    {"id": "FP3", "text": "The training for FingerPen was", "type": "categorical",
     "choices": ["very useful", "quite useful", "a little useful", "not useful"]},
    {"id": "FP4", "text": "Keeping the hand in the FingerPen configuration was", "type": "categorical",
     "choices": ["natural", "artificial", "neutral"]},
]
C_ITEMS: list[dict] = [
    {"id": "C1", "text": "I believe that I was more precise while using...", "type": "bipolar", "points": 5,
     "anchors": ["FingerPen", "FreeFinger"]},
    {"id": "C2", "text": "I believe I had a greater control of the hand motions while using...",
     "type": "bipolar", "points": 5, "anchors": ["FingerPen", "FreeFinger"]},
    {"id": "C3", "text": "I found more pleasing the experience with...", "type": "bipolar", "points": 5,
     "anchors": ["FingerPen", "FreeFinger"]},
    {"id": "C4", "text": "I believe that the configuration inducing the most errors while tracing was...",
     "type": "bipolar", "points": 5, "anchors": ["FingerPen", "FreeFinger"]},
]

#: the thesis's reported percentages (§5.4.3 text; C items from the discussion, §5.5)
THESIS_PERCENTAGES: dict[str, dict[str, float]] = {
    "FP1": {"at the beginning": 48, "during all the experiments": 4, "no": 48},
    "FP2": {"physical": 36, "not relevant": 64},
    "FP3": {"very useful": 28, "quite useful": 56, "a little useful": 16},
    "FP4": {"natural": 56, "artificial": 36, "neutral": 8},
}


def _item(it: Any) -> dict:
    return it if isinstance(it, Mapping) else it.model_dump()


def _bipolar(advantage: float, points: int) -> int:
    """Score 1 (first anchor much better) .. points (second anchor much better) from a log-advantage."""
    mid = (points + 1) / 2
    # 0.1 in log units (~10 %) per scale step: a difference people notice
    score = mid - advantage / 0.1
    return int(min(points, max(1, round(score))))


def virtual_answers(items: Iterable[Any], state: Any, postures: tuple[str, str], rng: np.random.Generator) -> dict:
    """A virtual participant's answers (item id -> choice or score) from their experienced writing."""
    from softlab_plugins.methods.fingerpen.writer import model_of, writer_params

    model = model_of(state)
    var = model.posture_variable
    a, b = postures
    n_a = state.practice(**{var: a}) if state is not None else 0
    seed = int(getattr(state, "seed", 0) or 0)
    pa0 = writer_params(model, seed, a, 0)
    pa = writer_params(model, seed, a, n_a)
    pb = writer_params(model, seed, b, state.practice(**{var: b}) if state is not None else 0)
    precision = math.log(pb.noise / pa.noise)  # > 0: less noise with the first posture
    relief = math.log(pa0.noise / pa.noise)  # noise reduction that practice brought
    out: dict[str, Any] = {}
    for raw in items:
        it = _item(raw)
        iid, kind = it["id"], it["type"]
        e = float(rng.normal(0.0, 0.12))
        if iid == "FP1":
            worse = math.log(pa.noise / pb.noise)
            choice = ("at the beginning" if relief + e > 0.15 else
                      "during all the experiments" if worse + e > 0.25 else "no")
        elif iid == "FP2":
            had = out.get("FP1", "no") != "no"
            u = rng.random()
            choice = ("not relevant" if not had else
                      "physical" if u < 0.75 else "mental" if u < 0.85 else "both mental and physical")
        elif iid == "FP3":
            r = relief + e
            choice = "very useful" if r > 0.3 else "quite useful" if r > 0.1 else "a little useful" if r > 0.0 else "not useful"
        elif iid == "FP4":
            s = precision + e
            choice = "natural" if s > 0.05 else "artificial" if s < -0.05 else "neutral"
        elif iid in ("C1", "C2"):
            choice = _bipolar(precision + e, int(it.get("points") or 5))
        elif iid == "C3":
            pleasing = 0.5 * precision + 0.5 * math.log(pa.speed / pb.speed)
            choice = _bipolar(pleasing + e, int(it.get("points") or 5))
        elif iid == "C4":
            choice = _bipolar(-(precision + e), int(it.get("points") or 5))
        elif kind == "categorical":
            choice = it["choices"][int(rng.integers(len(it["choices"])))]
        elif kind in ("likert", "bipolar"):
            choice = int(rng.integers(1, int(it["points"]) + 1))
        else:
            choice = ""
        if kind == "categorical" and it.get("choices") and choice not in it["choices"]:
            choice = it["choices"][-1]
        out[iid] = choice
    return out


def summarize_answers(answers: Iterable[Mapping[str, Any]], items: Iterable[Any]) -> dict[str, dict[str, float]]:
    """Percentages of participants per choice (categorical) or score (bipolar, likert), per item.

    The same table `softlab show` prints for any protocol's questionnaires.
    """
    from softlab.analysis.questionnaires import item_percentages

    return item_percentages(answers, [_item(raw) for raw in items])


def answers_from_events(events: Iterable[Mapping[str, Any]], questionnaire: str | None = None) -> list[dict]:
    """The answers recorded in a run's events (kind "questionnaire-answer"), one dict per participant."""
    out = []
    for e in events:
        if e.get("kind") != "questionnaire-answer":
            continue
        data = e.get("data") or {}
        if questionnaire is not None and data.get("questionnaire") != questionnaire:
            continue
        if data.get("answers"):
            out.append({"participant": data.get("participant"), **data["answers"]})
    return out
