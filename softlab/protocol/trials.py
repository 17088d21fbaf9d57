"""A schedule's trials as read-only sequences whose memory is bounded by the design, not the trial count.

A 1000-participant study with 960 trials each is 960 000 TrialSpecs; as a
list of dataclasses, each with its own levels and codes dicts, that was
more than a gigabyte before the first trial. The sequences here compute a
TrialSpec when it is asked for and keep only what the design needs:

- :class:`DesignTrials` (what :func:`softlab.protocol.schedule.expand`
  returns) keeps the protocol, the participants' assignments and a table of
  the distinct cells; a trial is computed from its (participant, phase)
  block, which is expanded on demand (a few blocks are cached) with the
  same code and the same seeds as a full expansion;
- :class:`TrialTable` keeps a schedule read back from a store compactly:
  one row of small integers per trial (typed arrays) and the distinct
  phases, participants and cells once;
- :class:`ListTrials` wraps a plain list (tests, hand-made schedules).

All of them are Sequences of TrialSpec (len, index, slice, iteration) with
:meth:`TrialSequence.dicts`, the same trials as TrialSpec dicts, which is
what the run-start document carries. A TrialSpec handed out is a fresh
object with its own dicts: mutating it changes no other trial.
"""

from __future__ import annotations

import threading
from array import array
from bisect import bisect_right
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any, Iterable, Iterator

from softlab.api import TrialSpec

#: (participant, phase) blocks a DesignTrials keeps expanded: the engine walks forward, a monitor
#: looks up the current trial, so a handful is plenty.
BLOCK_CACHE = 8


def cell_text(levels: dict) -> str:
    """The cell's name as TrialSpec.cell gives it (``var=level`` by variable name, comma-joined)."""
    return ",".join(f"{k}={v}" for k, v in sorted(levels.items()))


def summarise(specs: Iterable[dict]) -> list[dict]:
    """:meth:`TrialSequence.cell_summary` of TrialSpec dicts (missing keys read as empty)."""
    rows: dict[tuple, dict] = {}
    for t in specs:
        levels = t.get("levels") or {}
        key = (t.get("phase", ""), tuple(sorted((str(k), str(v)) for k, v in levels.items())))
        row = rows.get(key)
        if row is None:
            row = rows[key] = {"phase": t.get("phase", ""), "levels": dict(levels), "codes": dict(t.get("codes") or {}),
                               "trials": 0, "optional": 0}
        row["trials"] += 1
        row["optional"] += int(bool(t.get("optional")))
    return list(rows.values())


def summarise_counted(rows: Iterable[tuple[str, dict, dict, int, int]]) -> list[dict]:
    """Cell summaries from (phase, levels, codes, trials, optional) rows in order of first appearance,
    merging the rows whose levels print alike (as :func:`summarise` would have)."""
    merged: dict[tuple, dict] = {}
    for phase, levels, codes, n, o in rows:
        key = (phase, tuple(sorted((str(k), str(v)) for k, v in levels.items())))
        row = merged.get(key)
        if row is None:
            merged[key] = {"phase": phase, "levels": dict(levels), "codes": dict(codes), "trials": n, "optional": o}
        else:
            row["trials"] += n
            row["optional"] += o
    return list(merged.values())


