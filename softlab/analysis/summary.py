"""The `show` document of a run, and the copy of it kept in the store when the run ends.

:func:`summary` builds what ``softlab show`` prints (status counts, the
success table with Wilson intervals, the metric summary, limit hits, control
loops, questionnaires and the method's own tables). It needs pandas: the
trials reach the methods' ``summarize`` as a DataFrame (the method contract),
and importing pandas alone takes longer than the whole command should.

So when ``softlab run`` or ``softlab resume`` finishes a run, :func:`keep`
computes the document once and writes it into the store's ``summaries``
table with a key (:func:`summary_key`) made of everything the document is
computed from:

- the run's row and every one of its trial rows, and the count and last id
  of its events (all read with SQL: no pandas), so a resumed run, a
  verdict given afterwards or any other change of the record is a miss;
- the source files of softlab and of the method plugin's package, and the
  installed distributions (softlab.plugin_cache's keys), so new code is a
  miss too.

:func:`load` returns the stored document only when its key is the key
computed now; otherwise (no copy, another key, a copy that does not parse,
damage found while reading) the caller computes it afresh, exactly as
before. The table is derived data, not part of the record: it is created
when first written, readers of older stores simply find none, export leaves
it out, and deleting it loses nothing.
"""

from __future__ import annotations

import hashlib
import json
import math
from typing import Any

FORMAT = 1  # of the stored document; part of the key


def _clean(x):
    """JSON-safe: NaN becomes null, numpy scalars become Python numbers."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        try:
            x = x.item()
        except Exception:
            pass
    if isinstance(x, float) and (math.isnan(x) or math.isinf(x)):
        return None
    return x


def summary(reader, run_id: str, pm=None) -> dict:
    """The `show` document: run, status counts, success table, metric summary and the method's tables."""
    from softlab.analysis.tables import metric_summary, status_counts, success_table

    info = reader.run(run_id, schedule=False)  # the trials table joins the schedule; no need to read all of it
    trials = reader.trials(info["id"])
    out = {
        "run": {k: info[k] for k in ("id", "protocol_name", "protocol_hash", "status", "reason", "seed", "backend",
                                     "started", "ended", "n_trials", "participants", "versions")},
        "counts": status_counts(trials),
        "success": success_table(trials),
        "metrics": metric_summary(trials),
        "limit_hits": len(reader.events(info["id"], kind="limit")),
        "control_loops": _loop_summary(reader.events(info["id"], kind="loop")),
        "questionnaires": _questionnaires(info, reader),
        "method": {},
    }
    try:
        out["method"] = _method_tables(info, trials, pm)
    except Exception as exc:  # a method's optional summary must not hide the run's own tables
        out["method"] = {"error": f"{type(exc).__name__}: {exc}"}
    return out


def _questionnaires(info: dict, reader) -> list[dict]:
    """Percentages per item of the protocol's questionnaires, from the run's answer events."""
    import yaml

    from softlab.analysis.questionnaires import summarize_questionnaires

    try:
        doc = yaml.safe_load(info["protocol_text"]) or {}
    except yaml.YAMLError:  # a damaged record (the reader has noted that its text does not match its hash)
        return []
    qs = (doc.get("questionnaires") if isinstance(doc, dict) else None) or []
    if not qs:
        return []
    return summarize_questionnaires(reader.events(info["id"], kind="questionnaire-answer"), qs)


def _loop_summary(events: list[dict]) -> dict:
    """Wall-clock control loops (real rigs): cycles, deadline misses and the worst lateness (s)."""
    if not events:
        return {}
    d = [e["data"] for e in events]
    return {"loops": len(d), "ticks": int(sum(x.get("ticks", 0) for x in d)),
            "missed_deadlines": int(sum(x.get("missed", 0) for x in d)),
            "max_lateness_s": max(float(x.get("max_lateness", 0.0) or 0.0) for x in d),
            "watchdog": sum(1 for x in d if x.get("stopped_by") == "watchdog")}


def _method_tables(info: dict, trials, pm) -> dict:
    import yaml

    from softlab.protocol.schema import Protocol

    if pm is None:
        from softlab.plugins import get_plugin_manager

        pm = get_plugin_manager()
    protocol = Protocol.model_validate(yaml.safe_load(info["protocol_text"]))
    cls = pm.get("method", protocol.method.plugin).cls
    try:
        method = cls(cls.Options(**protocol.method.options))
    except Exception:  # options a newer plugin no longer accepts: summarize needs no options or devices
        method = cls.__new__(cls)
    tables = method.summarize(trials, protocol) or {}
    return _tables_jsonable(tables)


def _tables_jsonable(tables):
    if hasattr(tables, "to_dict") and hasattr(tables, "columns"):
        return tables.reset_index().to_dict(orient="records")
    if isinstance(tables, dict):
        return {str(k): _tables_jsonable(v) for k, v in tables.items()}
    return tables




# -- the copy kept in the store --------------------------------------------------------------------------
def _method_module(reader, run_id: str, pm) -> str | None:
    """The module of the run's method class, from the plugin registry (the discovery cache: no import)."""
    import yaml

    try:
        doc = yaml.safe_load(reader.run(run_id, schedule=False)["protocol_text"])
        name = doc["method"]["plugin"]
    except Exception:
        return None
    if pm is None:
        from softlab.plugins import get_plugin_manager

        pm = get_plugin_manager()
    try:
        item = pm.get("method", str(name))
    except Exception:
        return None
    where = getattr(item, "_where", None)
    return where[0] if where else getattr(item.cls, "__module__", None)


def summary_key(reader, run_id: str, pm=None) -> str | None:
    """The digest of the run's record and of the code that summarises it (None: no method to key on)."""
    from softlab import __version__
    from softlab import plugin_cache

    module = _method_module(reader, run_id, pm)
    if module is None:
        return None
    code = json.dumps([FORMAT, __version__, plugin_cache.distributions_key(),
                       plugin_cache.sources_key(["softlab", module])])
    return hashlib.sha256((code + reader.record_digest(run_id)).encode()).hexdigest()


def load(reader, run_id: str, pm=None) -> dict | None:
    """The stored `show` document of the run if it is still the one its record and code give, else None."""
    before = len(reader.damage)
    got = reader.kept_summary(run_id)
    if not got:
        return None
    try:
        key = summary_key(reader, run_id, pm)
    except Exception:
        return None
    if key is None or key != got[0] or len(reader.damage) != before:
        return None  # another record, other code, or damage found on the way (the full path reports it)
    try:
        doc = json.loads(got[1])
    except (TypeError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("run", {}).get("id") == run_id else None


def keep(store_path, run_id: str, pm=None) -> bool:
    """Compute the run's `show` document and keep it in the store (True when kept; never raises).

    Called when a run has ended; a failure here (a read-only store, a method
    whose summary fails) costs only speed: ``softlab show`` computes it then.
    """
    from softlab.store.read import read_store
    from softlab.store.writer import keep_summary

    try:
        with read_store(store_path) as reader:
            key = summary_key(reader, run_id, pm)
            if key is None or reader.damage:
                return False
            doc = summary(reader, run_id, pm)
            if reader.damage:
                return False
        keep_summary(store_path, run_id, key, json.dumps(_clean(doc), default=str))
        return True
    except Exception:  # sqlite3.Error included: a store that cannot take the copy is only slower to show
        return False
