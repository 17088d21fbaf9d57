"""Encoding of sample chunks: a block of rows as zlib-compressed little-endian float64."""

from __future__ import annotations

import zlib

CODEC = "f8le+zlib"


def encode(array) -> bytes:
    import numpy as np

    a = np.ascontiguousarray(array, dtype="<f8")
    # level 1: samples are noisy floats, higher levels cost time and gain little
    return zlib.compress(a.tobytes(), 1)


def decode(blob: bytes, nrows: int, ncols: int, codec: str = CODEC):
    import numpy as np

    if codec != CODEC:
        raise ValueError(f"unknown chunk codec {codec!r}")
    return np.frombuffer(zlib.decompress(blob), dtype="<f8").reshape(nrows, ncols)
