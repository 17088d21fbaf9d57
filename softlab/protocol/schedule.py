"""Schedule expansion: a validated Protocol becomes every trial of the run, ordered and seeded.

:func:`expand` is pure and deterministic (same protocol and seed, same
schedule) and touches no device; ``softlab plan`` prints it and the engine
stores it before the first trial. The semantics are documented in
docs/protocols.md; in short:

- the participant loop is outermost (all of P01's trials, then P02's, ...),
  phases in declared order inside it: a session is one participant's visit;
- between-subject variables: participants are assigned to groups (the
  cross of the between variables' levels) by seeded block randomisation, so
  group sizes differ by at most one;
- counterbalancing orders one within-subject variable's levels per
  participant: ``alternating`` rotates (participant k starts with level
  k mod L), ``latin_square`` uses the rows of a balanced Williams design
  (the doubled square for odd L); k is the participant's rank within their
  between-subject group, so every group is balanced on its own;
- the trials are not listed: ``Schedule.trials`` computes them on demand
  (softlab.protocol.trials), so a schedule's memory is bounded by the design;
- per-trial seeds come from ``numpy.random.SeedSequence((run seed,
  participant index, trial index))``: they depend on nothing else.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Iterator, Sequence

from softlab.api import TrialSpec
from softlab.errors import ProtocolError
from softlab.protocol.checks import design_problems, phase_levels
from softlab.protocol.schema import Gate, Protocol
from softlab.protocol.seeds import trial_seed, trial_seeds  # noqa: F401  (trial_seed: re-exported)

# Stream tags that keep the seeded draws of different purposes independent.
_TAG_BETWEEN = 0x6265
_TAG_CODES = 0x636F
_TAG_ORDER = 0x6F72

LETTERS = "ABCDEFGHIJKLMNOPQRSTUVWXYZ"


def _rng(*words: int):
    import numpy as np

    return np.random.default_rng(np.random.SeedSequence([int(w) for w in words]))


def williams_rows(n: int) -> list[list[int]]:
    """Rows of a balanced Latin square (Williams design) of n levels, as level indices.

    Even n: n rows; each level appears once in every position and each
    ordered pair of adjacent levels once. Odd n: the square and its mirror
    image (2n rows), which balances adjacent pairs (each appears twice).
    """
    if n <= 1:
        return [[0] * n]
    first = [0]
    lo, hi = 1, n - 1
    while len(first) < n:
        first.append(lo)
        lo += 1
        if len(first) < n:
            first.append(hi)
            hi -= 1
    rows = [[(x + r) % n for x in first] for r in range(n)]
    if n % 2:
        rows += [list(reversed(row)) for row in rows]
    return rows


def level_order(scheme: str, n_levels: int, k: int) -> list[int]:
    """Level indices in the order participant rank `k` meets them under a counterbalancing scheme."""
    if scheme == "none" or n_levels <= 1:
        return list(range(n_levels))
    if scheme == "alternating":
        return [(k + i) % n_levels for i in range(n_levels)]
    rows = williams_rows(n_levels)
    return rows[k % len(rows)]


def auto_codes(levels: list, seed: int, stream: int) -> dict[str, str]:
    """Seeded distinct participant-facing letter codes for `levels`, never a level name or its initial."""
    # a code must not be a level's name, nor its initial (E for EP would unblind it)
    taken = {str(x).upper() for x in levels} | {str(x)[:1].upper() for x in levels}
    pool = [c for c in LETTERS if c not in taken]
    if len(pool) < len(levels):
        pool = [a + b for a in LETTERS for b in LETTERS if a + b not in taken]
    rng = _rng(seed, _TAG_CODES, stream)
    picks = rng.choice(len(pool), size=len(levels), replace=False)
    return {str(lv): pool[int(i)] for lv, i in zip(levels, picks)}


class BlindCodes(Mapping):
    """The blinded variables' codes, ``variable -> {level text: code}``, each variable's drawn when first read.

    A mapping like the dict it stands for (iteration, ``in``, ``len`` and
    equality need no draw); the draw is :func:`auto_codes` with the same
    seed and stream as always, so the codes are those an eager expansion
    gives. Lazy because counting a schedule's trials (``softlab validate``)
    needs no code, and the draw would import numpy for nothing.
    """

    def __init__(self, given: dict[str, dict[str, str]], auto: dict[str, tuple[list, int, int]]):
        self._given = given  # codes written in the protocol
        self._auto = auto  # variable -> (levels, seed, stream), drawn on first use
        self._drawn: dict[str, dict[str, str]] = {}
        self._order = [*given, *auto]

    def __getitem__(self, var: str) -> dict[str, str]:
        if var in self._given:
            return self._given[var]
        got = self._drawn.get(var)
        if got is None:
            levels, seed, stream = self._auto[var]  # KeyError for any other name, as a dict's
            got = self._drawn[var] = auto_codes(levels, seed, stream)
        return got

    def __contains__(self, var: object) -> bool:
        return var in self._given or var in self._auto

    def __iter__(self) -> Iterator[str]:
        return iter(self._order)

    def __len__(self) -> int:
        return len(self._order)

    def __repr__(self) -> str:
        return repr(dict(self))


def gate_satisfied(gate: Gate, outcomes: list[bool | None], operator_ready: bool) -> bool:
    """Whether a gated phase may end for a participant.

    ``outcomes`` are the successes of this participant's completed trials in
    this phase, in order (None: not judged, which counts as not a success).
    Nothing opens the gate before ``gate.min_trials`` trials are done (when
    min_trials is not given the schedule marks one round required and the
    gate is open to the check from the first optional trial on). Then
    ``operator_ready`` opens it when the operator said so; ``successes_in_row``
    when the last ``k`` outcomes are all successes. The engine asks before
    each optional trial of the phase, so the listed required trials always run.
    """
    if len(outcomes) < (gate.min_trials or 0):
        return False
    if gate.until == "operator_ready":
        return bool(operator_ready)
    k = gate.k or 1
    if len(outcomes) < k:
        return False
    return all(o is True for o in outcomes[-k:])


@dataclass
class Assignment:
    """What a participant was given: between-subject levels and the counterbalanced order."""

    participant: str
    index: int
    between: dict[str, Any] = field(default_factory=dict)
    order: list[Any] | None = None  # the counterbalanced variable's levels, in this participant's order
    row: int = 0

    def to_dict(self) -> dict:
        return {"participant": self.participant, "index": self.index, "between": dict(self.between),
                "order": self.order, "row": self.row}


@dataclass
class Schedule:
    """Every trial of a run in run order (index 0..N-1), with participants and blinding codes.

    ``trials`` is a read-only Sequence of TrialSpec (softlab.protocol.trials):
    from :func:`expand` it computes each trial on demand from the design, so a
    schedule's memory grows with participants, phases and cells, not with the
    trial count. A list given here is wrapped. Iterate or index it; never copy
    it into a list of dicts (``trials.dicts()`` is the lazy dict view).
    """

    trials: Sequence[TrialSpec]
    participants: list[str]
    codes: Mapping[str, dict[str, str]]  # blinded variable -> level (as text) -> code
    seed: int = 0
    assignments: list[Assignment] = field(default_factory=list)

    def __post_init__(self) -> None:
        from softlab.protocol.trials import ListTrials, TrialSequence

        if not isinstance(self.trials, TrialSequence):
            self.trials = ListTrials(self.trials)

    def counts(self) -> dict:
        """Trials per phase and per cell (optional trials of gated phases counted apart)."""
        return self.trials.counts(len(self.participants))

    def to_dict(self) -> dict:
        """Everything as one dict, every trial included: for small schedules (``softlab plan --json``
        streams its trials instead)."""
        return {**self.head_dict(), "trials": [t.to_dict() for t in self.trials]}

    def head_dict(self) -> dict:
        """:meth:`to_dict` without the trials."""
        return {
            "seed": self.seed,
            "participants": list(self.participants),
            "assignments": [a.to_dict() for a in self.assignments],
            "codes": {k: dict(v) for k, v in self.codes.items()},
            "counts": self.counts(),
        }


def assign(protocol: Protocol, seed: int) -> list[Assignment]:
    """Between-subject groups (seeded block randomisation) and counterbalanced orders per participant."""
    ids = protocol.participants.id_list()
    between = [(n, v) for n, v in protocol.variables.items() if v.between]
    cells = list(itertools.product(*[v.levels for _, v in between])) if between else [()]
    out: list[Assignment] = []
    rank: dict[tuple, int] = {}
    perm = None
    for k, pid in enumerate(ids):
        c = len(cells)
        if k % c == 0:
            perm = _rng(seed, _TAG_BETWEEN, k // c).permutation(c) if c > 1 else [0]
        cell = cells[int(perm[k % c])]
        r = rank.get(cell, 0)
        rank[cell] = r + 1
        a = Assignment(pid, k, {n: lv for (n, _), lv in zip(between, cell)}, None, r)
        cb = protocol.counterbalance
        if cb is not None and cb.variable in protocol.variables:
            levels = protocol.variables[cb.variable].levels
            a.order = [levels[i] for i in level_order(cb.scheme, len(levels), r)]
        out.append(a)
    return out


def _cells(protocol: Protocol, index: int, a: Assignment, cb_place: str | None) -> list[dict]:
    """The phase's cells in order. cb_place: where the counterbalanced variable goes.

    "outer" (blocked): its levels make the blocks, in the participant's order;
    "inner" (alternating): it changes fastest, so consecutive trials alternate
    its levels, starting from the participant's first; None: declared order.
    """
    crossed, used = phase_levels(protocol, index)
    cb = protocol.counterbalance
    axes: list[tuple[str, list]] = []
    cb_axis = None
    for v in crossed:
        lv = used[v]
        if cb_place and cb is not None and v == cb.variable and a.order is not None:
            wanted = {str(y) for y in lv}
            cb_axis = (v, [x for x in a.order if str(x) in wanted])
        else:
            axes.append((v, lv))
    if cb_axis is not None:
        axes = [cb_axis] + axes if cb_place == "outer" else axes + [cb_axis]
    names = [n for n, _ in axes]
    return [dict(zip(names, combo)) for combo in itertools.product(*[lv for _, lv in axes])]


def _phase_trials(protocol: Protocol, index: int, a: Assignment, seed: int) -> list[tuple[dict, int, bool]]:
    """(cell, repetition, optional) of one participant's trials in phase `index`, in run order."""
    phase = protocol.phases[index]
    order = phase.order
    cb_place = {"blocked": "outer", "alternating": "inner"}.get(order)
    cells = _cells(protocol, index, a, cb_place)
    reps = phase.repetitions
    base = len(cells) * reps
    gate = phase.gate
    listed = gate.max_trials if gate is not None else base
    # required: min_trials when given (it may be below one round), else one round
    if gate is None:
        required = base
    else:
        required = gate.min_trials if gate.min_trials is not None else base
    out: list[tuple[dict, int, bool]] = []
    round_ = 0
    while len(out) < listed:
        r0 = round_ * reps
        if order == "alternating":
            block = [(c, r0 + r) for r in range(reps) for c in cells]
        else:
            block = [(c, r0 + r) for c in cells for r in range(reps)]
        if order == "random":
            rng = _rng(seed, _TAG_ORDER, a.index, index, round_)
            block = [block[int(i)] for i in rng.permutation(len(block))]
        for c, r in block:
            if len(out) >= listed:
                break
            out.append((c, r, len(out) >= required))
        round_ += 1
        if not cells:
            break
    return out


def expand(protocol: Protocol, seed: int | None = None) -> Schedule:
    """Every trial of the run, in run order; pure and deterministic. Raises ProtocolError on a bad design."""
    problems = design_problems(protocol)
    if problems:
        raise ProtocolError(problems)
    seed = protocol.seed if seed is None else int(seed)
    assignments = assign(protocol, seed)
    given: dict[str, dict[str, str]] = {}
    auto: dict[str, tuple[list, int, int]] = {}
    if protocol.blinding is not None:
        for j, v in enumerate(protocol.blinding.variables):
            levels = protocol.variables[v].levels
            if protocol.blinding.codes == "auto":
                auto[v] = (levels, seed, j)
            else:
                given[v] = {str(lv): protocol.blinding.codes[str(lv)] for lv in levels}
    codes = BlindCodes(given, auto) if auto else given
    from softlab.protocol.trials import DesignTrials

    # the trials are computed on demand, block by (participant, phase), from _phase_trials
    trials = DesignTrials(protocol, seed, assignments, codes)
    return Schedule(trials, [a.participant for a in assignments], codes, seed, assignments)
