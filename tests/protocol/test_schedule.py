"""Schedule expansion: counterbalancing, between-subject assignment, blinding, gates, seeded order."""

import itertools
from collections import Counter

import numpy as np
import pytest

from softlab.errors import ProtocolError
from softlab.protocol.checks import design_problems
from softlab.protocol.schedule import (
    auto_codes,
    expand,
    gate_satisfied,
    level_order,
    trial_seed,
    williams_rows,
)
from softlab.protocol.schema import Gate, Protocol


def make(**over) -> Protocol:
    doc = {
        "format": 1,
        "name": "p",
        "rig": {"devices": {}},
        "method": {"plugin": "m"},
        "variables": {"method": {"levels": ["EP", "SP"]}},
        "participants": {"count": 4},
        "phases": [{"name": "test", "repetitions": 1}],
    }
    doc.update(over)
    return Protocol.model_validate(doc)


def seq(schedule, participant=None, phase=None, var="method"):
    return [t.levels[var] for t in schedule.trials
            if (participant is None or t.participant == participant) and (phase is None or t.phase == phase)]


# -- Williams designs -----------------------------------------------------------

@pytest.mark.parametrize("n", range(1, 10))
def test_williams_rows_are_balanced(n):
    """Williams (1949): every level once per position per square; adjacent ordered pairs balanced."""
    rows = williams_rows(n)
    assert len(rows) == (n if n % 2 == 0 or n == 1 else 2 * n)
    for row in rows:
        assert sorted(row) == list(range(n))
    for pos in range(n):
        assert Counter(r[pos] for r in rows) == Counter({lv: len(rows) // n for lv in range(n)})
    pairs = Counter((r[i], r[i + 1]) for r in rows for i in range(n - 1))
    if n > 1:
        assert set(pairs) == {(a, b) for a in range(n) for b in range(n) if a != b}
        assert len(set(pairs.values())) == 1  # every ordered pair equally often


@pytest.mark.parametrize("levels", [2, 3, 4, 5])
def test_latin_square_balanced_for_every_accepted_count(levels):
    """For every participant count the validator accepts, positions and adjacent pairs are balanced."""
    names = [f"L{i}" for i in range(levels)]
    rows = len(williams_rows(levels))
    accepted = []
    for n in range(1, 31):
        proto = make(variables={"method": {"levels": names}}, participants={"count": n},
                     counterbalance={"variable": "method", "scheme": "latin_square"})
        if design_problems(proto):
            continue
        accepted.append(n)
        orders = [a.order for a in expand(proto).assignments]
        for pos in range(levels):
            counts = Counter(o[pos] for o in orders)
            assert set(counts) == set(names) and len(set(counts.values())) == 1, (n, pos, counts)
        pairs = Counter((o[i], o[i + 1]) for o in orders for i in range(levels - 1))
        assert len(pairs) == levels * (levels - 1) and len(set(pairs.values())) == 1, (n, pairs)
    assert accepted == [n for n in range(1, 31) if n % rows == 0]


def test_latin_square_balanced_within_each_between_group():
    proto = make(variables={"method": {"levels": ["A", "B", "C"]},
                            "age": {"levels": ["young", "old"], "between": True}},
                 participants={"count": 12}, counterbalance={"variable": "method", "scheme": "latin_square"})
    assert not design_problems(proto)
    s = expand(proto)
    for group in ("young", "old"):
        orders = [tuple(a.order) for a in s.assignments if a.between["age"] == group]
        assert sorted(orders) == sorted(tuple("ABC"[i] for i in r) for r in williams_rows(3))
    bad = make(variables={"method": {"levels": ["A", "B", "C"]},
                          "age": {"levels": ["young", "old"], "between": True}},
               participants={"count": 6}, counterbalance={"variable": "method", "scheme": "latin_square"})
    msgs = [p.message for p in design_problems(bad)]
    assert any("multiple of 12" in m for m in msgs), msgs


def test_alternating_counterbalance_rotates_the_start():
    assert [level_order("alternating", 3, k) for k in range(4)] == [[0, 1, 2], [1, 2, 0], [2, 0, 1], [0, 1, 2]]
    s = expand(make(participants={"count": 4}, counterbalance={"variable": "method", "scheme": "alternating"},
                    phases=[{"name": "test", "repetitions": 2, "order": "alternating"}]))
    assert seq(s, "P01") == ["EP", "SP", "EP", "SP"]
    assert seq(s, "P02") == ["SP", "EP", "SP", "EP"]
    assert seq(s, "P03") == ["EP", "SP", "EP", "SP"]


# -- orders ---------------------------------------------------------------------

TWO_VARS = {"method": {"levels": ["EP", "SP"]}, "box": {"levels": ["s", "l"]}}


def cells(s, participant):
    return [(t.levels["method"], t.levels["box"], t.repetition) for t in s.trials if t.participant == participant]


def test_sequential_keeps_declared_order_and_repetitions_together():
    s = expand(make(variables=TWO_VARS, participants={"count": 2},
                    counterbalance={"variable": "method", "scheme": "alternating"},
                    phases=[{"name": "t", "repetitions": 2, "order": "sequential"}]))
    expected = [("EP", "s", 0), ("EP", "s", 1), ("EP", "l", 0), ("EP", "l", 1),
                ("SP", "s", 0), ("SP", "s", 1), ("SP", "l", 0), ("SP", "l", 1)]
    assert cells(s, "P01") == expected
    assert cells(s, "P02") == expected  # sequential ignores the counterbalancing


def test_blocked_follows_the_counterbalancing():
    s = expand(make(variables={"box": TWO_VARS["box"], "method": TWO_VARS["method"]}, participants={"count": 2},
                    counterbalance={"variable": "method", "scheme": "alternating"},
                    phases=[{"name": "t", "repetitions": 2, "order": "blocked"}]))
    assert cells(s, "P02") == [("SP", "s", 0), ("SP", "s", 1), ("SP", "l", 0), ("SP", "l", 1),
                               ("EP", "s", 0), ("EP", "s", 1), ("EP", "l", 0), ("EP", "l", 1)]


def test_alternating_is_round_robin_with_the_counterbalanced_variable_fastest():
    s = expand(make(variables=TWO_VARS, participants={"count": 2},
                    counterbalance={"variable": "method", "scheme": "alternating"},
                    phases=[{"name": "t", "repetitions": 2, "order": "alternating"}]))
    assert cells(s, "P02") == [("SP", "s", 0), ("EP", "s", 0), ("SP", "l", 0), ("EP", "l", 0),
                               ("SP", "s", 1), ("EP", "s", 1), ("SP", "l", 1), ("EP", "l", 1)]


def test_random_order_is_seeded_per_participant():
    proto = make(variables=TWO_VARS, participants={"count": 3},
                 phases=[{"name": "t", "repetitions": 3, "order": "random"}])
    a, b, c = expand(proto, seed=1), expand(proto, seed=1), expand(proto, seed=2)
    assert [t.to_dict() for t in a.trials] == [t.to_dict() for t in b.trials]
    assert cells(a, "P01") != cells(c, "P01")
    assert cells(a, "P01") != cells(a, "P02")  # each participant has their own shuffle
    for pid in ("P01", "P02", "P03"):
        got = Counter((m, bx) for m, bx, _ in cells(a, pid))
        assert got == Counter({k: 3 for k in itertools.product(["EP", "SP"], ["s", "l"])})


def test_participant_loop_is_outermost_and_indices_run_in_order():
    s = expand(make(participants={"count": 3}, phases=[{"name": "a"}, {"name": "b", "repetitions": 2}]))
    assert [t.index for t in s.trials] == list(range(len(s.trials)))
    assert [t.participant for t in s.trials] == ["P01"] * 6 + ["P02"] * 6 + ["P03"] * 6
    assert [t.phase for t in s.trials[:6]] == ["a", "a", "b", "b", "b", "b"]


def test_fixed_levels_of_non_crossed_variables_are_in_every_trial():
    s = expand(make(variables=TWO_VARS, phases=[{"name": "t", "cross": ["method"], "levels": {"box": ["l"]}}]))
    assert {t.levels["box"] for t in s.trials} == {"l"}
    assert len(s.trials) == 4 * 2


def test_trial_seeds_come_from_seed_sequence():
    """Reference: numpy SeedSequence((run seed, participant index, trial index)), two 32-bit words."""
    s = expand(make(participants={"count": 2}), seed=99)
    for t in s.trials:
        hi, lo = np.random.SeedSequence([99, t.participant_index, t.index]).generate_state(2, np.uint32)
        assert t.seed == ((int(hi) << 32) | int(lo)) & (2**63 - 1)
        assert t.seed == trial_seed(99, t.participant_index, t.index)
    assert len({t.seed for t in s.trials}) == len(s.trials)
    assert expand(make(participants={"count": 2})).trials[0].seed != s.trials[0].seed


# -- between-subject ------------------------------------------------------------

def test_between_groups_are_balanced_and_seeded():
    proto = make(variables={"method": {"levels": ["EP", "SP"]},
                            "group": {"levels": ["a", "b", "c"], "between": True}},
                 participants={"count": 10})
    s1, s2 = expand(proto, seed=5), expand(proto, seed=5)
    groups = [a.between["group"] for a in s1.assignments]
    assert groups == [a.between["group"] for a in s2.assignments]
    counts = Counter(groups)
    assert max(counts.values()) - min(counts.values()) <= 1
    assert {t.levels["group"] for t in s1.trials if t.participant == "P01"} == {groups[0]}
    differs = any([a.between["group"] for a in expand(proto, seed=k).assignments] != groups for k in range(6, 12))
    assert differs


# -- blinding -------------------------------------------------------------------

def test_auto_codes_are_distinct_seeded_and_never_level_names():
    levels = ["A", "B", "EP", "SP", "X"]
    for seed in range(30):
        codes = auto_codes(levels, seed, 0)
        assert len(set(codes.values())) == len(levels)
        assert not set(codes.values()) & {"A", "B", "EP", "SP", "X", "E", "S"}
        assert codes == auto_codes(levels, seed, 0)
    assert len({tuple(auto_codes(levels, s, 0).values()) for s in range(10)}) > 1
    many = [f"L{i}" for i in range(40)]
    assert len(set(auto_codes(many, 0, 0).values())) == 40


def test_trials_carry_the_codes_of_blinded_variables():
    s = expand(make(blinding={"variables": ["method"], "codes": {"EP": "K", "SP": "Q"}}))
    assert s.codes == {"method": {"EP": "K", "SP": "Q"}}
    assert all(t.codes == {"method": {"EP": "K", "SP": "Q"}[t.levels["method"]]} for t in s.trials)
    auto = expand(make(blinding={"variables": ["method"]}), seed=3)
    assert set(auto.codes["method"]) == {"EP", "SP"}


def test_auto_codes_are_drawn_when_first_read_and_are_the_eager_draw(monkeypatch):
    """Counting trials draws no code (``softlab validate`` needs none); reading gives auto_codes' own draw."""
    from softlab.protocol import schedule as sched

    calls = []
    real = sched.auto_codes
    monkeypatch.setattr(sched, "auto_codes", lambda *a: calls.append(a) or real(*a))
    s = expand(make(blinding={"variables": ["method"]}), seed=11)
    assert len(s.trials) > 0 and list(s.codes) == ["method"] and "method" in s.codes and not calls
    assert s.codes["method"] == real(["EP", "SP"], 11, 0)
    assert s.trials[0].codes == {"method": real(["EP", "SP"], 11, 0)[s.trials[0].levels["method"]]}
    assert len(calls) == 1  # drawn once, then kept
    assert s.codes == {"method": real(["EP", "SP"], 11, 0)} and dict(s.codes) == s.codes
    with pytest.raises(KeyError):
        s.codes["speed"]


# -- gates ----------------------------------------------------------------------

@pytest.mark.parametrize("gate, outcomes, ready, expected", [
    (dict(until="operator_ready", max_trials=5), [], True, True),
    (dict(until="operator_ready", max_trials=5), [True], False, False),
    (dict(until="operator_ready", max_trials=5, min_trials=2), [True], True, False),
    (dict(until="operator_ready", max_trials=5, min_trials=2), [False, False], True, True),
    (dict(until="successes_in_row", k=3, max_trials=9), [True, True, True], False, True),
    (dict(until="successes_in_row", k=3, max_trials=9), [True, False, True, True], True, False),
    (dict(until="successes_in_row", k=3, max_trials=9), [False, True, True, True], False, True),
    (dict(until="successes_in_row", k=2, max_trials=9), [True, None, True], False, False),
    (dict(until="successes_in_row", k=2, max_trials=9, min_trials=4), [True, True, True], False, False),
    (dict(until="successes_in_row", k=1, max_trials=9), [], False, False),
])
def test_gate_satisfied(gate, outcomes, ready, expected):
    assert gate_satisfied(Gate(**gate), outcomes, ready) is expected


def test_gated_phase_lists_max_trials_with_optional_beyond_the_minimum():
    s = expand(make(participants={"count": 2}, phases=[
        {"name": "train", "repetitions": 1, "order": "alternating",
         "gate": {"until": "successes_in_row", "k": 2, "max_trials": 5}},
        {"name": "gated_min", "repetitions": 1, "gate": {"until": "operator_ready", "min_trials": 1,
                                                         "max_trials": 4}},
    ]))
    p1 = [t for t in s.trials if t.participant == "P01"]
    train = [t for t in p1 if t.phase == "train"]
    assert [t.levels["method"] for t in train] == ["EP", "SP", "EP", "SP", "EP"]
    assert [t.optional for t in train] == [False, False, True, True, True]  # one round required
    assert [t.repetition for t in train] == [0, 0, 1, 1, 2]
    gated = [t for t in p1 if t.phase == "gated_min"]
    assert [t.optional for t in gated] == [False, True, True, True]
    c = s.counts()
    assert c["trials"] == 18 and c["optional"] == 12 and c["required"] == 6
    assert c["phases"]["train"]["cells"]["method=EP"] == {"trials": 6, "optional": 4}


def test_expand_refuses_a_bad_design():
    with pytest.raises(ProtocolError) as exc:
        expand(make(phases=[{"name": "t", "cross": ["nope"]}]))
    assert exc.value.problems[0].where.path == ("phases", 0, "cross", 0)


@pytest.mark.parametrize("run_seed", [0, 1, 2**32 - 1, 2**32, 2**47 + 3, 2**63 - 1])
def test_batch_seeds_equal_numpy_seed_sequence(run_seed):
    """Reference: numpy.random.SeedSequence, one call per trial."""
    from softlab.protocol.seeds import trial_seeds

    rng = np.random.default_rng(run_seed % 1000)
    p = list(rng.integers(0, 10_000, 200)) + [0, 2**32 - 1]
    t = list(rng.integers(0, 10**7, 200)) + [0, 2**32 - 1]
    expected = []
    for a, b in zip(p, t):
        hi, lo = np.random.SeedSequence([run_seed, int(a), int(b)]).generate_state(2, np.uint32)
        expected.append(((int(hi) << 32) | int(lo)) & (2**63 - 1))
    assert trial_seeds(run_seed, p, t) == expected


def test_thesis_pick_and_place_design():
    """The thesis §4.4: 10 participants; training 2 EP + 2 SP trials alternately, then one test
    trial per method; half of the participants started with EP."""
    s = expand(make(variables={"controller": {"levels": ["ep", "sp"]}}, participants={"count": 10},
                    counterbalance={"variable": "controller", "scheme": "alternating"},
                    phases=[{"name": "training", "repetitions": 2, "order": "alternating"},
                            {"name": "test", "repetitions": 1, "order": "alternating"}]))
    assert len(s.trials) == 10 * 6
    firsts = []
    for pid in s.participants:
        train = seq(s, pid, "training", "controller")
        test = seq(s, pid, "test", "controller")
        assert train[0] != train[1] and train[:2] == train[2:]  # alternately
        assert sorted(test) == ["ep", "sp"]
        firsts.append(train[0])
    assert Counter(firsts) == {"ep": 5, "sp": 5}


def test_thesis_fingerpen_pre_training_alternates_postures():
    """The thesis §5.4.2: the triangle and the ellipse are drawn with FingerPen and FreeFinger,
    alternately, three instances per figure and posture."""
    s = expand(make(variables={"posture": {"levels": ["fingerpen", "freefinger"]},
                               "figure": {"levels": ["triangle", "ellipse"]}},
                    participants={"count": 2}, counterbalance={"variable": "posture", "scheme": "alternating"},
                    phases=[{"name": "pre", "cross": ["figure", "posture"], "repetitions": 3,
                             "order": "alternating"}]))
    for pid in s.participants:
        postures = seq(s, pid, "pre", "posture")
        assert all(a != b for a, b in zip(postures, postures[1:]))
        cells_seen = Counter((t.levels["figure"], t.levels["posture"]) for t in s.trials if t.participant == pid)
        assert set(cells_seen.values()) == {3} and len(cells_seen) == 4
    assert seq(s, "P01", "pre", "posture")[0] != seq(s, "P02", "pre", "posture")[0]
