"""The run model and the feed, without textual: what the monitor shows is a function of the documents."""

import threading

import numpy as np
import pytest

from fakes import BLINDED_LEVELS, CODES, FakeHandle
from softlab.tui.feed import LiveFeed, StreamTap
from softlab.tui.model import REDACTED, RunModel
from softlab.tui.sources import LiveSource


def _model_after(handle_actions) -> tuple[RunModel, FakeHandle]:
    h = FakeHandle()
    src = LiveSource(h)
    model = RunModel()
    src.prime(model)
    handle_actions(h)
    model.apply_all(src.drain())
    return model, h


class FakeWall:
    """A wall clock the test moves by hand."""

    def __init__(self, t=1_000.0):
        self.t = t

    def __call__(self):
        return self.t


def test_progress_and_eta_come_from_the_wall_clock_pace():
    """Trials of 2 s of run clock that take 30 s of wall time each: 2 done of 8 → ETA 6 × 30 s, not 6 × 2 s."""
    h = FakeHandle()
    src = LiveSource(h)
    wall = FakeWall()
    model = RunModel(wall=wall)
    src.prime(model)
    h.run_start()
    model.apply_all(src.drain())
    for i in range(2):
        h.publish("trial-start", index=i, attempt=0, spec=h.schedule[i].to_dict())
        model.apply_all(src.drain())
        wall.t += 30.0
        h.t += 2.0
        h.publish("trial-stop", index=i, attempt=0, status="done", success=True, outcome="", metrics={},
                  notes="", data={})
        model.apply_all(src.drain())
    h.publish("trial-start", index=2, attempt=0, spec=h.schedule[2].to_dict())
    model.apply_all(src.drain())
    assert model.total == 8
    assert model.finished == 2
    assert model.current_number == 3
    assert model.pace() == 2.0 and model.pace_text() == "2.0/min"  # 2 trials in 60 s of wall
    assert model.eta() == 180.0  # 6 left at 2 a minute
    assert model.eta_text() == "3m00s"
    assert model.wall_elapsed_text() == "1m00s" and model.elapsed_text() == "4s"
    assert model.phase == "test" and model.participant == "P01"


def test_eta_of_a_fast_simulation_follows_the_wall_not_the_run_clock():
    """A simulation 1000× faster than real time: 10 trials of 200 s run clock in 2 s of wall → 90 left take 18 s."""
    model = RunModel(wall=FakeWall(0.0))
    model.apply({"type": "run-start", "run": "r", "t": 0.0, "schedule": [{"index": i} for i in range(100)]})
    for i in range(10):
        model.apply({"type": "trial-start", "t": 200.0 * i, "index": i, "spec": {}, "wall": 50.0 + 0.2 * i})
        model.apply({"type": "trial-stop", "t": 200.0 * (i + 1), "index": i, "status": "done", "success": True,
                     "wall": 50.0 + 0.2 * (i + 1)})
    assert model.eta() == pytest.approx(18.0)
    assert model.elapsed_text() == "33m20s"  # the run clock says 2000 s went by


def test_eta_is_unknown_before_a_trial_ends_and_zero_when_the_run_is_over():
    model = RunModel(wall=FakeWall())
    model.apply({"type": "run-start", "run": "r", "t": 0.0, "schedule": [{"index": 0}, {"index": 1}]})
    model.apply({"type": "trial-start", "t": 0.0, "index": 0, "spec": {}})
    assert model.eta() is None and model.eta_text() == "--"
    assert model.pace() is None and model.pace_text() == "--"
    model.apply({"type": "run-stop", "t": 1.0, "status": "done"})
    assert model.eta() == 0.0


def test_method_state_follows_state_documents():
    def act(h):
        h.run_start()
        h.publish("trial-start", index=0, attempt=0, spec=h.schedule[0].to_dict())
        for s in ("approach", "contact", "close", "lift"):
            h.publish("state", index=0, state=s)

    model, _ = _model_after(act)
    assert model.method_state == "lift"


def test_success_table_fills_per_cell_and_verdicts_update_it():
    """Cells are (phase, levels); an operator verdict (event 'verdict') fills a trial judged None."""

    def act(h):
        h.run_start()
        h.trial(0, success=True)
        h.trial(1, success=None)
        h.trial(2, success=False)

    model, h = _model_after(act)
    rows = {(r.phase, r.label): r for r in model.cell_rows()}
    ep = rows[("training", "extended_patch [K7]")]
    sp = rows[("training", "single_patch [Q2]")]
    assert (ep.successes, ep.judged, ep.trials, ep.planned) == (1, 1, 1, 2)
    assert (sp.successes, sp.judged, sp.trials) == (0, 0, 1)
    assert [r.id for r in model.requests] == []
    model.apply({"type": "event", "run": "r", "t": 9.0, "index": 1, "kind": "verdict-needed", "message": "",
                 "data": {"index": 1}})
    assert model.next_request().id == "verdict:1"
    model.apply({"type": "event", "run": "r", "t": 9.5, "index": 1, "kind": "verdict", "message": "",
                 "data": {"index": 1, "success": True}})
    assert model.next_request() is None
    sp = {(r.phase, r.label): r for r in model.cell_rows()}[("training", "single_patch [Q2]")]
    assert (sp.successes, sp.judged) == (1, 1)