class TrialSequence(Sequence):
    """Read-only sequence of TrialSpec in run order. Subclasses give ``__len__`` and ``_spec(pos)``."""

    def _spec(self, pos: int) -> TrialSpec:  # pragma: no cover - abstract
        raise NotImplementedError

    def __len__(self) -> int:  # pragma: no cover - abstract
        raise NotImplementedError

    def __getitem__(self, key):
        n = len(self)
        if isinstance(key, slice):
            return [self._spec(i) for i in range(*key.indices(n))]
        i = int(key)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError("trial position out of range")
        return self._spec(i)

    def __iter__(self) -> Iterator[TrialSpec]:
        for i in range(len(self)):
            yield self._spec(i)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence) or isinstance(other, (str, bytes)):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other))

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"<{type(self).__name__} of {len(self)} trials>"

    def by_index(self, index: int) -> TrialSpec:
        """The trial whose ``index`` is `index` (its position, unless the schedule has gaps)."""
        n = len(self)
        if 0 <= index < n:
            t = self._spec(index)
            if t.index == index:
                return t
        for t in self:
            if t.index == index:
                return t
        raise KeyError(index)

    def lasts(self) -> tuple[dict[tuple[str, str], int], dict[str, int]]:
        """The last trial index of each (participant, phase) and of each participant."""
        in_phase: dict[tuple[str, str], int] = {}
        of_participant: dict[str, int] = {}
        for t in self:
            in_phase[(t.participant, t.phase)] = t.index
            of_participant[t.participant] = t.index
        return in_phase, of_participant

    def cell_summary(self) -> list[dict]:
        """One entry per (phase, cell) in order of first appearance: phase, levels, codes, trials, optional.

        ``levels`` and ``codes`` are those of the cell's first trial. This is what a
        monitor needs of the schedule (planned trials per cell), without every spec.
        """
        return summarise(t.to_dict() for t in self)

    def counts(self, participants: int) -> dict:
        """Trials per phase and per cell (optional trials of gated phases counted apart)."""
        phases: dict[str, dict] = {}
        total = optional = 0
        for row in self.cell_summary():
            ph = phases.setdefault(row["phase"], {"trials": 0, "optional": 0, "cells": {}})
            ph["trials"] += row["trials"]
            ph["optional"] += row["optional"]
            cell = ph["cells"].setdefault(cell_text(row["levels"]), {"trials": 0, "optional": 0})
            cell["trials"] += row["trials"]
            cell["optional"] += row["optional"]
            total += row["trials"]
            optional += row["optional"]
        return {"trials": total, "required": total - optional, "optional": optional,
                "participants": participants, "phases": phases}

    def of_participant(self, participant: str) -> list[TrialSpec]:
        """One participant's trials, in order (a list: bounded by the design)."""
        return [t for t in self if t.participant == participant]

    def dicts(self) -> "TrialDicts":
        """The same trials as TrialSpec dicts, computed on demand (what the run-start document carries)."""
        return TrialDicts(self)


class TrialDicts(Sequence):
    """A read-only Sequence of TrialSpec dicts over a TrialSequence: index it or iterate it, never copy it."""

    def __init__(self, trials: TrialSequence):
        self.trials = trials

    def __len__(self) -> int:
        return len(self.trials)

    def __getitem__(self, key):
        got = self.trials[key]
        return [t.to_dict() for t in got] if isinstance(key, slice) else got.to_dict()

    def __iter__(self) -> Iterator[dict]:
        for t in self.trials:
            yield t.to_dict()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence) or isinstance(other, (str, bytes)):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other))

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"<TrialDicts of {len(self)} trials>"

    def cell_summary(self) -> list[dict]:
        return self.trials.cell_summary()


class ListTrials(TrialSequence):
    """A plain list of TrialSpec as a TrialSequence."""

    def __init__(self, trials: Iterable[TrialSpec]):
        self._list = list(trials)
        self._where: dict[int, int] | None = None

    def __len__(self) -> int:
        return len(self._list)

    def _spec(self, pos: int) -> TrialSpec:
        return self._list[pos]

    def __iter__(self) -> Iterator[TrialSpec]:
        return iter(self._list)

    def by_index(self, index: int) -> TrialSpec:
        if self._where is None:
            self._where = {t.index: i for i, t in enumerate(self._list)}
        return self._list[self._where[index]]


