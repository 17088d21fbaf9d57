"""Per-trial bookkeeping of a run in a byte or a word per trial, not a dict entry or a set slot.

The engine remembers, for every trial of a run, whether it is final and how
many attempts it took. For 10^6 trials a set and a dict of Python ints would
be ~150 MB by the end of the run; these grow a bytearray / typed array to the
highest index seen instead. Only what the engine uses of set and dict is
offered.
"""

from __future__ import annotations

from array import array
from typing import Iterator


class IndexSet:
    """A set of non-negative trial indices: ``add``, ``discard``, ``in``, ``len``, iteration."""

    def __init__(self, items=()) -> None:
        self._bits = bytearray()
        self._n = 0
        for i in items:
            self.add(i)

    def add(self, index: int) -> None:
        index = int(index)
        if index < 0:
            raise ValueError(f"trial index {index} is negative")
        if index >= len(self._bits):
            self._bits.extend(bytes(max(index + 1 - len(self._bits), len(self._bits) // 2, 64)))
        if not self._bits[index]:
            self._bits[index] = 1
            self._n += 1

    def discard(self, index: int) -> None:
        if 0 <= index < len(self._bits) and self._bits[index]:
            self._bits[index] = 0
            self._n -= 1

    def __contains__(self, index: object) -> bool:
        return isinstance(index, int) and 0 <= index < len(self._bits) and bool(self._bits[index])

    def __len__(self) -> int:
        return self._n

    def __iter__(self) -> Iterator[int]:
        return (i for i, b in enumerate(self._bits) if b)

    def __repr__(self) -> str:
        return f"IndexSet({sorted(self)})" if self._n < 20 else f"<IndexSet of {self._n} indices>"


class IndexCounts:
    """trial index -> a count (0 when never set): ``get(i, 0)``, ``[i]``, ``[i] = n``, ``in`` (count > 0)."""

    def __init__(self) -> None:
        self._counts = array("l")

    def get(self, index: int, default: int = 0) -> int:
        if 0 <= index < len(self._counts) and self._counts[index]:
            return self._counts[index]
        return default

    def __getitem__(self, index: int) -> int:
        if index not in self:
            raise KeyError(index)
        return self._counts[index]

    def __setitem__(self, index: int, value: int) -> None:
        index = int(index)
        if index < 0:
            raise ValueError(f"trial index {index} is negative")
        if index >= len(self._counts):
            self._counts.extend([0] * max(index + 1 - len(self._counts), len(self._counts) // 2, 64))
        self._counts[index] = int(value)

    def __contains__(self, index: object) -> bool:
        return isinstance(index, int) and 0 <= index < len(self._counts) and self._counts[index] != 0

    def items(self) -> Iterator[tuple[int, int]]:
        return ((i, c) for i, c in enumerate(self._counts) if c)