def test_participant_labels_and_scrub_hide_blinded_levels():
    def act(h):
        h.run_start()
        h.publish("trial-start", index=1, attempt=0, spec=h.schedule[1].to_dict())

    model, _ = _model_after(act)
    labels = " ".join(r.label for r in model.cell_rows(participant_view=True))
    assert all(level not in labels for level in BLINDED_LEVELS)
    assert "K7" in labels and "Q2" in labels
    assert model.participant_condition() == "box: small · condition Q2"
    text = "Now try Single_Patch again; extended_patch next. single_patches stays."
    scrubbed = model.scrub(text)
    assert scrubbed == f"Now try {REDACTED} again; {REDACTED} next. single_patches stays."


def test_cutoff_attempt_is_not_finished_and_rerun_counts_once():
    def act(h):
        h.run_start()
        h.publish("trial-start", index=0, attempt=0, spec=h.schedule[0].to_dict())
        h.publish("trial-stop", index=0, attempt=0, status="cutoff", success=None, outcome="", metrics={},
                  notes="", data={})
        h.trial(0)

    model, _ = _model_after(act)
    assert model.finished == 1


def test_tap_decimates_a_1khz_stream_and_keeps_spacing_across_chunks():
    """1 kHz, 5 s window, 250 points → stride 20; chunks of 7 rows must still give every 20th row."""
    tap = StreamTap("ft", window_s=5.0, max_points=250)
    t = np.arange(0, 3.0, 1e-3)
    data = np.column_stack([t, np.sin(t)])
    tap.add(["t", "f"], data[:1000], index=0)  # first chunk sets the stride from its rate
    for k in range(1000, len(t), 7):
        tap.add(["t", "f"], data[k : k + 7], index=0)
    assert tap.stride == 20
    cols, rows = tap.window()
    assert cols == ["t", "f"]
    assert np.allclose(np.diff(rows[:, 0]), 0.020)
    assert rows.shape[0] == 150
    tap.add(["t", "f"], data[:10], index=1)  # a new trial starts a new plot
    assert tap.window()[1].shape[0] == 1


def test_feed_strands_nothing_and_runs_no_python_on_the_engine_thread():
    """Many documents from another thread are drained exactly once, in order; the bus's subscriber is
    deque.append itself (a builtin: no Python frame on the engine's thread)."""
    import types

    feed = LiveFeed()
    assert isinstance(feed.append, types.BuiltinFunctionType)
    n = 20000
    got = []
    done = threading.Event()

    def engine():
        for i in range(n):
            feed.append({"type": "event", "i": i})
        done.set()

    th = threading.Thread(target=engine)
    th.start()
    while not done.is_set():
        got.extend(d["i"] for d in feed.drain())
    th.join()
    got.extend(d["i"] for d in feed.drain())
    assert got == list(range(n))
    assert feed.pending() == 0 and not feed.overflowed


def test_a_feed_that_overflows_says_so_and_keeps_the_newest():
    """A stalled UI: the bounded queue drops the oldest documents and the feed reports the overflow."""
    feed = LiveFeed(max_queue=100)
    for i in range(250):
        feed.append({"type": "event", "i": i})
    got = [d["i"] for d in feed.drain()]
    assert feed.overflowed
    assert got == list(range(150, 250))


def test_a_live_source_resynchronises_trials_from_the_store_after_an_overflow():
    """After an overflow the drained documents start with the trials the store holds (idempotent)."""
    src = LiveSource(FakeHandle())
    stored = [{"type": "trial-stop", "run": "r", "t": 1.0, "index": 0, "attempt": 0, "final": True}]
    src._stored_trial_docs = lambda run_id: list(stored)
    src.feed.append({"type": "event", "i": 1})
    assert [d["type"] for d in src.drain()] == ["event"]  # no overflow: nothing re-read
    src.feed.overflowed = True
    src.feed.append({"type": "event", "i": 2})
    assert [d["type"] for d in src.drain()] == ["trial-stop", "event"]


