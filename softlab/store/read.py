"""Read API of the store: runs, trials, events and streams as dicts and pandas DataFrames.

A :class:`StoreReader` opens the file read-only and is safe while another
process writes it (SQLite WAL: readers see the last committed state). pandas
is imported only by the methods that return DataFrames.

A damaged or edited store is read as far as it can be: a row whose JSON is
garbage, whose index is text or whose sample chunk does not decode is noted
in ``reader.damage`` (naming run, trial, column) and left out or shown
without the broken field; a table that is gone reads as empty. A command
shows what it read, then ``raise_if_damaged()`` reports the notes (exit code
1); ``check_resumable()`` refuses to continue a run whose record is damaged.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
from pathlib import Path
from typing import Any

from softlab.errors import SoftlabError, did_you_mean
from softlab.store import codec
from softlab.store.guard import StoreDamaged, explain, is_damage
from softlab.store.schema import connect

DEFAULT_STORE = "softlab-store.sqlite"
NEAR_MATCH = 0.75  # resolve(): the least similarity (difflib ratio) of an id worth suggesting


def store_path(path: str | Path | None = None) -> Path:
    """The store's path: the argument, else $SOFTLAB_STORE, else ./softlab-store.sqlite."""
    if path:
        return Path(path)
    env = os.environ.get("SOFTLAB_STORE")
    return Path(env) if env else Path(DEFAULT_STORE)


def _success(v: Any) -> bool | None:
    return None if v is None else bool(v)


def _shown(v: Any) -> str:
    return repr(v.decode("utf-8", "replace") if isinstance(v, bytes) else v)[:60]


