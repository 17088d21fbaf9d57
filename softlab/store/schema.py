"""The store's SQLite schema, versioned with ``PRAGMA user_version``.

One file holds many runs. Tables:

- ``runs``: one row per run: the protocol's exact text and sha256, the rig
  file it named (resolved path and exact text; NULL for an inline rig, which
  is in the protocol text), package versions, seed, backend, status and
  wall-clock times (for the record only). Resume rebuilds the run from these.
- ``schedule``: every scheduled trial of a run, written before the first trial.
- ``participants``: pseudonymous ids only (no name field exists anywhere).
- ``trials``: one row per attempt; ``status`` is "running" while the attempt
  runs, then done / failed / aborted / cutoff / skipped; ``final`` marks the
  attempt that closes the scheduled trial (resume reruns indices without one).
- ``events``: id-ordered log (notes, faults, limit hits, prompts, answers ...).
- ``chunks``: blocks of sample rows of one stream of one attempt, stored as a
  zlib-compressed little-endian float64 array with its column names.
"""

from __future__ import annotations

import sqlite3

SCHEMA_VERSION = 2
#: version -> statements that take a store from it to the next version (run by writers, in one transaction).
#: 1 -> 2: the rig file's path and text are recorded with each run (resume uses the recorded rig).
MIGRATIONS: dict[int, tuple[str, ...]] = {
    1: ("ALTER TABLE runs ADD COLUMN rig_path TEXT", "ALTER TABLE runs ADD COLUMN rig_text TEXT"),
}
#: versions a reader understands (older ones lack columns; the reader leaves them None)
READABLE = (1, 2)

DDL = """
CREATE TABLE IF NOT EXISTS runs (
    id TEXT PRIMARY KEY,
    protocol_name TEXT NOT NULL,
    protocol_path TEXT,
    protocol_text TEXT NOT NULL,
    protocol_hash TEXT NOT NULL,
    rig_path TEXT,
    rig_text TEXT,
    versions TEXT NOT NULL,
    backend TEXT NOT NULL,
    seed INTEGER NOT NULL,
    status TEXT NOT NULL,
    reason TEXT NOT NULL DEFAULT '',
    codes TEXT NOT NULL DEFAULT '{}',
    wall_start TEXT,
    wall_stop TEXT,
    n_trials INTEGER NOT NULL DEFAULT 0
);
CREATE TABLE IF NOT EXISTS schedule (
    run TEXT NOT NULL REFERENCES runs(id),
    idx INTEGER NOT NULL,
    phase TEXT NOT NULL,
    participant TEXT NOT NULL,
    participant_index INTEGER NOT NULL,
    repetition INTEGER NOT NULL,
    optional INTEGER NOT NULL,
    seed INTEGER NOT NULL,
    levels TEXT NOT NULL,
    codes TEXT NOT NULL,
    PRIMARY KEY (run, idx)
);
CREATE TABLE IF NOT EXISTS participants (
    run TEXT NOT NULL REFERENCES runs(id),
    id TEXT NOT NULL,
    idx INTEGER NOT NULL,
    kind TEXT NOT NULL,
    PRIMARY KEY (run, id)
);
CREATE TABLE IF NOT EXISTS trials (
    run TEXT NOT NULL REFERENCES runs(id),
    idx INTEGER NOT NULL,
    attempt INTEGER NOT NULL,
    retry INTEGER NOT NULL DEFAULT 0,
    status TEXT NOT NULL,
    success INTEGER,
    outcome TEXT NOT NULL DEFAULT '',
    metrics TEXT NOT NULL DEFAULT '{}',
    notes TEXT NOT NULL DEFAULT '',
    data TEXT NOT NULL DEFAULT '{}',
    t_start REAL,
    t_stop REAL,
    wall_start TEXT,
    wall_stop TEXT,
    cutoff INTEGER NOT NULL DEFAULT 0,
    final INTEGER NOT NULL DEFAULT 0,
    PRIMARY KEY (run, idx, attempt)
);
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    run TEXT NOT NULL,
    idx INTEGER,
    attempt INTEGER,
    t REAL NOT NULL,
    wall TEXT,
    kind TEXT NOT NULL,
    message TEXT NOT NULL DEFAULT '',
    data TEXT NOT NULL DEFAULT '{}'
);
CREATE INDEX IF NOT EXISTS events_run ON events(run, id);
CREATE TABLE IF NOT EXISTS chunks (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    run TEXT NOT NULL,
    idx INTEGER NOT NULL,
    attempt INTEGER NOT NULL,
    stream TEXT NOT NULL,
    columns TEXT NOT NULL,
    nrows INTEGER NOT NULL,
    codec TEXT NOT NULL,
    data BLOB NOT NULL,
    t0 REAL,
    t1 REAL
);
CREATE INDEX IF NOT EXISTS chunks_run ON chunks(run, stream, idx, id);
"""


def connect(path: str, *, readonly: bool = False, timeout: float = 30.0) -> sqlite3.Connection:
    """Open the store in WAL mode, creating or checking the schema (writers only create)."""
    from softlab.errors import SoftlabError

    if readonly:
        import os
        import pathlib

        if not os.path.exists(path):
            raise SoftlabError(
                f"no store at {path}", hint="run a protocol first, or pass --store / set SOFTLAB_STORE"
            )
        uri = pathlib.Path(path).resolve().as_uri() + "?mode=ro"
        con = sqlite3.connect(uri, uri=True, timeout=timeout, check_same_thread=False)
    else:
        try:
            con = sqlite3.connect(path, timeout=timeout, check_same_thread=False, isolation_level=None)
        except sqlite3.Error as exc:
            raise SoftlabError(f"cannot open the store {path}: {exc}",
                               hint="--store (or SOFTLAB_STORE) must name a file in a writable directory") from None
    try:
        con.execute(f"PRAGMA busy_timeout={int(timeout * 1000)}")
        version = con.execute("PRAGMA user_version").fetchone()[0]
    except sqlite3.DatabaseError as exc:
        con.close()
        raise SoftlabError(f"{path} is not a softlab store ({exc})") from None
    if readonly:
        if version not in READABLE:
            con.close()
            raise SoftlabError(
                f"store {path} has schema version {version}, this softlab reads {SCHEMA_VERSION}"
            )
        return con
    con.execute("PRAGMA journal_mode=WAL")
    # Per-transaction durability is chosen by the writer: NORMAL for samples and
    # events (survives a process crash), FULL for a trial's result (survives power loss).
    con.execute("PRAGMA synchronous=NORMAL")
    con.execute("PRAGMA foreign_keys=ON")
    if version == 0:
        con.execute("BEGIN IMMEDIATE")
        try:
            version = con.execute("PRAGMA user_version").fetchone()[0]
            if version == 0:
                for stmt in DDL.split(";"):
                    if stmt.strip():
                        con.execute(stmt)
                con.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
                version = SCHEMA_VERSION
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise
    if version in MIGRATIONS:
        con.execute("BEGIN IMMEDIATE")
        try:
            version = con.execute("PRAGMA user_version").fetchone()[0]  # another writer may have migrated
            while version in MIGRATIONS:
                for stmt in MIGRATIONS[version]:
                    con.execute(stmt)
                version += 1
            con.execute(f"PRAGMA user_version={version}")
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise
    if version != SCHEMA_VERSION:
        con.close()
        raise SoftlabError(
            f"store {path} has schema version {version}, this softlab writes {SCHEMA_VERSION}",
            hint="use a new --store file",
        )
    return con
