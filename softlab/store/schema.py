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

Derived, not part of the record (not in ``TABLES``, not checked, not exported):
``summaries`` holds the `show` document computed when a run ended, with the
key of the record and code it came from (softlab.analysis.summary creates it
when it first writes one; a store without it is complete).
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


TABLES = ("runs", "schedule", "participants", "trials", "events", "chunks")
#: columns a version-1 store lacks (added by the 1 -> 2 migration)
ADDED_IN = {2: {"runs": ("rig_path", "rig_text")}}
_COLUMNS: dict[str, tuple[str, ...]] = {}


def columns() -> dict[str, tuple[str, ...]]:
    """Each table's columns in the current schema (read from DDL run in memory, so they never drift)."""
    if not _COLUMNS:
        con = sqlite3.connect(":memory:")
        con.executescript(DDL)
        for t in TABLES:
            _COLUMNS[t] = tuple(r[1] for r in con.execute(f"PRAGMA table_info({t})"))
        con.close()
    return _COLUMNS


def identify(con: sqlite3.Connection, path: str) -> tuple[int, list[str]]:
    """The store's schema version and what is wrong with its schema (missing tables or columns).

    Raises NotAStore for an SQLite database that is not a softlab store (its
    tables are none of softlab's), StoreError for a version this softlab does
    not know, and StoreDamaged when even the schema cannot be read. A blank
    database (no tables, version 0) is version 0 with nothing wrong: writers
    create the schema in it (a store whose creation was interrupted is blank).
    """
    from softlab.store.guard import NotAStore, StoreError, explain

    try:
        version = con.execute("PRAGMA user_version").fetchone()[0]
        names = [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table' ORDER BY name")]
        have = {t: {r[1] for r in con.execute(f"PRAGMA table_info({t})")} for t in TABLES if t in names}
    except sqlite3.Error as exc:
        raise explain(exc, path, "read its schema") from None
    if not names and version == 0:
        return 0, []
    if version > SCHEMA_VERSION and (have or not names):  # a later softlab's store (its tables may differ)
        raise StoreError(f"the store {path} has schema version {version}, newer than this softlab "
                         f"(it knows versions {', '.join(map(str, READABLE))})", hint="upgrade softlab to read it")
    if not have:
        listed = ", ".join(n for n in names if not n.startswith("sqlite_"))[:200] or "none"
        raise NotAStore(f"{path} is an SQLite database but not a softlab store (its tables: {listed})",
                        hint="give another --store; softlab leaves this file untouched")
    notes = []
    if version not in READABLE:
        notes.append(f"its schema version is {version} (PRAGMA user_version), not one softlab wrote "
                     f"({', '.join(map(str, READABLE))}); read as version {SCHEMA_VERSION}")
        version_seen = SCHEMA_VERSION
    else:
        version_seen = version
    optional = {c for v, added in ADDED_IN.items() if version_seen < v for c in added.get("runs", ())}
    for t, cols in columns().items():
        if t not in have:
            notes.append(f"table {t} is missing")
            continue
        lost = [c for c in cols if c not in have[t] and not (t == "runs" and c in optional)]
        if lost:
            notes.append(f"table {t} has lost column{'s' if len(lost) > 1 else ''} {', '.join(lost)}")
    return version, notes


def _open_readonly(path: str, timeout: float) -> sqlite3.Connection:
    import pathlib

    uri = pathlib.Path(path).resolve().as_uri()
    con = sqlite3.connect(uri + "?mode=ro", uri=True, timeout=timeout, check_same_thread=False)
    try:
        con.execute("SELECT 1 FROM sqlite_master LIMIT 1").fetchall()
        return con
    except sqlite3.OperationalError as exc:
        if "unable to open" not in str(exc):
            return con  # identify() explains it
        con.close()
    # a WAL store in a directory this process cannot write: SQLite cannot make the -shm file; read the
    # file as it is (immutable: no locks; a writer, if one could exist there, has its own -shm already)
    return sqlite3.connect(uri + "?mode=ro&immutable=1", uri=True, timeout=timeout, check_same_thread=False)


def connect(path: str, *, readonly: bool = False, timeout: float = 30.0,
            notes: list | None = None) -> sqlite3.Connection:
    """Open the store: read-only (never creates, migrates or changes a file) or for writing (WAL mode).

    Every way a path can fail to be a usable store is a SoftlabError here,
    before anything is written (softlab.store.guard). Writers create the
    schema in a new, empty or blank file, migrate older versions, and refuse
    anything else that is not an intact softlab store, leaving it byte-for-byte
    as it was. Readers open damaged stores too: what is wrong with the schema
    is appended to ``notes`` (missing tables or columns, a lost version).
    """
    from softlab.store.guard import StoreDamaged, check_path, explain

    kind = check_path(path, writing=not readonly)
    if readonly:
        try:
            con = _open_readonly(path, timeout)
        except sqlite3.Error as exc:
            raise explain(exc, path, "open it for reading") from None
        try:
            con.execute(f"PRAGMA busy_timeout={int(timeout * 1000)}")
            version, found = identify(con, path)
        except BaseException:
            con.close()
            raise
        if version == 0 and not found:
            con.close()
            from softlab.store.guard import NotAStore

            raise NotAStore(f"{path} is an empty SQLite database, not a softlab store",
                            hint=f"`softlab run PROTOCOL --store {path}` makes it one")
        if notes is not None:
            notes.extend(found)
        return con
    try:
        con = sqlite3.connect(path, timeout=timeout, check_same_thread=False, isolation_level=None)
    except sqlite3.Error as exc:
        raise explain(exc, path, "open it") from None
    try:
        con.execute(f"PRAGMA busy_timeout={int(timeout * 1000)}")
        version, found = (0, []) if kind != "sqlite" else identify(con, path)
        if found:
            raise StoreDamaged(path, found, head=f"the store {path} is damaged; softlab does not write into it")
        # a write that is rolled back: a read-only file or file system says so now, not at the first trial
        con.execute("BEGIN IMMEDIATE")
        try:
            con.execute(f"PRAGMA user_version={int(version)}")
        finally:
            _rollback(con)
        _set_wal(con, timeout)
        # Per-transaction durability is chosen by the writer: NORMAL for samples and
        # events (survives a process crash), FULL for a trial's result (survives power loss).
        con.execute("PRAGMA synchronous=NORMAL")
        con.execute("PRAGMA foreign_keys=ON")
        version = _create_or_migrate(con, version)
    except sqlite3.Error as exc:
        con.close()
        raise explain(exc, path, "prepare it for writing") from None
    except BaseException:
        con.close()
        raise
    if version != SCHEMA_VERSION:  # pragma: no cover - identify() refuses unknown versions first
        con.close()
        from softlab.errors import SoftlabError

        raise SoftlabError(f"store {path} has schema version {version}, this softlab writes {SCHEMA_VERSION}",
                           hint="use a new --store file")
    return con


def _set_wal(con: sqlite3.Connection, timeout: float) -> None:
    """Put the file in WAL mode, waiting while another writer holds its lock.

    SQLite answers this pragma "database is locked" at once, without calling the busy
    handler, while another connection holds a lock on a file not yet in WAL mode: two
    writers opening one new store at the same moment (a campaign's thread executor) made
    the second fail. So it is retried, with short sleeps, up to the connection's timeout.
    """
    import time

    deadline = time.monotonic() + timeout
    delay = 0.002
    while True:
        try:
            con.execute("PRAGMA journal_mode=WAL")
            return
        except sqlite3.OperationalError as exc:
            if "locked" not in str(exc) or time.monotonic() >= deadline:
                raise
        time.sleep(delay)
        delay = min(2 * delay, 0.05)


def _rollback(con: sqlite3.Connection) -> None:
    """Roll back if a transaction is still open (SQLite ends some itself, e.g. on a full disk)."""
    if con.in_transaction:
        try:
            con.execute("ROLLBACK")
        except sqlite3.Error:
            pass


def _create_or_migrate(con: sqlite3.Connection, version: int) -> int:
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
            _rollback(con)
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
            _rollback(con)
            raise
    return version
