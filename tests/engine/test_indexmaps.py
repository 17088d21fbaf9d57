"""IndexSet and IndexCounts behave as the set and dict of trial indices they replace."""

import numpy as np
import pytest

from softlab.engine.indexmaps import IndexCounts, IndexSet


def test_index_set_and_counts_match_a_set_and_a_dict():
    rng = np.random.default_rng(11)
    s, ref_s = IndexSet(), set()
    c, ref_c = IndexCounts(), {}
    for _ in range(3000):
        i = int(rng.integers(0, 5000))
        op = rng.integers(0, 3)
        if op == 0:
            s.add(i)
            ref_s.add(i)
        elif op == 1:
            s.discard(i)
            ref_s.discard(i)
        else:
            n = c.get(i, 0) + 1
            c[i] = n
            ref_c[i] = n
        j = int(rng.integers(0, 6000))
        assert (j in s) == (j in ref_s)
        assert c.get(j, 0) == ref_c.get(j, 0)
    assert len(s) == len(ref_s) and sorted(s) == sorted(ref_s)
    assert dict(c.items()) == ref_c
    assert "3" not in s and -1 not in s and None not in c
    with pytest.raises(KeyError):
        c[10**6]
    with pytest.raises(ValueError):
        s.add(-1)


def test_a_million_indices_take_a_byte_or_a_word_each():
    s, c = IndexSet(), IndexCounts()
    for i in range(10**6):
        s.add(i)
        c[i] = 1
    assert len(s) == 10**6 and 999_999 in s and 10**6 not in s
    assert len(s._bits) < 2 * 10**6 and c._counts.itemsize * len(c._counts) < 16 * 10**6
