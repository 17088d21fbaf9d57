"""Read API of the store: runs, trials, events and streams as dicts and pandas DataFrames.

A :class:`StoreReader` opens the file read-only and is safe while another
process writes it (SQLite WAL: readers see the last committed state). pandas
is imported only by the methods that return DataFrames.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from softlab.errors import SoftlabError, did_you_mean
from softlab.store import codec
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


class StoreReader:
    """Read-only view of a store file."""

    def __init__(self, path: str | Path | None = None):
        self.path = store_path(path)
        self._con = connect(str(self.path), readonly=True)

    def close(self) -> None:
        self._con.close()

    def __enter__(self) -> "StoreReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _q(self, sql: str, args: tuple = ()) -> list[tuple]:
        return self._con.execute(sql, args).fetchall()

    # -- runs ----------------------------------------------------------------
    def resolve(self, run_id: str) -> str:
        """The full id of a run given its id or a unique prefix; unknown ids get the nearest match."""
        ids = [r[0] for r in self._q("SELECT id FROM runs ORDER BY wall_start")]
        if run_id in ids:
            return run_id
        pref = [i for i in ids if i.startswith(run_id)]
        if len(pref) == 1:
            return pref[0]
        if len(pref) > 1:
            raise SoftlabError(f"run id '{run_id}' is ambiguous in {self.path}", hint="matches: " + ", ".join(pref[:10]))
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

    def runs(self) -> list[dict]:
        rows = self._q(
            "SELECT r.id, r.protocol_name, r.status, r.reason, r.seed, r.backend, r.wall_start, r.wall_stop, "
            "r.n_trials, (SELECT COUNT(*) FROM trials t WHERE t.run=r.id AND t.final=1) "
            "FROM runs r ORDER BY r.wall_start, r.id"
        )
        keys = ("id", "protocol_name", "status", "reason", "seed", "backend", "started", "ended", "n_trials",
                "n_finished")
        return [dict(zip(keys, r)) for r in rows]

    def run(self, run_id: str, schedule: bool = True) -> dict:
        """The run's record. ``schedule``: a compact read-only Sequence of TrialSpec dicts (one row of
        small integers a trial, softlab.protocol.trials.TrialTable), or None when not asked for."""
        run_id = self.resolve(run_id)
        want_schedule = schedule
        (rid, name, path, text, digest, versions, backend, seed, status, reason, codes, ws, we, n) = self._q(
            "SELECT id, protocol_name, protocol_path, protocol_text, protocol_hash, versions, backend, seed, "
            "status, reason, codes, wall_start, wall_stop, n_trials FROM runs WHERE id=?",
            (run_id,),
        )[0]
        schedule = None
        if want_schedule:  # streamed from the cursor into a compact table: 10^6 rows are not 10^6 dicts
            from softlab.protocol.trials import TrialTable

            schedule = TrialTable.from_rows(self._con.execute(
                "SELECT idx, phase, participant, participant_index, repetition, optional, seed, levels, codes "
                "FROM schedule WHERE run=? ORDER BY idx",
                (run_id,),
            ), decode=json.loads).dicts()
        rig_path = rig_text = None  # stores of schema version 1 did not record the rig
        if "rig_text" in {c[1] for c in self._q("PRAGMA table_info(runs)")}:
            rig_path, rig_text = self._q("SELECT rig_path, rig_text FROM runs WHERE id=?", (run_id,))[0]
        participants = [r[0] for r in self._q("SELECT id FROM participants WHERE run=? ORDER BY idx", (run_id,))]
        kinds = self._q("SELECT kind FROM participants WHERE run=? LIMIT 1", (run_id,))
        return {
            "id": rid, "protocol_name": name, "protocol_path": path, "protocol_text": text,
            "protocol_hash": digest, "rig_path": rig_path, "rig_text": rig_text, "versions": json.loads(versions),
            "backend": backend, "seed": seed,
            "status": status, "reason": reason, "codes": json.loads(codes), "started": ws, "ended": we,
            "n_trials": n, "schedule": schedule, "participants": participants,
            "participant_kind": kinds[0][0] if kinds else "virtual",
        }

    # -- trials --------------------------------------------------------------
    def trial_rows(self, run_id: str) -> list[dict]:
        """One dict per attempt, in (index, attempt) order, without pandas."""
        run_id = self.resolve(run_id)
        rows = self._q(
            "SELECT t.idx, t.attempt, t.retry, s.phase, s.participant, s.participant_index, s.repetition, "
            "s.optional, s.seed, s.levels, s.codes, t.status, t.success, t.outcome, t.metrics, t.notes, t.data, "
            "t.t_start, t.t_stop, t.cutoff, t.final, t.wall_start, t.wall_stop "
            "FROM trials t JOIN schedule s ON s.run=t.run AND s.idx=t.idx WHERE t.run=? ORDER BY t.idx, t.attempt",
            (run_id,),
        )
        out = []
        for (i, a, rt, ph, p, pi, rep, opt, seed, lv, cd, st, su, oc, me, no, da, t0, t1, cut, fin, w0, w1) in rows:
            out.append({
                "index": i, "attempt": a, "retry": rt, "phase": ph, "participant": p, "participant_index": pi,
                "repetition": rep, "optional": bool(opt), "seed": seed, "levels": json.loads(lv),
                "codes": json.loads(cd), "status": st, "success": _success(su), "outcome": oc,
                "metrics": json.loads(me), "notes": no, "data": json.loads(da), "t_start": t0, "t_stop": t1,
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
        rows = self._q(sql + " ORDER BY id", args)
        return [
            {"id": i, "index": x, "attempt": a, "t": t, "wall": w, "kind": k, "message": m, "data": json.loads(d)}
            for (i, x, a, t, w, k, m, d) in rows
        ]

    # -- streams -------------------------------------------------------------
    def streams(self, run_id: str) -> list[str]:
        run_id = self.resolve(run_id)
        return [r[0] for r in self._q("SELECT DISTINCT stream FROM chunks WHERE run=? ORDER BY stream", (run_id,))]

    def _frames(self, rows):
        import pandas as pd

        frames = []
        for idx, attempt, cols, nrows, cdc, blob in rows:
            names = json.loads(cols)
            arr = codec.decode(blob, nrows, len(names), cdc)
            f = pd.DataFrame(arr, columns=names)
            f["index"] = idx
            f["attempt"] = attempt
            frames.append(f)
        return frames

    def stream(self, run_id: str, stream: str, index: int | None = None, attempt: int | None = None):
        """Samples of one stream: columns t, the stream's columns, index, attempt (all attempts unless given)."""
        import pandas as pd

        run_id = self.resolve(run_id)
        sql = "SELECT idx, attempt, columns, nrows, codec, data FROM chunks WHERE run=? AND stream=?"
        args: tuple = (run_id, stream)
        if index is not None:
            sql += " AND idx=?"
            args += (int(index),)
        if attempt is not None:
            sql += " AND attempt=?"
            args += (int(attempt),)
        frames = self._frames(self._q(sql + " ORDER BY idx, attempt, id", args))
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
        for row in self._con.execute(
            "SELECT idx, attempt, columns, nrows, codec, data FROM chunks WHERE run=? AND stream=? ORDER BY id DESC",
            (run_id, stream),
        ):
            picked.append(row)
            total += row[3]
            if total >= max_rows:
                break
        frames = self._frames(reversed(picked))
        if not frames:
            return pd.DataFrame(columns=["t", "index", "attempt"])
        return pd.concat(frames, ignore_index=True).tail(max_rows).reset_index(drop=True)


def read_store(path: str | Path | None = None) -> StoreReader:
    """Open a store for reading (path: argument > $SOFTLAB_STORE > ./softlab-store.sqlite)."""
    return StoreReader(path)
