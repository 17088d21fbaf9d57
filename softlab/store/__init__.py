"""The crash-safe store: SQLite in WAL mode, one file for many runs.

``open_store(path)`` gives the writer the engine uses; ``read_store(path)``
(in :mod:`softlab.store.read`) the read API. Path: argument > $SOFTLAB_STORE >
./softlab-store.sqlite. What either does with a path that is no store, a
read-only or full disk, or a damaged file: :mod:`softlab.store.guard` and
docs/engine.md ("The store at its edges").
"""

from __future__ import annotations

from pathlib import Path


def open_store(path: str | Path | None = None):
    """The writable store at path (argument > $SOFTLAB_STORE > ./softlab-store.sqlite)."""
    from softlab.store.read import store_path
    from softlab.store.writer import Store

    return Store(store_path(path))


def read_store(path: str | Path | None = None):
    """A read-only view of the store (see softlab.store.read.StoreReader)."""
    from softlab.store.read import read_store as _read

    return _read(path)