class DesignTrials(TrialSequence):
    """The trials of an expanded design, computed per (participant, phase) block on demand.

    Built by :func:`softlab.protocol.schedule.expand`; what it keeps grows with
    the participants, the phases and the distinct cells, never with the
    repetitions. Trial ``pos`` belongs to participant ``pos // per`` (the
    participant loop is outermost and every participant has the same number of
    trials per phase) and to the phase whose offset range holds ``pos % per``.
    """

    def __init__(self, protocol: Any, seed: int, assignments: list, codes: dict[str, dict[str, str]]):
        from softlab.protocol.checks import phase_levels, trials_per_participant

        self._protocol = protocol
        self._seed = int(seed)
        self._assignments = assignments
        self._codes = codes
        self._var_order = list(protocol.variables)
        self._names = [p.name for p in protocol.phases]
        self._fixed: list[dict] = []
        offsets = [0]
        for i in range(len(protocol.phases)):
            crossed, used = phase_levels(protocol, i)
            self._fixed.append({v: used[v][0] for v in used if v not in crossed})
            offsets.append(offsets[-1] + trials_per_participant(protocol, i)[0])
        self._offsets = offsets
        self._per = offsets[-1]
        self._n = self._per * len(assignments)
        # the distinct cells: key -> id, and id -> (levels, codes); shared by every trial of the cell
        self._cell_ids: dict[tuple, int] = {}
        self._cells: list[tuple[dict, dict]] = []
        self._cache: OrderedDict[tuple[int, int], tuple] = OrderedDict()
        self._lock = threading.Lock()  # the engine's thread and a monitor's may ask at once

    def __len__(self) -> int:
        return self._n

    def __getstate__(self) -> dict:  # picklable and deep-copyable: no lock, no cache
        state = dict(self.__dict__)
        del state["_lock"]
        state["_cache"] = OrderedDict()
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()

    # -- blocks -------------------------------------------------------------------
    def _cell_id(self, levels: dict, tcodes: dict) -> int:
        key = tuple((v, type(x).__name__, repr(x)) for v, x in levels.items())
        cid = self._cell_ids.get(key)
        if cid is None:
            cid = self._cell_ids[key] = len(self._cells)
            self._cells.append((levels, tcodes))
        return cid

    def _rows(self, k: int, i: int) -> tuple[list[int], list[int], list[bool]]:
        """(cell ids, repetitions, optional flags) of participant k's trials in phase i, in run order."""
        from softlab.protocol.schedule import _phase_trials

        a = self._assignments[k]
        rows = _phase_trials(self._protocol, i, a, self._seed)
        want = self._offsets[i + 1] - self._offsets[i]
        if len(rows) != want:  # the counts the positions rely on disagree with the expansion: a bug
            raise RuntimeError(f"phase {self._names[i]!r}: {len(rows)} trials expanded, {want} counted")
        base = {**a.between, **self._fixed[i]}
        codes = self._codes
        seen: dict[int, int] = {}  # the phase's cell dicts are shared by their repetitions
        cids: list[int] = []
        for cell, _, _ in rows:
            cid = seen.get(id(cell))
            if cid is None:
                merged = {**base, **cell}
                levels = {v: merged[v] for v in self._var_order if v in merged}
                tcodes = {v: codes[v][str(levels[v])] for v in codes if v in levels}
                with self._lock:
                    cid = seen[id(cell)] = self._cell_id(levels, tcodes)
            cids.append(cid)
        return cids, [r for _, r, _ in rows], [o for _, _, o in rows]

    def _block(self, k: int, i: int) -> tuple:
        with self._lock:
            hit = self._cache.get((k, i))
            if hit is not None:
                self._cache.move_to_end((k, i))
                return hit
        from softlab.protocol.seeds import trial_seeds

        cids, reps, opts = self._rows(k, i)
        start = k * self._per + self._offsets[i]
        seeds = trial_seeds(self._seed, [self._assignments[k].index] * len(cids), range(start, start + len(cids)))
        block = (start, cids, reps, opts, seeds)
        with self._lock:
            self._cache[(k, i)] = block
            while len(self._cache) > BLOCK_CACHE:
                self._cache.popitem(last=False)
        return block

    def _make(self, k: int, i: int, block: tuple, j: int) -> TrialSpec:
        start, cids, reps, opts, seeds = block
        a = self._assignments[k]
        levels, tcodes = self._cells[cids[j]]
        return TrialSpec(index=start + j, phase=self._names[i], participant=a.participant, levels=dict(levels),
                         codes=dict(tcodes), seed=seeds[j], repetition=reps[j], optional=opts[j],
                         participant_index=a.index)

    def _locate(self, pos: int) -> tuple[int, int]:
        k, r = divmod(pos, self._per)
        return k, bisect_right(self._offsets, r) - 1

    # -- the sequence -----------------------------------------------------------------
    def _spec(self, pos: int) -> TrialSpec:
        k, i = self._locate(pos)
        block = self._block(k, i)
        return self._make(k, i, block, pos - block[0])

    def __iter__(self) -> Iterator[TrialSpec]:
        for k in range(len(self._assignments)):
            for i in range(len(self._names)):
                if self._offsets[i + 1] == self._offsets[i]:
                    continue
                block = self._block(k, i)
                for j in range(len(block[1])):
                    yield self._make(k, i, block, j)

    def of_participant(self, participant: str) -> list[TrialSpec]:
        for k, a in enumerate(self._assignments):  # contiguous: the participant loop is outermost
            if a.participant == participant:
                return self[k * self._per:(k + 1) * self._per]
        return []

    def by_index(self, index: int) -> TrialSpec:
        if not 0 <= index < self._n:
            raise KeyError(index)
        return self._spec(index)

    def lasts(self) -> tuple[dict[tuple[str, str], int], dict[str, int]]:
        in_phase: dict[tuple[str, str], int] = {}
        of_participant: dict[str, int] = {}
        for k, a in enumerate(self._assignments):
            for i, name in enumerate(self._names):
                if self._offsets[i + 1] > self._offsets[i]:
                    in_phase[(a.participant, name)] = k * self._per + self._offsets[i + 1] - 1
            if self._per:
                of_participant[a.participant] = k * self._per + self._per - 1
        return in_phase, of_participant

    def cell_summary(self) -> list[dict]:
        # per block: no seeds, no TrialSpecs; (phase, cell id) -> [trials, optional]
        order: dict[tuple[int, int], list[int]] = {}
        for k in range(len(self._assignments)):
            for i, name in enumerate(self._names):
                if self._offsets[i + 1] == self._offsets[i]:
                    continue
                cids, _, opts = self._rows(k, i)
                for cid, opt in zip(cids, opts):
                    c = order.get((i, cid))
                    if c is None:
                        c = order[(i, cid)] = [0, 0]
                    c[0] += 1
                    c[1] += int(opt)
        return summarise_counted((self._names[i], self._cells[cid][0], self._cells[cid][1], n, o)
                                 for (i, cid), (n, o) in order.items())


