"""The store writer's and the bus's per-document fast paths give exactly what the plain code gave.

The event path was made cheaper (benchmarks/bench_events_vs_sqlite.py): the
data's JSON through a C encoder made once, the wall-clock text formatted once
per millisecond, a copy-on-write subscriber tuple in the bus. What is stored
must not change: the same JSON text, the same ISO 8601 form, the same fan-out.
"""

import json
import sqlite3
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest

from softlab.engine.bus import Bus
from softlab.store import writer
from softlab.store.writer import Store, _json, _json_default, wall_now


def _plain(value):
    return json.dumps(value, default=_json_default, sort_keys=True)


def _random_value(rng, depth=0):
    pick = rng.integers(0, 9 if depth < 3 else 6)
    if pick == 0:
        return float(rng.normal() * 10.0 ** int(rng.integers(-5, 6)))
    if pick == 1:
        return int(rng.integers(-10**6, 10**6))
    if pick == 2:
        return "".join(rng.choice(list("ab\"\\\n é€\t"), size=int(rng.integers(0, 6))))
    if pick == 3:
        return [None, True, False][int(rng.integers(0, 3))]
    if pick == 4:
        return np.float64(rng.normal())
    if pick == 5:
        return [float("nan"), float("inf"), -float("inf")][int(rng.integers(0, 3))]
    if pick == 6:
        return [_random_value(rng, depth + 1) for _ in range(int(rng.integers(0, 4)))]
    if pick == 7:
        return tuple(_random_value(rng, depth + 1) for _ in range(int(rng.integers(0, 3))))
    return {f"k{int(rng.integers(0, 50))}": _random_value(rng, depth + 1) for _ in range(int(rng.integers(0, 5)))}


def test_event_json_is_the_plain_json_text():
    rng = np.random.default_rng(20261218)
    for _ in range(2000):
        value = {f"k{i}": _random_value(rng) for i in range(int(rng.integers(0, 6)))}
        assert _json(value) == _plain(value)
    for value in ({}, [], "x", 1.5, {"a": np.arange(3), "p": Path("a/b"), "s": {2}, "o": object}):
        assert _json(value) == _plain(value)


def test_event_json_still_refuses_what_json_refuses_and_recovers():
    loop: dict = {}
    loop["me"] = loop
    with pytest.raises(ValueError, match="Circular"):
        _json(loop)
    with pytest.raises(TypeError):
        _json({(1, 2): 3})  # a non-string key, as json.dumps
    # the encoder was rebuilt: a valid value afterwards is encoded as before (no stale markers)
    assert _json({"a": [1, 2]}) == '{"a": [1, 2]}'


def test_wall_now_has_the_isoformat_form_and_the_current_time():
    before = datetime.now(timezone.utc)
    text = wall_now()
    after = datetime.now(timezone.utc)
    t = datetime.fromisoformat(text)
    assert text == t.isoformat(timespec="milliseconds")  # the same form: ms and +00:00
    assert text.endswith("+00:00") and len(text.split(".")[1]) == len("123+00:00")
    assert before.replace(microsecond=before.microsecond // 1000 * 1000) <= t <= after


def test_wall_now_changes_with_the_millisecond(monkeypatch):
    clock = iter([1.0, 1.0004, 1.0011, 1.0011, 61.25])
    monkeypatch.setattr(writer.time, "time", lambda: next(clock))
    got = [wall_now() for _ in range(5)]
    assert got == ["1970-01-01T00:00:01.000+00:00", "1970-01-01T00:00:01.000+00:00",
                   "1970-01-01T00:00:01.001+00:00", "1970-01-01T00:00:01.001+00:00",
                   "1970-01-01T00:01:01.250+00:00"]


def test_events_rows_stored_as_before(tmp_path):
    """An event document becomes the row it always was (JSON data, wall text)."""
    path = tmp_path / "s.sqlite"
    store = Store(path)
    data = {"value": 1.25, "arr": np.array([1.0, 2.0]), "z": "é"}
    store.write({"type": "event", "run": "r", "t": 0.5, "index": 3, "attempt": 0, "kind": "reading",
                 "message": "m", "data": data})
    store.write({"type": "event", "run": "r", "t": 0.75, "index": None, "attempt": None, "kind": "note",
                 "message": "", "data": {}})
    store.flush()
    store.close()
    con = sqlite3.connect(path)
    rows = con.execute("SELECT run, idx, attempt, t, wall, kind, message, data FROM events ORDER BY t").fetchall()
    con.close()
    assert [r[:4] + r[5:] for r in rows] == [
        ("r", 3, 0, 0.5, "reading", "m", _plain(data)), ("r", None, None, 0.75, "note", "", "{}")]
    for r in rows:
        datetime.fromisoformat(r[4])


def test_bus_fan_out_subscribe_unsubscribe_and_a_broken_subscriber():
    bus = Bus()
    got: list = []
    stop_a = bus.subscribe(lambda d: got.append(("a", d["n"])))

    def broken(d):
        raise RuntimeError("boom")

    bus.subscribe(broken)

    def late(d):  # subscribes another one while the bus is publishing: seen from the next document on
        if d["n"] == 0:
            bus.subscribe(lambda d2: got.append(("c", d2["n"])))

    bus.subscribe(late)
    bus.publish({"n": 0})
    bus.publish({"n": 1})
    stop_a()
    stop_a()  # twice is harmless
    bus.publish({"n": 2})
    assert got == [("a", 0), ("a", 1), ("c", 1), ("c", 2)]
    assert len(bus.errors) == 1 and "RuntimeError: boom" in bus.errors[0]
    assert broken not in bus._subs and late in bus._subs


def _event(i, kind="reading"):
    return {"type": "event", "run": "r", "t": float(i), "index": 0, "attempt": 0, "kind": kind, "message": "",
            "data": {"i": i}}


def test_an_event_is_buffered_while_a_flush_holds_the_connection(tmp_path):
    """The engine thread appends without waiting for the flusher's transaction (the connection's lock)."""
    import threading

    store = Store(tmp_path / "s.sqlite")
    held, release, done = threading.Event(), threading.Event(), threading.Event()

    def flusher_in_progress():
        with store._lock:  # what a flush holds while SQLite writes
            held.set()
            release.wait(30)

    t = threading.Thread(target=flusher_in_progress)
    t.start()
    held.wait(30)
    w = threading.Thread(target=lambda: (store.write(_event(1)), done.set()))
    w.start()
    finished = done.wait(10)  # a deadlock guard, not a timing: before, the write waited for the lock
    release.set()
    t.join(30)
    w.join(30)
    assert finished, "a non-urgent event waited for the connection's lock"
    store.close()
    con = sqlite3.connect(tmp_path / "s.sqlite")
    assert con.execute("SELECT COUNT(*) FROM events").fetchone()[0] == 1
    con.close()


def test_appends_racing_with_flushes_lose_nothing_and_keep_their_order(tmp_path):
    import threading

    store = Store(tmp_path / "s.sqlite")
    n = 20_000
    stop = threading.Event()

    def flushes():
        while not stop.is_set():
            store.flush()

    f = threading.Thread(target=flushes)
    f.start()
    for i in range(n):
        store.write(_event(i))
    stop.set()
    f.join(30)
    store.close()
    con = sqlite3.connect(tmp_path / "s.sqlite")
    ts = [r[0] for r in con.execute("SELECT t FROM events ORDER BY rowid")]
    con.close()
    assert ts == [float(i) for i in range(n)]