class StoreReader:
    """Read-only view of a store file (never creates, migrates or changes it)."""

    def __init__(self, path: str | Path | None = None):
        self.path = store_path(path)
        #: what was found damaged: the schema's problems at opening, then rows as they are read
        self.damage: list[str] = []
        self._con = connect(str(self.path), readonly=True, notes=self.damage)
        self._schema_noted = bool(self.damage)

    def close(self) -> None:
        self._con.close()

    def __enter__(self) -> "StoreReader":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        self.close()
        if exc is None or not self.damage or isinstance(exc, StoreDamaged) or not isinstance(exc, Exception):
            return False
        if hasattr(exc, "exit_code") and not isinstance(exc, SoftlabError):  # typer.Exit and click's errors
            return False
        if isinstance(exc, SoftlabError):  # e.g. no such run: say so, and that the store is damaged
            err = StoreDamaged(self.path, self.damage, head=f"{exc.problems[0]}; and the store {self.path} is damaged")
            err.exit_code = exc.exit_code
            raise err from None
        # whatever failed on data this damaged store gave: the damage is the cause, not a bug to trace
        raise StoreDamaged(self.path, self.damage + [f"reading it failed: {type(exc).__name__}: {exc}"]) from exc

    # -- damage ----------------------------------------------------------------
    def _note(self, note: str) -> None:
        if note not in self.damage:
            self.damage.append(note)

    def raise_if_damaged(self) -> None:
        """After a command showed what it could read: the damage found on the way, as an error (exit code 1)."""
        if self.damage:
            raise StoreDamaged(self.path, self.damage, shown=True)

    def quick_check(self) -> list[str]:
        """SQLite's own check of every page of the file (PRAGMA quick_check); [] when it finds nothing."""
        rows = self._q("PRAGMA quick_check(20)", what="the file's pages (PRAGMA quick_check)")
        found = [str(r[0]) for r in rows if r and r[0] != "ok"]
        for f in found:
            self._note(f"SQLite's quick_check: {f}")
        return found

    def check_resumable(self, run_id: str, info: dict | None = None) -> None:
        """Refuse (StoreDamaged, exit code 2) to resume a run whose record is damaged.

        Reads everything resume rebuilds the run from (run row, schedule,
        participants, attempts, events) and runs SQLite's quick_check over the
        file: resume must not continue from a record it cannot trust.
        """
        run_id = self.resolve(run_id)
        if info is None:  # the caller's run() record, if it read one, was checked as it was read
            self.run(run_id)
        self.trial_rows(run_id)
        self.events(run_id)
        self.quick_check()
        if self.damage:
            raise StoreDamaged(self.path, self.damage,
                               head=f"run {run_id} cannot be resumed: the store {self.path} is damaged, and resume "
                                    "would continue from a record it cannot trust (softlab show / export read "
                                    "what is left)")

    def _iter(self, sql: str, args: tuple = (), what: str = "the store"):
        """Rows of a query; a damaged table or page ends it with a note (rows before the damage are kept)."""
        try:
            for row in self._con.execute(sql, args):
                yield row
        except sqlite3.DatabaseError as exc:
            if not is_damage(exc):
                raise explain(exc, self.path, f"read {what}") from None
            msg = str(exc)
            if self._schema_noted and ("no such table" in msg or "no such column" in msg):
                return  # the missing table or column was noted when the store was opened
            self._note(f"{what}: {msg}")

    def _q(self, sql: str, args: tuple = (), what: str = "the store") -> list[tuple]:
        return list(self._iter(sql, args, what))

    def _json(self, raw: Any, where: str, want: type = dict):
        """A JSON column's value; garbage, or not the kind of value stored there, is noted and read as empty."""
        try:
            v = json.loads(raw)
        except (TypeError, ValueError):
            self._note(f"{where} is not valid JSON ({_shown(raw)})")
            return want()
        if not isinstance(v, want):
            self._note(f"{where} is not a JSON {'object' if want is dict else 'list'} ({_shown(raw)})")
            return want()
        return v

    def _int(self, v: Any, where: str, keep: bool = False):
        """A whole number; anything else is noted (and kept as it is, for showing, when ``keep``)."""
        if isinstance(v, int) and not isinstance(v, bool):
            return v
        self._note(f"{where} is {_shown(v)}, not a whole number")
        if keep:
            return v.decode("utf-8", "replace") if isinstance(v, bytes) else v
        return None

    def _num(self, v: Any, where: str):
        if v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)):
            return v
        self._note(f"{where} is {_shown(v)}, not a number")
        return None

    def _text(self, v: Any, where: str, nullable: bool = False):
        if isinstance(v, str) or (v is None and nullable):
            return v
        self._note(f"{where} is {_shown(v)}, not text")
        return v.decode("utf-8", "replace") if isinstance(v, bytes) else ("" if v is None else str(v))

    # -- runs ----------------------------------------------------------------
    def resolve(self, run_id: str) -> str:
        """The full id of a run given its id or a unique prefix; unknown ids get the nearest match."""
        ids = [r[0] for r in self._q("SELECT id FROM runs ORDER BY wall_start", what="the runs table")]
        for bad in [i for i in ids if not isinstance(i, str)]:
            self._note(f"the runs table has a run whose id is {_shown(bad)}, not text")
        ids = [i for i in ids if isinstance(i, str)]
        if run_id in ids:
            return run_id
        pref = [i for i in ids if i.startswith(run_id)]
        if len(pref) == 1:
            return pref[0]
        if len(pref) > 1:
            raise SoftlabError(f"run id '{run_id}' is ambiguous in {self.path}", hint="matches: " + ", ".join(pref[:10]))
        self._orphans(ids, run_id)
        if not ids:
            raise SoftlabError(f"no run '{run_id}' in {self.path}: the store has no runs")
        import difflib

        # run ids are long: compare with the same-length beginning and end of each id as well as the whole id,
        # and suggest only a near match (a typo), never whichever id happens to score highest
        def score(i: str) -> float:
            return max(difflib.SequenceMatcher(None, run_id, i).ratio(),
                       difflib.SequenceMatcher(None, run_id, i[: len(run_id)]).ratio(),
                       difflib.SequenceMatcher(None, run_id, i[-len(run_id):]).ratio())

        best = max(reversed(ids), key=score)
        if score(best) >= NEAR_MATCH:
            hint = f"did you mean '{best}'? (softlab runs lists them)"
        else:
            hint = "softlab runs lists the runs in this store"
        raise SoftlabError(f"no run '{run_id}' in {self.path}", hint=hint)

    def _orphans(self, ids: list[str], run_id: str | None = None) -> None:
        """Runs that have trials or a schedule but no row in the runs table (damage: the row was deleted)."""
        known = set(ids)
        lost: list[str] = []
        for table in ("schedule", "trials"):
            # the distinct run ids, one index seek each (the primary key starts with run): cheap for 10^6 rows
            rid: Any = ""
            while True:
                got = self._q(f"SELECT run FROM {table} WHERE run > ? ORDER BY run LIMIT 1", (rid,),
                              what=f"the {table} table")
                if not got:
                    break
                rid = got[0][0]
                if rid not in known and rid not in lost:
                    lost.append(rid)
        if "table runs is missing" in self.damage:
            lost = []  # every run has lost its row: the missing table says it once
        for rid in lost:
            self._note(f"run {rid} has a schedule or trials but no row in the runs table")
        matches = [r for r in lost if isinstance(r, str) and run_id and r.startswith(run_id)]
        if run_id and matches:
            raise StoreDamaged(self.path, self.damage,
                               head=f"run {matches[0]} cannot be read: its row in the runs table of {self.path} "
                                    "is gone (the store is damaged)")
        if not ids and "table runs is missing" in self.damage:
            raise StoreDamaged(self.path, self.damage, head=f"the store {self.path} is damaged: it has no runs "
                                                             "table, so no run can be read")

    def runs(self) -> list[dict]:
        rows = self._q(
            "SELECT r.id, r.protocol_name, r.status, r.reason, r.seed, r.backend, r.wall_start, r.wall_stop, "
            "r.n_trials FROM runs r ORDER BY r.wall_start, r.id", what="the runs table"
        )
        finished = dict(self._q("SELECT run, COUNT(*) FROM trials WHERE final=1 GROUP BY run",
                                what="the trials table"))
        self._orphans([r[0] for r in rows])
        keys = ("id", "protocol_name", "status", "reason", "seed", "backend", "started", "ended", "n_trials")
        out = []
        for r in rows:
            x = dict(zip(keys, r))
            where = f"run {x['id']}"
            x["id"] = self._text(x["id"], f"{where}: its id")
            x["protocol_name"] = self._text(x["protocol_name"], f"{where}: protocol_name")
            x["status"] = self._text(x["status"], f"{where}: status")
            x["backend"] = self._text(x["backend"], f"{where}: backend")
            x["seed"] = self._int(x["seed"], f"{where}: its seed", keep=True)
            x["n_trials"] = self._int(x["n_trials"], f"{where}: n_trials", keep=True)
            x["n_finished"] = finished.get(r[0], 0)
            out.append(x)
        return out

    def run(self, run_id: str, schedule: bool = True) -> dict:
        """The run's record. ``schedule``: a compact read-only Sequence of TrialSpec dicts (one row of
        small integers a trial, softlab.protocol.trials.TrialTable), or None when not asked for."""
        run_id = self.resolve(run_id)
        want_schedule = schedule
        where = f"run {run_id}"
        got = self._q(
            "SELECT id, protocol_name, protocol_path, protocol_text, protocol_hash, versions, backend, seed, "
            "status, reason, codes, wall_start, wall_stop, n_trials FROM runs WHERE id=?",
            (run_id,), what=f"{where}: its row in the runs table",
        )
        if not got:
            raise StoreDamaged(self.path, self.damage, head=f"{where} cannot be read: its row in the runs table of "
                                                            f"{self.path} is damaged")
        (rid, name, path, text, digest, versions, backend, seed, status, reason, codes, ws, we, n) = got[0]
        text = self._text(text, f"{where}: protocol_text")
        if hashlib.sha256(text.encode("utf-8", "replace")).hexdigest() != digest:
            self._note(f"{where}: its protocol text does not match its recorded sha256 (edited after the run "
                       "started?)")
        schedule = None
        if want_schedule:  # streamed from the cursor into a compact table: 10^6 rows are not 10^6 dicts
            from softlab.protocol.trials import TrialTable

            schedule = TrialTable.from_rows(self._schedule_rows(run_id), decode=self._cell(where)).dicts()
        rig_path = rig_text = None  # stores of schema version 1 did not record the rig
        if "rig_text" in {c[1] for c in self._q("PRAGMA table_info(runs)")}:
            rig = self._q("SELECT rig_path, rig_text FROM runs WHERE id=?", (run_id,), what=f"{where}: its rig")
            if rig:
                rig_path = self._text(rig[0][0], f"{where}: rig_path", nullable=True)
                rig_text = self._text(rig[0][1], f"{where}: rig_text", nullable=True)
        participants = [self._text(r[0], f"{where}: a participant id") for r in self._q(
            "SELECT id FROM participants WHERE run=? ORDER BY idx", (run_id,), what=f"{where}: its participants")]
        if not participants and n:
            self._note(f"{where}: its participants are gone from the participants table")
        kinds = self._q("SELECT kind FROM participants WHERE run=? LIMIT 1", (run_id,),
                        what=f"{where}: its participants")
        return {
            "id": rid, "protocol_name": self._text(name, f"{where}: protocol_name"),
            "protocol_path": self._text(path, f"{where}: protocol_path", nullable=True), "protocol_text": text,
            "protocol_hash": digest, "rig_path": rig_path, "rig_text": rig_text,
            "versions": self._json(versions, f"{where}: its versions"),
            "backend": self._text(backend, f"{where}: backend"), "seed": self._int(seed, f"{where}: its seed", keep=True),
            "status": self._text(status, f"{where}: status"), "reason": self._text(reason, f"{where}: reason"),
            "codes": self._json(codes, f"{where}: its codes"), "started": ws, "ended": we,
            "n_trials": self._int(n, f"{where}: n_trials", keep=True), "schedule": schedule,
            "participants": participants,
            "participant_kind": kinds[0][0] if kinds else "virtual",
        }

    def _schedule_rows(self, run_id: str):
        """The run's schedule rows, in index order; a row of the wrong types is noted and left out."""
        n_bad = 0
        for row in self._iter(
            "SELECT idx, phase, participant, participant_index, repetition, optional, seed, levels, codes "
            "FROM schedule WHERE run=? ORDER BY idx", (run_id,), what=f"run {run_id}: its schedule",
        ):
            i, ph, p, pi, rep, opt, sd = row[:7]
            if (type(i) is int and type(pi) is int and type(rep) is int and type(sd) is int and type(opt) is int
                    and type(ph) is str and type(p) is str):
                yield row
                continue
            n_bad += 1
            if n_bad <= 3:
                bad = next(f"{k} is {_shown(v)}, not {'text' if t is str else 'a whole number'}" for k, v, t in (
                    ("idx", i, int), ("participant_index", pi, int), ("repetition", rep, int), ("optional", opt, int),
                    ("seed", sd, int), ("phase", ph, str), ("participant", p, str)) if type(v) is not t)
                self._note(f"run {run_id}: schedule row {_shown(i)}: {bad}; left out")
        if n_bad > 3:
            self._note(f"run {run_id}: {n_bad - 3} more damaged schedule rows left out")

    def _cell(self, where: str):
        """decode() for a schedule row's levels and codes (JSON objects): garbage is noted and read as {}."""
        return lambda raw: self._json(raw, f"{where}: the levels or codes of a schedule row")

    # -- trials --------------------------------------------------------------
    def trial_rows(self, run_id: str) -> list[dict]:
        """One dict per attempt, in (index, attempt) order, without pandas."""
        run_id = self.resolve(run_id)
        # LEFT JOIN: an attempt whose schedule row is gone is still shown (and noted), not silently dropped
        rows = self._iter(
            "SELECT t.idx, t.attempt, t.retry, s.phase, s.participant, s.participant_index, s.repetition, "
            "s.optional, s.seed, s.levels, s.codes, t.status, t.success, t.outcome, t.metrics, t.notes, t.data, "
            "t.t_start, t.t_stop, t.cutoff, t.final, t.wall_start, t.wall_stop, s.idx "
            "FROM trials t LEFT JOIN schedule s ON s.run=t.run AND s.idx=t.idx WHERE t.run=? "
            "ORDER BY t.idx, t.attempt",
            (run_id,), what=f"run {run_id}: its trials",
        )
        cells: dict = {}  # levels/codes text -> dict: each distinct text decoded once

        def cell(raw, where):
            if raw is None:
                return {}
            if raw not in cells:
                cells[raw] = self._json(raw, where)
            return cells[raw]

        out = []
        for (i, a, rt, ph, p, pi, rep, opt, seed, lv, cd, st, su, oc, me, no, da, t0, t1, cut, fin, w0, w1,
             sched) in rows:
            where = f"run {run_id}, trial {_shown(i)} attempt {_shown(a)}"
            if type(i) is not int or type(a) is not int:
                self._note(f"{where}: its trial index or attempt is not a whole number; left out")
                continue
            if sched is None:
                self._note(f"run {run_id}, trial {i}: it has no schedule row (shown without its levels)")
            else:
                sw = f"run {run_id}, trial {i}: its schedule row"
                ph, p = self._text(ph, f"{sw}: phase"), self._text(p, f"{sw}: participant")
                pi, rep = self._int(pi, f"{sw}: participant_index"), self._int(rep, f"{sw}: repetition")
                seed = self._int(seed, f"{sw}: seed")
            if su is not None and su not in (0, 1):
                self._note(f"{where}: success is {_shown(su)}, not 0, 1 or NULL")
                su = None
            out.append({
                "index": i, "attempt": a, "retry": self._int(rt, f"{where}: retry") or 0, "phase": ph or "",
                "participant": p or "", "participant_index": pi, "repetition": rep, "optional": bool(opt),
                "seed": seed, "levels": cell(lv, f"run {run_id}, trial {i}: its levels"),
                "codes": cell(cd, f"run {run_id}, trial {i}: its codes"),
                "status": self._text(st, f"{where}: status"), "success": _success(su),
                "outcome": self._text(oc, f"{where}: outcome"), "metrics": self._json(me, f"{where}: its metrics"),
                "notes": self._text(no, f"{where}: notes"), "data": self._json(da, f"{where}: its data"),
                "t_start": self._num(t0, f"{where}: t_start"), "t_stop": self._num(t1, f"{where}: t_stop"),
                "cutoff": bool(cut), "final": bool(fin), "wall_start": w0, "wall_stop": w1,
            })
        return out

    def trials(self, run_id: str):
        """One row per attempt: index, attempt, phase, participant, level.*, code.*, status, success,
        outcome, m.* metrics, t_start, t_stop, cutoff, final ... as a pandas DataFrame."""
        import pandas as pd

        flat = []
        for r in self.trial_rows(run_id):
            row = {k: v for k, v in r.items() if k not in ("levels", "codes", "metrics", "data")}
            for k, v in r["levels"].items():
                row[f"level.{k}"] = v
            for k, v in r["codes"].items():
                row[f"code.{k}"] = v
            for k, v in r["metrics"].items():
                row[f"m.{k}"] = v
            flat.append(row)
        base = ["index", "attempt", "retry", "phase", "participant", "participant_index", "repetition", "optional",
                "seed", "status", "success", "outcome", "notes", "t_start", "t_stop", "cutoff", "final",
                "wall_start", "wall_stop"]
        df = pd.DataFrame(flat)
        if df.empty:
            return pd.DataFrame(columns=base)
        df["success"] = df["success"].astype("boolean")
        extra = sorted(c for c in df.columns if c not in base)
        return df[base + extra]

    # -- events --------------------------------------------------------------
    def events(self, run_id: str, after_id: int = 0, kind: str | None = None) -> list[dict]:
        run_id = self.resolve(run_id)
        sql = "SELECT id, idx, attempt, t, wall, kind, message, data FROM events WHERE run=? AND id>?"
        args: tuple = (run_id, after_id)
        if kind is not None:
            sql += " AND kind=?"
            args += (kind,)
        out = []
        for (i, x, a, t, w, k, m, d) in self._iter(sql + " ORDER BY id", args, what=f"run {run_id}: its events"):
            where = f"run {run_id}, event {_shown(i)}"
            if type(i) is not int:
                self._note(f"{where}: its id is not a whole number; left out")
                continue
            out.append({"id": i, "index": x if x is None or type(x) is int else self._int(x, f"{where}: idx"),
                        "attempt": a if a is None or type(a) is int else self._int(a, f"{where}: attempt"),
                        "t": self._num(t, f"{where}: t"), "wall": w, "kind": self._text(k, f"{where}: kind"),
                        "message": self._text(m, f"{where}: message"), "data": self._json(d, f"{where}: its data")})
        return out

    # -- the kept `show` document (derived: softlab.analysis.summary) --------------------
    def record_digest(self, run_id: str) -> str:
        """sha256 of what a run's `show` document is computed from: its row, every trial row, and the
        count and last id of its events (damage met on the way is noted, as on any read)."""
        h = hashlib.sha256()
        for sql, what in (("SELECT * FROM runs WHERE id=?", "the runs table"),
                          ("SELECT * FROM trials WHERE run=? ORDER BY idx, attempt", "the trials table"),
                          ("SELECT count(*), max(id) FROM events WHERE run=?", "the events table")):
            for row in self._iter(sql, (run_id,), what=what):
                h.update(repr(row).encode())
        return h.hexdigest()

    def kept_summary(self, run_id: str) -> tuple[str, str] | None:
        """(key, body) of the run's kept `show` document; None when there is none (or no table for it)."""
        try:
            got = self._con.execute("SELECT key, body FROM summaries WHERE run=?", (run_id,)).fetchone()
        except sqlite3.Error:  # never written (an older store, or none kept yet) or unreadable
            return None
        return (got[0], got[1]) if got else None

    # -- streams -------------------------------------------------------------
    def streams(self, run_id: str) -> list[str]:
        run_id = self.resolve(run_id)
        return [self._text(r[0], f"run {run_id}: a stream's name") for r in self._q(
            "SELECT DISTINCT stream FROM chunks WHERE run=? ORDER BY stream", (run_id,),
            what=f"run {run_id}: its sample chunks")]

    def _frames(self, rows, run_id: str = "?"):
        import pandas as pd

        frames = []
        for idx, attempt, cols, nrows, cdc, blob, cid in rows:
            where = f"run {run_id}, trial {_shown(idx)} attempt {_shown(attempt)}: sample chunk {cid}"
            names = self._json(cols, f"{where}: its columns", want=list)
            if not names or not all(isinstance(c, str) for c in names):
                self._note(f"{where}: its column names are unreadable; left out")
                continue
            try:
                arr = codec.decode(blob, nrows, len(names), cdc)
            except Exception as exc:  # zlib.error, a wrong row count, an unknown codec, not bytes ...
                self._note(f"{where}: it does not decode ({type(exc).__name__}: {exc}); left out")
                continue
            f = pd.DataFrame(arr, columns=names)
            f["index"] = idx
            f["attempt"] = attempt
            frames.append(f)
        return frames

    def stream(self, run_id: str, stream: str, index: int | None = None, attempt: int | None = None):
        """Samples of one stream: columns t, the stream's columns, index, attempt (all attempts unless given)."""
        import pandas as pd

        run_id = self.resolve(run_id)
        sql = "SELECT idx, attempt, columns, nrows, codec, data, id FROM chunks WHERE run=? AND stream=?"
        args: tuple = (run_id, stream)
        if index is not None:
            sql += " AND idx=?"
            args += (int(index),)
        if attempt is not None:
            sql += " AND attempt=?"
            args += (int(attempt),)
        frames = self._frames(self._q(sql + " ORDER BY idx, attempt, id", args,
                                      what=f"run {run_id}: its stream {stream}"), run_id)
        if not frames:
            known = self.streams(run_id)
            if stream not in known:
                raise SoftlabError(f"run {run_id} has no stream '{stream}'", hint=did_you_mean(stream, known))
            return pd.DataFrame(columns=["t", "index", "attempt"])
        return pd.concat(frames, ignore_index=True)

    def latest_samples(self, run_id: str, stream: str, max_rows: int = 2000):
        """The most recent rows of a stream (for live plots), oldest first, as a DataFrame."""
        import pandas as pd

        run_id = self.resolve(run_id)
        picked, total = [], 0
        for row in self._iter(
            "SELECT idx, attempt, columns, nrows, codec, data, id FROM chunks WHERE run=? AND stream=? "
            "ORDER BY id DESC", (run_id, stream), what=f"run {run_id}: its stream {stream}",
        ):
            picked.append(row)
            total += row[3] if type(row[3]) is int else 0
            if total >= max_rows:
                break
        frames = self._frames(reversed(picked), run_id)
        if not frames:
            return pd.DataFrame(columns=["t", "index", "attempt"])
        return pd.concat(frames, ignore_index=True).tail(max_rows).reset_index(drop=True)


def read_store(path: str | Path | None = None) -> StoreReader:
    """Open a store for reading (path: argument > $SOFTLAB_STORE > ./softlab-store.sqlite)."""
    return StoreReader(path)