class TrialTable(TrialSequence):
    """A schedule kept compactly: per trial a few small integers, the distinct strings and cells once.

    Built from the rows a store holds (:meth:`from_rows`). Each column is a
    typed array of the narrowest integer type its values fit (widened as
    needed), the seed is 8 bytes; the index and the participant index are not
    kept at all while they are what the run order implies (index = position,
    one participant index per participant). About 14 bytes a trial instead of
    a dataclass and two dicts.
    """

    _WIDER = {"b": "h", "h": "i", "i": "q"}

    def __init__(self) -> None:
        self._idx: array | None = None  # None: index = position
        self._pidx: array | None = None  # None: the participant's one index, _pidx_of
        self._pidx_of: list[int] = []
        self._phase = array("b")
        self._participant = array("b")
        self._rep = array("b")
        self._opt = array("b")
        self._seed = array("q")
        self._cell = array("b")
        self._phases: list[str] = []
        self._participants: list[str] = []
        self._cells: list[tuple[dict, dict]] = []
        self._where: dict[int, int] | None = None
        self._sorted = True

    def _push(self, name: str, value: int) -> None:
        arr = getattr(self, name)
        try:
            arr.append(value)
        except OverflowError:  # widen the column (once per type, at most three times)
            code = arr.typecode
            while True:
                code = self._WIDER.get(code)
                if code is None:
                    raise
                try:
                    arr = array(code, arr)
                    arr.append(value)
                    break
                except OverflowError:
                    continue
            setattr(self, name, arr)

    @classmethod
    def from_rows(cls, rows: Iterable[tuple], decode: Any = None) -> "TrialTable":
        """Rows of (index, phase, participant, participant_index, repetition, optional, seed, levels, codes).

        ``levels`` and ``codes`` are dicts, or text that ``decode`` (e.g. json.loads) turns into dicts:
        each distinct text is decoded once.
        """
        self = cls()
        phase_ids: dict[str, int] = {}
        part_ids: dict[str, int] = {}
        cell_ids: dict[tuple, int] = {}
        last = None
        n = 0
        push = self._push
        for (i, ph, p, pi, rep, opt, sd, lv, cd) in rows:
            pid = phase_ids.get(ph)
            if pid is None:
                pid = phase_ids[ph] = len(self._phases)
                self._phases.append(ph)
            qid = part_ids.get(p)
            pi = int(pi)
            if qid is None:
                qid = part_ids[p] = len(self._participants)
                self._participants.append(p)
                self._pidx_of.append(pi)
            if self._pidx is None and pi != self._pidx_of[qid]:  # not one index per participant: keep them all
                self._pidx = array("q", (self._pidx_of[q] for q in self._participant))
            if self._pidx is not None:
                self._pidx.append(pi)
            key = (lv, cd) if decode is not None else (repr(lv), repr(cd))
            cid = cell_ids.get(key)
            if cid is None:
                cid = cell_ids[key] = len(self._cells)
                self._cells.append((decode(lv), decode(cd)) if decode is not None else (dict(lv), dict(cd)))
            i = int(i)
            if last is not None and i <= last:
                self._sorted = False
            last = i
            if self._idx is None and i != n:  # a gap or a disorder (a damaged store): keep the indices
                self._idx = array("q", range(n))
            if self._idx is not None:
                self._idx.append(i)
            push("_phase", pid)
            push("_participant", qid)
            push("_rep", int(rep))
            self._opt.append(1 if opt else 0)
            self._seed.append(int(sd))
            push("_cell", cid)
            n += 1
        return self

    def nbytes(self) -> int:
        """The bytes of the per-trial columns."""
        cols = [self._phase, self._participant, self._rep, self._opt, self._seed, self._cell, self._idx, self._pidx]
        return sum(len(a) * a.itemsize for a in cols if a is not None)

    def __len__(self) -> int:
        return len(self._seed)

    def _spec(self, pos: int) -> TrialSpec:
        levels, codes = self._cells[self._cell[pos]]
        q = self._participant[pos]
        return TrialSpec(index=pos if self._idx is None else self._idx[pos], phase=self._phases[self._phase[pos]],
                         participant=self._participants[q], levels=dict(levels),
                         codes=dict(codes), seed=self._seed[pos], repetition=self._rep[pos],
                         optional=bool(self._opt[pos]),
                         participant_index=self._pidx_of[q] if self._pidx is None else self._pidx[pos])

    def cell_summary(self) -> list[dict]:
        plan: dict[tuple[int, int], list[int]] = {}
        for ph, cid, opt in zip(self._phase, self._cell, self._opt):
            c = plan.get((ph, cid))
            if c is None:
                c = plan[(ph, cid)] = [0, 0]
            c[0] += 1
            c[1] += opt
        return summarise_counted(
            (self._phases[ph], self._cells[cid][0], self._cells[cid][1], n, o) for (ph, cid), (n, o) in plan.items())

    def by_index(self, index: int) -> TrialSpec:
        if self._idx is None:
            if 0 <= index < len(self):
                return self._spec(index)
            raise KeyError(index)
        if self._sorted:  # increasing indices (what a store holds): a binary search, nothing kept
            from bisect import bisect_left

            pos = bisect_left(self._idx, index)
            if pos < len(self._idx) and self._idx[pos] == index:
                return self._spec(pos)
            raise KeyError(index)
        if self._where is None:
            self._where = {v: p for p, v in enumerate(self._idx)}
        return self._spec(self._where[index])
