"""A corpus of damaged stores: ways a real store can be edited or broken, each applied to a copy.

Every entry is ``name -> Damage(apply, words, hits)``: ``apply(path, ids)`` damages the store file
in place (ids: the run ids of the pristine store), ``words`` are what a report of the damage must
mention (any one of them), and ``hits`` the read commands that must notice it.
"""

from __future__ import annotations

import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

PAGE = 4096
ALL = frozenset({"runs", "show", "show-json", "export-csv", "export-parquet", "compare", "monitor", "resume"})
RUN_READERS = ALL - {"runs"}  # every command that reads one run's record
TRIAL_READERS = RUN_READERS
NOT_RUNS_RESUME = RUN_READERS - {"resume"}


@dataclass(frozen=True)
class Damage:
    apply: Callable[[Path, dict], None]
    words: tuple[str, ...]
    hits: frozenset = frozenset()


def _sql(*statements: str) -> Callable[[Path, dict], None]:
    def apply(path: Path, ids: dict) -> None:
        con = sqlite3.connect(path)
        for s in statements:
            con.execute(s.format(**ids))
        con.commit()
        con.close()

    return apply


def _bytes(offset: int | None, n: int, seed: int) -> Callable[[Path, dict], None]:
    """Overwrite n bytes at offset (None: the middle of the file) with seeded random bytes."""

    def apply(path: Path, ids: dict) -> None:
        data = bytearray(path.read_bytes())
        at = len(data) // 2 if offset is None else offset
        data[at:at + n] = np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()
        path.write_bytes(bytes(data))

    return apply


