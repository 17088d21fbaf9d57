"""The on-demand schedule (softlab.protocol.trials) gives exactly the trials a full list expansion gave.

``_reference`` is the list-building expansion softlab used before schedules
were computed on demand: every trial a TrialSpec with its own dicts, seeds
for all trials at once. The new sequences must agree with it trial by trial
(order, index, seeds, levels, codes, flags) for every bundled protocol, the
test designs of the property tests, and a 960 000-trial design whose
Schedule must stay far smaller than the list.
"""

from __future__ import annotations

import json
import tracemalloc
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings

from softlab.api import TrialSpec
from softlab.protocol.checks import design_problems, phase_levels
from softlab.protocol.schedule import _phase_trials, assign, auto_codes, expand
from softlab.protocol.schema import Protocol
from softlab.protocol.seeds import trial_seeds
from softlab.protocol.trials import ListTrials, TrialTable

from tests.protocol.test_schedule_properties import designs

ROOT = Path(__file__).resolve().parents[2]
BUNDLED = sorted((ROOT / "protocols").rglob("*.yaml"))


def _reference(protocol: Protocol, seed: int | None = None) -> list[TrialSpec]:
    """The old expansion: a list of every TrialSpec (kept here as the specification)."""
    seed = protocol.seed if seed is None else int(seed)
    assignments = assign(protocol, seed)
    codes: dict[str, dict[str, str]] = {}
    if protocol.blinding is not None:
        for j, v in enumerate(protocol.blinding.variables):
            levels = protocol.variables[v].levels
            if protocol.blinding.codes == "auto":
                codes[v] = auto_codes(levels, seed, j)
            else:
                codes[v] = {str(lv): protocol.blinding.codes[str(lv)] for lv in levels}
    var_order = list(protocol.variables)
    rows: list[tuple] = []
    for a in assignments:
        for i, phase in enumerate(protocol.phases):
            crossed, used = phase_levels(protocol, i)
            fixed = {v: used[v][0] for v in used if v not in crossed}
            for cell, rep, optional in _phase_trials(protocol, i, a, seed):
                merged = {**a.between, **fixed, **cell}
                levels = {v: merged[v] for v in var_order if v in merged}
                tcodes = {v: codes[v][str(levels[v])] for v in codes if v in levels}
                rows.append((phase.name, a, levels, tcodes, rep, optional))
    seeds = trial_seeds(seed, [r[1].index for r in rows], range(len(rows)))
    return [
        TrialSpec(index=idx, phase=name, participant=a.participant, levels=levels, codes=tcodes, seed=sd,
                  repetition=rep, optional=optional, participant_index=a.index)
        for idx, ((name, a, levels, tcodes, rep, optional), sd) in enumerate(zip(rows, seeds))
    ]


def _reference_counts(trials: list[TrialSpec], participants: int) -> dict:
    phases: dict[str, dict] = {}
    for t in trials:
        ph = phases.setdefault(t.phase, {"trials": 0, "optional": 0, "cells": {}})
        ph["trials"] += 1
        ph["optional"] += int(t.optional)
        cell = ph["cells"].setdefault(t.cell, {"trials": 0, "optional": 0})
        cell["trials"] += 1
        cell["optional"] += int(t.optional)
    optional = sum(1 for t in trials if t.optional)
    return {"trials": len(trials), "required": len(trials) - optional, "optional": optional,
            "participants": participants, "phases": phases}


def _dicts(trials) -> list[str]:
    # json with key order kept: equal dicts in a different key order would print differently in a plan
    return [json.dumps(t.to_dict()) for t in trials]


