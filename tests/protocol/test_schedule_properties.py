"""Property tests of expand(): for any design the checks accept, the schedule keeps its promises."""

from collections import Counter
from itertools import product

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from softlab.protocol.checks import design_problems, phase_levels, trials_per_participant
from softlab.protocol.schedule import expand
from softlab.protocol.schema import Protocol


@st.composite
def designs(draw):
    n_within = draw(st.integers(1, 3))
    variables = {f"w{i}": {"levels": [f"w{i}l{j}" for j in range(draw(st.integers(1, 4)))]}
                 for i in range(n_within)}
    if draw(st.booleans()):
        variables["grp"] = {"levels": [f"g{j}" for j in range(draw(st.integers(2, 3)))], "between": True}
    within = [v for v in variables if v != "grp"]
    phases = []
    for k in range(draw(st.integers(1, 3))):
        cross = draw(st.lists(st.sampled_from(within), unique=True, max_size=len(within)))
        levels = {}
        for v in within:
            lv = variables[v]["levels"]
            if v not in cross:
                levels[v] = [draw(st.sampled_from(lv))]
            elif draw(st.booleans()):
                levels[v] = draw(st.lists(st.sampled_from(lv), unique=True, min_size=1, max_size=len(lv)))
        phase = {"name": f"ph{k}", "cross": cross, "levels": levels, "repetitions": draw(st.integers(1, 3)),
                 "order": draw(st.sampled_from(["sequential", "blocked", "alternating", "random"]))}
        if draw(st.booleans()):
            phase["gate"] = {"until": draw(st.sampled_from(["operator_ready", "successes_in_row"])),
                             "max_trials": draw(st.integers(1, 30))}
            if phase["gate"]["until"] == "successes_in_row":
                phase["gate"]["k"] = draw(st.integers(1, 3))
            if draw(st.booleans()):
                phase["gate"]["min_trials"] = draw(st.integers(0, phase["gate"]["max_trials"]))
        phases.append(phase)
    doc = {"format": 1, "name": "prop", "rig": {"devices": {}}, "method": {"plugin": "m"},
           "variables": variables, "participants": {"count": draw(st.integers(1, 12))}, "phases": phases,
           "seed": draw(st.integers(0, 2**63 - 1))}
    if draw(st.booleans()):
        doc["counterbalance"] = {"variable": draw(st.sampled_from(within)),
                                 "scheme": draw(st.sampled_from(["alternating", "latin_square", "none"]))}
    if draw(st.booleans()):
        doc["blinding"] = {"variables": [draw(st.sampled_from(list(variables)))]}
    return Protocol.model_validate(doc)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(designs())
def test_schedule_invariants(proto):
    assume(not design_problems(proto))
    s = expand(proto)
    assert s.trials == expand(proto).trials  # deterministic
    n = len(proto.participants.id_list())
    per = [trials_per_participant(proto, i) for i in range(len(proto.phases))]
    assert len(s.trials) == n * sum(listed for listed, _ in per)
    assert [t.index for t in s.trials] == list(range(len(s.trials)))
    # participants are contiguous, in id order
    order = [t.participant for t in s.trials]
    assert [p for i, p in enumerate(order) if i == 0 or order[i - 1] != p] == s.participants
    for a in s.assignments:
        mine = [t for t in s.trials if t.participant == a.participant]
        assert {tuple(sorted(t.levels)) for t in mine} <= {tuple(sorted(proto.variables))}
        for t in mine:
            assert set(t.levels) == set(proto.variables)
            for v, lv in a.between.items():
                assert t.levels[v] == lv
            for v, code in t.codes.items():
                assert s.codes[v][str(t.levels[v])] == code != str(t.levels[v])
        for i, phase in enumerate(proto.phases):
            rows = [t for t in mine if t.phase == phase.name]
            listed, required = per[i]
            assert len(rows) == listed
            assert [t.optional for t in rows] == [k >= required for k in range(listed)]
            crossed, used = phase_levels(proto, i)
            cells = Counter(tuple(t.levels[v] for v in crossed) for t in rows)
            if phase.gate is None:
                expected = set(product(*[used[v] for v in crossed]))
                assert set(cells) == expected
                assert set(cells.values()) == {phase.repetitions}
            cb = proto.counterbalance
            if phase.order == "blocked" and cb is not None and cb.variable in crossed and phase.gate is None:
                seq = [t.levels[cb.variable] for t in rows]
                blocks = [x for k, x in enumerate(seq) if k == 0 or seq[k - 1] != x]
                wanted = [x for x in a.order if x in set(used[cb.variable])]
                assert blocks == wanted