def _truncate(fraction: float) -> Callable[[Path, dict], None]:
    def apply(path: Path, ids: dict) -> None:
        data = path.read_bytes()
        path.write_bytes(data[: int(len(data) * fraction) // PAGE * PAGE])

    return apply


def _overwrite_table_pages(table: str, seed: int) -> Callable[[Path, dict], None]:
    """Garbage over the root page of one table (found with the dbstat-free sqlite_master rootpage)."""

    def apply(path: Path, ids: dict) -> None:
        con = sqlite3.connect(path)
        page_size = con.execute("PRAGMA page_size").fetchone()[0]
        root = con.execute("SELECT rootpage FROM sqlite_master WHERE name=?", (table,)).fetchone()[0]
        con.close()
        data = bytearray(path.read_bytes())
        at = (root - 1) * page_size
        data[at:at + page_size] = np.random.default_rng(seed).integers(0, 256, page_size, dtype=np.uint8).tobytes()
        path.write_bytes(bytes(data))

    return apply


D = Damage
DAMAGES: dict[str, Damage] = {
    # tables gone
    "drop-runs": D(_sql("DROP TABLE runs"), ("runs",), ALL),
    "drop-schedule": D(_sql("DROP TABLE schedule"), ("schedule",), RUN_READERS),
    "drop-trials": D(_sql("DROP TABLE trials"), ("trials",), ALL),
    "drop-events": D(_sql("DROP TABLE events"), ("events",), RUN_READERS - {"compare"}),
    "drop-chunks": D(_sql("DROP TABLE chunks"), ("chunks",), frozenset({"export-csv", "export-parquet", "resume"})),
    "drop-participants": D(_sql("DROP TABLE participants"), ("participants",), RUN_READERS),
    "drop-column": D(_sql("ALTER TABLE trials DROP COLUMN metrics"), ("metrics",), ALL - {"runs"}),
    # garbage JSON in every JSON column
    "json-runs-versions": D(_sql("UPDATE runs SET versions='{{not json'"), ("versions",), RUN_READERS - {"compare"}),
    "json-runs-codes": D(_sql("UPDATE runs SET codes='[1,'"), ("codes",), RUN_READERS - {"compare"}),
    "json-schedule-levels": D(_sql("UPDATE schedule SET levels='{{x' WHERE idx=0"), ("levels",), RUN_READERS),
    "json-schedule-codes": D(_sql("UPDATE schedule SET codes='nope' WHERE idx=1"), ("codes",), RUN_READERS),
    "json-trials-metrics": D(_sql("UPDATE trials SET metrics='{{\"duration\": ' WHERE idx=0"), ("metrics",),
                             RUN_READERS),
    "json-trials-metrics-list": D(_sql("UPDATE trials SET metrics='[1, 2]' WHERE idx=0"), ("metrics",), RUN_READERS),
    "json-trials-data": D(_sql("UPDATE trials SET data='\x01\x02' WHERE idx=1"), ("data",), RUN_READERS - {"compare"}),
    "json-events-data": D(_sql("UPDATE events SET data='{{]'"), ("event",),
                          frozenset({"export-csv", "export-parquet", "monitor", "resume"})),
    "json-chunks-columns": D(_sql("UPDATE chunks SET columns='t,x,y' WHERE id=1"), ("chunk",),
                             frozenset({"export-csv", "export-parquet"})),
    # wrong types
    "text-seed": D(_sql("UPDATE runs SET seed='seven'"), ("seed",), ALL - {"compare"}),
    "text-n-trials": D(_sql("UPDATE runs SET n_trials='many'"), ("n_trials",), ALL - {"compare"}),
    "text-index": D(_sql("UPDATE trials SET idx='one' WHERE idx=1"), ("trial",), RUN_READERS),
    "text-schedule-seed": D(_sql("UPDATE schedule SET seed='x' WHERE idx=2"), ("seed",), RUN_READERS),
    "text-t-start": D(_sql("UPDATE trials SET t_start='soon' WHERE idx=0"), ("t_start",), RUN_READERS),
    "blob-status": D(_sql("UPDATE trials SET status=x'00ff' WHERE idx=0"), ("status",), RUN_READERS),
    # sample chunks
    "chunk-garbage": D(_sql("UPDATE chunks SET data=x'deadbeef' WHERE id=1"), ("chunk",),
                       frozenset({"export-csv", "export-parquet"})),
    "chunk-nrows": D(_sql("UPDATE chunks SET nrows=nrows+3 WHERE id=2"), ("chunk",),
                     frozenset({"export-csv", "export-parquet"})),
    "chunk-codec": D(_sql("UPDATE chunks SET codec='lz77' WHERE id=1"), ("codec",),
                     frozenset({"export-csv", "export-parquet"})),
    # rows missing or edited
    "missing-run-row": D(_sql("DELETE FROM runs WHERE id='{done}'", "DELETE FROM runs WHERE id='{stopped}'"),
                         ("runs",), RUN_READERS),
    "missing-schedule-row": D(_sql("DELETE FROM schedule WHERE idx=0"), ("schedule",), RUN_READERS - {"compare"}),
    "protocol-edited": D(_sql("UPDATE runs SET protocol_text=protocol_text || 'x: [1'"), ("protocol",),
                         RUN_READERS - {"compare", "export-csv", "export-parquet"}),
    # schema version
    "version-removed": D(_sql("PRAGMA user_version=0"), ("version",), ALL),
    "version-future": D(_sql("PRAGMA user_version=99"), ("version",), ALL),
    # the file itself
    "truncated": D(_truncate(0.5), ("damaged", "malformed", "truncated"), ALL),
    "header-garbage": D(_bytes(0, 100, 1), ("not an sqlite", "not a softlab", "damaged"), ALL),
    "pages-overwritten": D(_bytes(None, 3 * PAGE, 2), ("damaged", "malformed"), frozenset()),
    "trials-root-page": D(_overwrite_table_pages("trials", 3), ("damaged", "malformed", "trials"), ALL),
    "schedule-root-page": D(_overwrite_table_pages("schedule", 4), ("damaged", "malformed", "schedule"),
                            RUN_READERS),
}