def _agrees(protocol: Protocol, seed: int | None = None) -> None:
    ref = _reference(protocol, seed)
    s = expand(protocol, seed)
    assert len(s.trials) == len(ref)
    assert _dicts(s.trials) == _dicts(ref)  # iteration
    assert [type(t.seed) for t in s.trials] == [int] * len(ref)
    # indexing, from the end and out of order (each lookup may expand a block the cache dropped)
    for pos in list(range(len(ref) - 1, -1, -max(1, len(ref) // 37))) + [0, len(ref) // 2]:
        if 0 <= pos < len(ref):
            assert s.trials[pos].to_dict() == ref[pos].to_dict()
            assert s.trials[pos - len(ref)].to_dict() == ref[pos].to_dict()
            assert s.trials.by_index(pos).to_dict() == ref[pos].to_dict()
    assert _dicts(s.trials[1:7:2]) == _dicts(ref[1:7:2])
    assert list(s.trials.dicts()) == [t.to_dict() for t in ref]
    assert s.counts() == _reference_counts(ref, len(s.participants))
    assert json.dumps(s.counts()) == json.dumps(_reference_counts(ref, len(s.participants)))  # same order
    in_phase, of_participant = {}, {}
    for t in ref:
        in_phase[(t.participant, t.phase)] = t.index
        of_participant[t.participant] = t.index
    assert s.trials.lasts() == (in_phase, of_participant)
    assert s.trials == ref


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.name)
def test_bundled_protocols_expand_as_the_list_did(path):
    from softlab.protocol.loader import load_protocol

    loaded = load_protocol(path)
    _agrees(loaded.protocol)
    _agrees(loaded.protocol, seed=2**63 - 1)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(designs())
def test_random_designs_expand_as_the_list_did(proto):
    assume(not design_problems(proto))
    _agrees(proto)


def test_a_trial_handed_out_is_its_own():
    proto = Protocol.model_validate({"format": 1, "name": "p", "rig": {"devices": {}}, "method": {"plugin": "m"},
                                     "variables": {"m": {"levels": ["EP", "SP"]}}, "participants": {"count": 2},
                                     "phases": [{"name": "t", "repetitions": 3}],
                                     "blinding": {"variables": ["m"]}})
    s = expand(proto)
    t = s.trials[0]
    t.levels["m"] = "changed"
    t.codes["m"] = "Z"
    assert s.trials[0].levels["m"] == "EP" and s.trials[0].codes["m"] != "Z"
    assert s.trials[2].levels["m"] == "EP"  # the same cell, another repetition
    import copy
    import pickle

    assert pickle.loads(pickle.dumps(s)) == s == copy.deepcopy(s)  # a campaign may ship a schedule elsewhere
    with pytest.raises(IndexError):
        s.trials[len(s.trials)]


def _big() -> Protocol:
    return Protocol.model_validate({
        "format": 1, "name": "big", "rig": {"devices": {}}, "method": {"plugin": "m"},
        "variables": {"posture": {"levels": ["fingerpen", "freefinger"]}, "size": {"levels": ["a", "b", "c", "d"]},
                      "speed": {"levels": ["s1", "s2"]}},
        "participants": {"count": 1000},
        "phases": [{"name": "test", "cross": ["posture", "size", "speed"], "repetitions": 60, "order": "random"}],
        "blinding": {"variables": ["posture"]},
    })


def test_960k_trial_schedule_is_small_and_exact():
    proto = _big()
    tracemalloc.start()
    try:
        s = expand(proto)
        n = len(s.trials)
        last = s.trials[n - 1]
        size, _peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert n == 960_000
    # a list of 960 000 TrialSpecs with their dicts is well over a gigabyte; the schedule is a few blocks
    assert size < 20 * 2**20
    # the last trial as the reference expansion computes it for that index: participant 999's block
    a = s.assignments[999]
    rows = _phase_trials(proto, 0, a, s.seed)
    cell, rep, optional = rows[-1]
    levels = {v: cell[v] for v in proto.variables}
    assert last.to_dict() == {
        "index": n - 1, "phase": "test", "participant": a.participant, "levels": levels,
        "codes": {"posture": s.codes["posture"][levels["posture"]]},
        "seed": trial_seeds(s.seed, [999], [n - 1])[0], "repetition": rep, "optional": optional,
        "participant_index": 999,
    }
    from softlab.protocol.seeds import trial_seed

    assert last.seed == trial_seed(s.seed, 999, n - 1)  # numpy's own SeedSequence
    assert s.counts()["phases"]["test"]["cells"][last.cell] == {"trials": 60 * 1000, "optional": 0}


def test_trial_table_keeps_rows_compactly_and_exactly():
    proto = _big().model_copy(update={"participants": _big().participants.model_copy(update={"count": 20})})
    ref = _reference(proto)
    rows = [(t.index, t.phase, t.participant, t.participant_index, t.repetition, t.optional, t.seed,
             json.dumps(t.levels, sort_keys=True), json.dumps(t.codes, sort_keys=True)) for t in ref]
    table = TrialTable.from_rows(iter(rows), decode=json.loads)
    assert [t.to_dict() for t in table] == [{**t.to_dict(), "levels": dict(sorted(t.levels.items()))}
                                            for t in ref]
    assert table.by_index(len(ref) - 1) == table[-1]
    gappy = TrialTable.from_rows(iter(rows[:5] + rows[6:]), decode=json.loads)
    assert gappy.by_index(6).index == 6
    with pytest.raises(KeyError):
        gappy.by_index(5)
    assert len(table._cells) == 16  # one entry per distinct cell, not per trial
    assert table.nbytes() <= 14 * len(ref)  # index and participant index implied, narrow columns
    assert ListTrials(ref).by_index(7) is ref[7]
    # a participant index that is not one per participant, and values past a narrow column's range
    odd = [(i, "p", "P1", i % 3, 1000 * i, False, 2**62 + i, json.dumps({"v": i}), "{}") for i in range(300)]
    t = TrialTable.from_rows(iter(odd), decode=json.loads)
    assert [(x.participant_index, x.repetition, x.seed, x.levels) for x in t] == [
        (i % 3, 1000 * i, 2**62 + i, {"v": i}) for i in range(300)]
    assert t.cell_summary()[299] == {"phase": "p", "levels": {"v": 299}, "codes": {}, "trials": 1, "optional": 0}


def _reference_plan_text(loaded, schedule, participant=None) -> str:
    """The table part of the old plan_text: widths from a list of every shown trial."""
    from softlab.cli.plan import WIDTH, _cut

    trials = [t for t in schedule.trials if participant is None or t.participant == participant]
    lines = []
    w_idx = max(3, len(str(len(trials) - 1)) if trials else 3)
    w_pid = max([len("participant")] + [len(t.participant) for t in trials])
    w_phase = min(16, max([5] + [len(t.phase) for t in trials]))
    has_codes = any(t.codes for t in trials)
    w_code = min(14, max([5] + [len(",".join(t.codes.values())) for t in trials])) if has_codes else 0
    fixed = w_idx + w_pid + w_phase + 3 + 3 + 16 + (w_code + 1 if has_codes else 0) + 6
    w_lv = max(10, WIDTH - fixed)
    head = (f"{'#':>{w_idx}} {'participant':<{w_pid}} {'phase':<{w_phase}} {'rep':>3} "
            f"{'levels':<{w_lv}} " + (f"{'codes':<{w_code}} " if has_codes else "") + f"{'opt':<3} seed")
    lines.append(head.rstrip())
    lines.append("-" * min(WIDTH, len(head)))
    for t in trials:
        levels = " ".join(f"{k}={v}" for k, v in t.levels.items())
        codes = ",".join(f"{v}" for v in t.codes.values())
        lines.append(f"{t.index:>{w_idx}} {t.participant:<{w_pid}} {_cut(t.phase, w_phase):<{w_phase}} "
                     f"{t.repetition:>3} {_cut(levels, w_lv):<{w_lv}} "
                     + (f"{_cut(codes, w_code):<{w_code}} " if has_codes else "")
                     + f"{'opt' if t.optional else '':<3} {t.seed:016x}")
    return "\n".join(lines)


BETWEEN_BLINDED = {
    "format": 1, "name": "bb", "rig": {"devices": {}}, "method": {"plugin": "m"},
    "variables": {"grp": {"levels": ["g_long_name", "h"], "between": True},
                  "m": {"levels": ["EP", "SP", "XP"]}},
    "participants": {"count": 12},
    "phases": [{"name": "train", "repetitions": 1, "gate": {"until": "successes_in_row", "k": 2, "max_trials": 7}},
               {"name": "a_rather_long_phase_name", "repetitions": 2, "order": "random"}],
    "blinding": {"variables": ["grp", "m"]},
    "counterbalance": {"variable": "m", "scheme": "latin_square"},
}


@pytest.mark.parametrize("which", [p.name for p in BUNDLED] + ["between_blinded"])
def test_plan_streams_what_the_list_printed(which):
    from types import SimpleNamespace

    from softlab.cli.plan import plan_document, plan_json, plan_text
    from softlab.protocol.loader import load_protocol

    if which == "between_blinded":
        proto = Protocol.model_validate(BETWEEN_BLINDED)
        loaded = SimpleNamespace(protocol=proto, path=None, sha256="x", backend="sim")
    else:
        loaded = load_protocol(next(p for p in BUNDLED if p.name == which))
        proto = loaded.protocol
    s = expand(proto)
    whole = json.dumps(plan_document(loaded, s), indent=2, sort_keys=True)
    assert "".join(plan_json(loaded, s, chunk=3)) == whole
    assert json.loads(whole)["trials"] == [t.to_dict() for t in _reference(proto)]
    for participant in [None] + s.participants[:2] + s.participants[-1:]:
        text = plan_text(loaded, s, participant).split("\n")
        table = _reference_plan_text(loaded, s, participant).split("\n")
        assert text[1:1 + len(table)] == table
