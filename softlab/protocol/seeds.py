"""Per-trial seeds: numpy's SeedSequence((run seed, participant index, trial index)), many at once.

A trial's seed is ``SeedSequence([run_seed, participant_index, trial_index])``,
two 32-bit words of ``generate_state``, 63 bits. Calling SeedSequence once per
trial costs ~30 µs, which dominates expanding a large schedule, so
:func:`trial_seeds` computes the same hash for whole arrays at once: it is
numpy's SeedSequence mixing (its ``mix_entropy`` and ``generate_state`` with
the default pool of four 32-bit words), vectorised over the trials. Every
batch is checked against numpy's own SeedSequence on its first element and
falls back to the scalar path on any disagreement, so a future numpy that
changed the algorithm would cost speed, never reproducibility against numpy.
"""

from __future__ import annotations

from typing import Sequence

# The constants of numpy's SeedSequence (numpy/random/bit_generator.pyx).
_INIT_A = 0x43B0D7E5
_MULT_A = 0x931E8875
_INIT_B = 0x8B51F9DD
_MULT_B = 0x58F38DED
_MIX_MULT_L = 0xCA01F9DD
_MIX_MULT_R = 0x4973F715
_XSHIFT = 16
_POOL = 4
_M32 = 0xFFFFFFFF
_M63 = (1 << 63) - 1

#: Run seeds are 0 <= seed < SEED_LIMIT: they go to numpy's SeedSequence (no negatives) and to the
#: store's INTEGER columns (signed 64-bit).
SEED_LIMIT = 1 << 63


def check_seed(value: object, what: str = "--seed") -> int:
    """A run seed checked where it enters (command line, campaign job, API): a whole number in range.

    ``what`` names it in the error (``--seed``, ``seed of job 3``). Booleans,
    strings and floats are refused rather than read as numbers: ``True`` is
    not seed 1. Raises ProtocolError (exit code 2).
    """
    from softlab.errors import Location, Problem, ProtocolError

    hint = f"use a whole number 0 <= seed < 2**63 ({SEED_LIMIT})"
    if isinstance(value, bool) or not isinstance(value, int):
        try:
            import numpy as np

            if isinstance(value, np.integer):
                return check_seed(int(value), what)
        except ImportError:  # pragma: no cover
            pass
        raise ProtocolError([Problem(f"{what} {value!r} is not a whole number", Location(), hint)])
    if not 0 <= value < SEED_LIMIT:
        shown = str(value) if len(str(value)) <= 40 else str(value)[:37] + "..."
        raise ProtocolError([Problem(f"{what} {shown} is out of range", Location(), hint)])
    return int(value)


def trial_seed(run_seed: int, participant_index: int, trial_index: int) -> int:
    """One trial's seed, straight from numpy's SeedSequence (the reference)."""
    import numpy as np

    hi, lo = np.random.SeedSequence([run_seed, participant_index, trial_index]).generate_state(2, np.uint32)
    return ((int(hi) << 32) | int(lo)) & _M63


def _words(n: int) -> list[int]:
    """numpy's conversion of a non-negative int to little-endian 32-bit words (0 -> [0])."""
    if n == 0:
        return [0]
    out = []
    while n > 0:
        out.append(n & _M32)
        n >>= 32
    return out


def trial_seeds(run_seed: int, participant_indices: Sequence[int], trial_indices: Sequence[int]) -> list[int]:
    """Seeds of many trials at once; equal, element by element, to :func:`trial_seed`."""
    import numpy as np

    p = np.asarray(participant_indices, dtype=np.uint64)
    t = np.asarray(trial_indices, dtype=np.uint64)
    if p.size == 0:
        return []
    if p.max(initial=0) > _M32 or t.max(initial=0) > _M32 or run_seed < 0:
        return [trial_seed(run_seed, int(a), int(b)) for a, b in zip(p, t)]
    head = _words(int(run_seed))
    n_entropy = len(head) + 2  # the indices are one word each below 2**32
    if n_entropy > _POOL:
        return [trial_seed(run_seed, int(a), int(b)) for a, b in zip(p, t)]
    n = p.size
    u32 = np.uint32
    entropy = [np.full(n, w, dtype=u32) for w in head] + [p.astype(u32), t.astype(u32)]
    hash_const = [_INIT_A]

    with np.errstate(over="ignore"):
        def hashmix(value):
            value = value ^ u32(hash_const[0])
            hash_const[0] = (hash_const[0] * _MULT_A) & _M32
            value = value * u32(hash_const[0])
            return value ^ (value >> u32(_XSHIFT))

        def mix(x, y):
            result = u32(_MIX_MULT_L) * x - u32(_MIX_MULT_R) * y
            return result ^ (result >> u32(_XSHIFT))

        zero = np.zeros(n, dtype=u32)
        mixer = [hashmix(entropy[i] if i < n_entropy else zero) for i in range(_POOL)]
        for i_src in range(_POOL):
            for i_dst in range(_POOL):
                if i_src != i_dst:
                    mixer[i_dst] = mix(mixer[i_dst], hashmix(mixer[i_src]))
        hc = _INIT_B
        state = []
        for i_dst in range(2):
            v = mixer[i_dst % _POOL] ^ u32(hc)
            hc = (hc * _MULT_B) & _M32
            v = v * u32(hc)
            state.append(v ^ (v >> u32(_XSHIFT)))
    seeds = ((state[0].astype(np.uint64) << np.uint64(32)) | state[1].astype(np.uint64)) & np.uint64(_M63)
    out = [int(x) for x in seeds]
    if out[0] != trial_seed(run_seed, int(p[0]), int(t[0])):  # numpy changed its algorithm
        return [trial_seed(run_seed, int(a), int(b)) for a, b in zip(p, t)]
    return out
