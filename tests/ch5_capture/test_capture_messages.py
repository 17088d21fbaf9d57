"""The capture page's messages at the boundary: malformed, oversized, non-finite, out-of-range, replayed and
out-of-order input is refused, and a refused batch leaves the trial's ledger as it was."""

import json

import pytest

from softlab_plugins.sensors.touchscreen import messages as M

T0 = 1.7e12  # page clock, ms since 1970


def batch(seq, samples, trial="t1"):
    return json.dumps({"type": "batch", "trial": trial, "seq": seq, "samples": samples})


def row(t, x=100.0, y=500.0, phase=1, pointer=3, p=0.5):
    return [t, x, y, p, 10.0, 12.0, pointer, phase]


BAD = {
    "not JSON": "{batch",
    "a list": "[1, 2]",
    "no type": '{"trial": "t1"}',
    "unknown type": '{"type": "pause"}',
    "operator's estop": '{"type": "estop"}',
    "NaN": batch(1, [[T0, "NaN", 1, 0.5, 1, 1, 1, 0]]).replace('"NaN"', "NaN"),
    "Infinity": batch(1, [[T0, 1, 1, 0.5, 1, 1, 1, 0]]).replace(f"{T0}", "Infinity", 1),
    "a string coordinate": batch(1, [[T0, "1", 1, 0.5, 1, 1, 1, 0]]),
    "true as a number": batch(1, [[T0, True, 1, 0.5, 1, 1, 1, 0]]),
    "pressure > 1": batch(1, [row(T0, p=1.5, phase=0)]),
    "negative time": batch(1, [row(-1.0, phase=0)]),
    "phase 3": batch(1, [row(T0, phase=3)]),
    "fractional pointer": batch(1, [[T0, 1, 1, 0.5, 1, 1, 1.5, 0]]),
    "short sample": batch(1, [[T0, 1, 1]]),
    "empty batch": batch(1, []),
    "too many samples": batch(1, [row(T0 + i, phase=0 if i == 0 else 1) for i in range(M.MAX_SAMPLES + 1)]),
    "extra key": json.dumps({"type": "done", "trial": "t1", "seq": 1, "admin": True}),
    "seq 0": batch(0, [row(T0, phase=0)]),
    "oversized": json.dumps({"type": "hello", "screen": {}, "pad": "x" * M.MAX_MESSAGE}),
    "hello without dpr": json.dumps({"type": "hello", "screen": {k: 100 for k in M.SCREEN_KEYS if k != "dpr"}}),
    "hello dpr 0": json.dumps({"type": "hello", "screen": {**{k: 100 for k in M.SCREEN_KEYS}, "dpr": 0,
                                                          "scale": 1}}),
    "binary": b"\x00\x01",
    # a JSON integer of 400 digits: a Python int that float() cannot hold (OverflowError, not a refusal)
    "a 400-digit coordinate": batch(1, [[T0, 1, 1, 0.5, 1, 1, 1, 0]]).replace(f"{T0}, 1,", f"{T0}, 1{'0' * 400},", 1),
    "a 400-digit dpr": json.dumps({"type": "hello", "screen": {**{k: 100 for k in M.SCREEN_KEYS}, "dpr": 1,
                                                              "scale": 1}}).replace('"dpr": 1', '"dpr": 1' + "0" * 400),
    "a 400-digit page_ms": '{"type": "sync", "n": 0, "page_ms": 1' + "0" * 400 + "}",
    "a 400-digit pressure": batch(1, [[T0, 1, 1, 1, 1, 1, 1, 0]]).replace(f"{T0}, 1, 1, 1,",
                                                                           f"{T0}, 1, 1, 1{'0' * 400},"),
    "an object as pointer_type": json.dumps({"type": "hello", "pointer_type": {"a": [1]},
                                             "screen": {**{k: 100 for k in M.SCREEN_KEYS}, "dpr": 1, "scale": 1}}),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_messages_are_refused_with_a_reason(name):
    with pytest.raises(M.Refused) as e:
        M.parse(BAD[name])
    assert str(e.value)


def test_a_good_hello_and_batch_parse():
    hello = M.parse(json.dumps({"type": "hello", "screen": {**{k: 100.0 for k in M.SCREEN_KEYS}, "dpr": 3,
                                                           "scale": 1}}))
    assert hello["screen"]["dpr"] == 3.0
    msg = M.parse(batch(1, [row(T0, phase=0), row(T0 + 8), row(T0 + 16, phase=2)]))
    assert [s[0] for s in msg["samples"]] == [T0, T0 + 8, T0 + 16]


def ledger():
    return M.TrialLedger("t1", 390.0, 844.0)


def test_ledger_takes_batches_once_and_in_order():
    led = ledger()
    first = led.accept(M.parse(batch(1, [row(T0, phase=0), row(T0 + 8)])))
    assert [s["stroke"] for s in first] == [0, 0]
    assert led.accept(M.parse(batch(1, [row(T0, phase=0), row(T0 + 8)]))) == []  # replayed: not taken twice
    with pytest.raises(M.Refused, match="out of order"):
        led.accept(M.parse(batch(3, [row(T0 + 30)])))
    second = led.accept(M.parse(batch(2, [row(T0 + 16, phase=2), row(T0 + 40, phase=0), row(T0 + 48)])))
    assert [s["stroke"] for s in second] == [0, 1, 1]
    assert led.seq == 2


@pytest.mark.parametrize("samples, why", [
    ([row(T0, phase=0), row(T0 - 1)], "backwards"),
    ([row(T0, phase=0), row(T0 + 1, x=5000.0)], "off the canvas"),
    ([row(T0, phase=0), row(T0 + 1, y=-900.0)], "off the canvas"),
    ([row(T0, phase=1)], "before touching down"),
    ([row(T0, phase=0, pointer=3), row(T0 + 1, pointer=4)], "before touching down"),
])
def test_a_refused_batch_changes_nothing(samples, why):
    led = ledger()
    led.accept(M.parse(batch(1, [row(T0 - 10, phase=0), row(T0 - 5, phase=2)])))
    before = (led.seq, led.last_t, led.stroke, set(led.down))
    with pytest.raises(M.Refused, match=why):
        led.accept(M.parse(batch(2, samples)))
    assert (led.seq, led.last_t, led.stroke, set(led.down)) == before


def test_done_needs_every_batch_and_a_touch():
    led = ledger()
    with pytest.raises(M.Refused, match="before any touch"):
        led.finish(M.parse(json.dumps({"type": "done", "trial": "t1", "seq": 0})))
    led.accept(M.parse(batch(1, [row(T0, phase=0), row(T0 + 5, phase=2)])))
    with pytest.raises(M.Refused, match="another trial"):
        led.finish(M.parse(json.dumps({"type": "done", "trial": "t0", "seq": 1})))
    with pytest.raises(M.Refused, match="last taken"):
        led.finish(M.parse(json.dumps({"type": "done", "trial": "t1", "seq": 2})))
    assert led.finish(M.parse(json.dumps({"type": "done", "trial": "t1", "seq": 1}))) is True
    with pytest.raises(M.Refused, match="after done"):
        led.accept(M.parse(batch(2, [row(T0 + 9, phase=0)])))


def test_the_pages_window_bounds_the_touches_when_wider_than_a_canvas_around_it():
    # a landscape tablet: the canvas (scale 0.97) centred 400 CSS px from the window's left edge
    screen = {**{k: 100.0 for k in M.SCREEN_KEYS}, "inner_w": 1180.0, "inner_h": 820.0, "canvas_left": 400.0,
              "canvas_top": 0.0, "scale": 0.97, "dpr": 2.0}
    led = M.TrialLedger("t1", 390.0, 844.0, screen=screen)
    edge = -400.0 / 0.97  # the window's left edge, figure px: beyond one canvas' width
    got = led.accept(M.parse(batch(1, [row(T0, phase=0), row(T0 + 8, x=edge), row(T0 + 16, x=(1180 - 400) / 0.97)])))
    assert [s["x"] for s in got][1] == pytest.approx(edge)
    with pytest.raises(M.Refused, match="off the canvas"):  # beyond the window is no touch on this page
        led.accept(M.parse(batch(2, [row(T0 + 24, x=edge - 100.0)])))


def test_each_sample_belongs_to_its_own_pointers_stroke():
    # a second finger down while the first still moves: the first finger's later samples stay in its stroke
    led = ledger()
    got = led.accept(M.parse(batch(1, [row(T0, phase=0, pointer=1), row(T0 + 1, phase=0, pointer=2),
                                       row(T0 + 2, pointer=1), row(T0 + 3, pointer=2),
                                       row(T0 + 4, phase=2, pointer=1), row(T0 + 5, pointer=2)])))
    assert [s["stroke"] for s in got] == [0, 1, 0, 1, 0, 1]
    more = led.accept(M.parse(batch(2, [row(T0 + 6, phase=0, pointer=1), row(T0 + 7, phase=2, pointer=2)])))
    assert [s["stroke"] for s in more] == [2, 1]
    with pytest.raises(M.Refused, match="before touching down"):  # lifted: pointer 2 has no stroke now
        led.accept(M.parse(batch(3, [row(T0 + 8, pointer=2)])))


# every field of every message the page may send, each replaced by a value no page should send: the message is
# refused (M.Refused, never another exception) or, where the value happens to be in range, parsed to a finite one
GOOD = {
    "hello": {"type": "hello", "screen": {**{k: 100.0 for k in M.SCREEN_KEYS}, "dpr": 2.0, "scale": 1.0},
              "pointer_type": "touch"},
    "sync": {"type": "sync", "n": 0, "page_ms": T0},
    "done": {"type": "done", "trial": "t1", "seq": 1},
    "batch": {"type": "batch", "trial": "t1", "seq": 1, "samples": [row(T0, phase=0)]},
}
WILD = ["NaN", "Infinity", "-Infinity", "1e400", "-1e400", "1" + "0" * 400, "-1" + "0" * 400, "-1", "-1e300",
        "1e300", "0", '"1"', '""', "null", "true", "false", "[]", "{}", '"' + "x" * 5000 + '"', "1.5", "-0.0"]


def fields(kind):
    """(path, setter) for every field of GOOD[kind]: a path into the object, where a raw JSON value goes."""
    msg = GOOD[kind]
    out = [(k,) for k in msg if k not in ("screen", "samples")]
    out += [("screen", k) for k in msg.get("screen", {})]
    out += [("samples", 0, i) for i in range(len(M.SAMPLE_FIELDS))] if kind == "batch" else []
    return out


def with_raw(kind, path, raw):
    msg = json.loads(json.dumps(GOOD[kind]))
    node = msg
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = "@@RAW@@"
    return json.dumps(msg).replace('"@@RAW@@"', raw)


@pytest.mark.parametrize("kind", sorted(GOOD))
def test_every_field_of_every_message_takes_any_value_without_escaping(kind):
    for path in fields(kind):
        for raw in WILD:
            text = with_raw(kind, path, raw)
            try:
                msg = M.parse(text)
            except M.Refused:
                continue
            # accepted: every number in it is finite, and a batch still meets the ledger (refused or taken)
            flat = json.dumps(msg, allow_nan=False)  # raises ValueError on NaN/inf
            assert flat
            if kind == "batch":
                try:
                    M.TrialLedger("t1", 390.0, 844.0).accept(msg)
                except M.Refused:
                    pass