def test_redraw_pacing_keeps_the_ui_cpu_share_under_budget(monkeypatch):
    """Due time = max(1/MAX_REDRAW_HZ, UI CPU since the last redraw / budget) − wall time since it.

    With the clocks replaced, this checks the arithmetic (no timing): 16 ms of UI CPU at a 4 % budget
    means 400 ms between redraws; a cheap UI is held to the MAX_REDRAW_HZ cap instead.
    """
    import softlab.tui.app as appmod

    app = appmod.SoftlabApp(LiveSource(FakeHandle()))
    clock = {"wall": 100.0, "cpu": 5.0}
    monkeypatch.setattr(appmod.time, "monotonic", lambda: clock["wall"])
    monkeypatch.setattr(appmod.time, "thread_time", lambda: clock["cpu"])
    app._last_redraw, app._cpu_at_redraw = 100.0, 5.0
    clock.update(wall=100.05, cpu=5.016)
    assert 0.016 / appmod.UI_CPU_BUDGET > 1 / appmod.MAX_REDRAW_HZ  # the budget, not the cap, decides here
    assert abs(app._redraw_due_in() - (0.016 / appmod.UI_CPU_BUDGET - 0.05)) < 1e-9
    clock.update(wall=100.05, cpu=5.0001)
    assert abs(app._redraw_due_in() - (1 / appmod.MAX_REDRAW_HZ - 0.05)) < 1e-9
    clock.update(wall=101.0)
    assert app._redraw_due_in() < 0
    clock.update(wall=100.05, cpu=9.0)  # seconds of one-off work: still redrawn within MAX_WAIT_S
    assert abs(app._redraw_due_in() - (appmod.MAX_WAIT_S - 0.05)) < 1e-9


def test_a_retried_attempt_does_not_count_as_finished():
    """trial-stop with final=False (fault policy retry) leaves the trial open until its final attempt."""

    def act(h):
        h.run_start()
        h.publish("trial-start", index=0, attempt=0, spec=h.schedule[0].to_dict())
        h.publish("trial-stop", index=0, attempt=0, status="failed", success=None, outcome="fault", metrics={},
                  notes="", data={}, final=False)

    model, h = _model_after(act)
    assert model.finished == 0 and model.current_number == 1
    assert "attempt 0 failed: trying again" in model.events[-1].message
    model.apply({"type": "trial-start", "run": "r", "t": 1.0, "index": 0, "attempt": 1, "spec": h.schedule[0].to_dict()})
    model.apply({"type": "trial-stop", "run": "r", "t": 2.0, "index": 0, "attempt": 1, "status": "done",
                 "success": True, "outcome": "", "final": True})
    assert model.finished == 1


def test_samples_are_decimated_in_the_drain_and_skipped_rows_cost_no_array_work():
    """A 1 kHz stream, one row per document: the drain hands no sample to the model, and only every
    stride-th row is kept."""
    feed = LiveFeed(window_s=5.0, max_points=250)

    class Rows(list):
        """A one-row chunk that records whether anything beyond len() looked at it."""

        touched = 0

        def __array__(self, dtype=None, copy=None):
            Rows.touched += 1
            return np.array(list(self), dtype=float)

    for i in range(5000):
        feed.append({"type": "samples", "stream": "ft", "index": 0, "columns": ["t", "f"],
                     "data": Rows([[i * 1e-3, 1.0]])})
    assert feed.drain() == []
    tap = feed.taps["ft"]
    assert tap.stride == 20 and tap.rows_seen == 5000
    # calibration looks at the first 32 rows; after that only the kept rows (every 20th) are converted
    assert Rows.touched <= 32 + 5000 // 20 + 1
    cols, rows = feed.windows()["ft"]
    assert np.allclose(np.diff(rows[:, 0]), 0.020)


def test_stream_units_come_from_the_protocol_text_a_store_keeps():
    """`softlab monitor` knows units from the stored protocol text alone: a stream's `units` mapping."""
    import yaml

    from fakes import protocol
    from softlab.protocol.schema import Protocol

    data = protocol().model_dump(mode="json", exclude_none=True)
    data["streams"]["ft"]["units"] = {"fx": "N", "fz": "kN"}
    Protocol.model_validate(data)  # the schema takes it
    model = RunModel()
    model.set_protocol_text(yaml.safe_dump(data))
    assert model.stream_units == {"ft": {"fx": "N", "fz": "kN"}}
    assert model.stream_descriptions == {"ft": "plate force (N)"}
    data["streams"]["ft"]["units"] = {"fx": "N" * 17}  # a unit is a short label
    with pytest.raises(Exception, match="at most 16"):
        Protocol.model_validate(data)
