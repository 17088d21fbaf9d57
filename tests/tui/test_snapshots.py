"""Snapshot tests at 80×24 (and the operator view at 160×40): the operator view, the participant view, the
verdict, questionnaire and plot-picking modals, and ``softlab monitor`` on a finished run. docs/tui.md shows
these SVG files as its pictures (tests/tui/test_docs_pictures.py checks that every one it names exists).

Deterministic on purpose: a fixed run id, run-clock times from the fake engine, wall times stamped by the
fake engine (live) or a fake store clock (monitor), never the machine's clock.
Update with ``pytest tests/tui/test_snapshots.py --snapshot-update`` after a deliberate change, and look.
"""

from fakes import FakeHandle
from softlab.tui.app import SoftlabApp
from softlab.tui.sources import LiveSource

SIZE = (80, 24)

QUESTIONNAIRE = [
    {"id": "hand", "text": "Which hand did you use?", "type": "categorical", "choices": ["left", "right"]},
    {"id": "ease", "text": "The task was easy.", "type": "likert", "points": 5, "anchors": ["disagree", "agree"]},
    {"id": "feel", "text": "The plate felt", "type": "bipolar", "points": 7, "anchors": ["stiff", "soft"]},
]


def _app(participant_view=False, blinded=True):
    h = FakeHandle(blinded=blinded, wall_pace=10.0)  # 10 s of wall per s of run clock: ETA 1m40s mid-run
    return h, SoftlabApp(LiveSource(h), participant_view=participant_view)


def _mid_run(h):
    h.run_start()
    h.trial(0, success=True)
    h.trial(1, success=False)
    h.trial(2, success=True)
    h.publish("trial-start", index=3, attempt=0, spec=h.schedule[3].to_dict())
    h.publish("state", index=3, state="contact")
    h.event("note", "plate corner lifted briefly", index=3)


async def _refresh(pilot):
    pilot.app.refresh_model()
    await pilot.pause()


def test_operator_view(snap_compare):
    h, app = _app()

    async def before(pilot):
        _mid_run(h)
        await _refresh(pilot)

    assert snap_compare(app, terminal_size=SIZE, run_before=before)


def test_operator_view_at_160_columns(snap_compare):
    h, app = _app()

    async def before(pilot):
        _mid_run(h)
        await _refresh(pilot)

    assert snap_compare(app, terminal_size=(160, 40), run_before=before)


def test_streams_modal(snap_compare):
    h, app = _app()

    async def before(pilot):
        _mid_run(h)
        await _refresh(pilot)
        await pilot.press("t")
        await pilot.pause()

    assert snap_compare(app, terminal_size=SIZE, run_before=before)


def test_participant_view(snap_compare):
    h, app = _app(participant_view=True)

    async def before(pilot):
        _mid_run(h)
        await _refresh(pilot)

    assert snap_compare(app, terminal_size=SIZE, run_before=before)


def test_verdict_modal(snap_compare):
    h, app = _app(blinded=False)

    async def before(pilot):
        _mid_run(h)
        h.publish("trial-stop", index=3, attempt=0, status="done", success=None, outcome="", metrics={},
                  notes="", data={})
        h.event("verdict-needed", "verdict for trial 3?", index=3, data={"index": 3, "id": "verdict-3"})
        await _refresh(pilot)

    assert snap_compare(app, terminal_size=SIZE, run_before=before)


def test_questionnaire_modal(snap_compare):
    h, app = _app(participant_view=True)

    async def before(pilot):
        _mid_run(h)
        h.event("questionnaire", "comfort", data={"id": "questionnaire-comfort:P01:", "questionnaire": "comfort",
                                                  "participant": "P01", "items": QUESTIONNAIRE})
        await _refresh(pilot)

    assert snap_compare(app, terminal_size=SIZE, run_before=before)


def test_monitor_of_a_finished_run_from_the_store(snap_compare, tmp_path, monkeypatch):
    """`softlab monitor` on a stored run: read-only banner, no control keys, the final table."""
    import itertools

    from softlab.store import writer
    from softlab.store.writer import Store
    from softlab.tui.sources import StoreSource

    # the store's wall stamps, one second apart: the elapsed time on screen is the same on every machine
    ticks = itertools.count()

    def wall_now():
        n = next(ticks)
        return f"2026-01-01T00:{n // 60:02d}:{n % 60:02d}+00:00"

    monkeypatch.setattr(writer, "wall_now", wall_now)

    path = tmp_path / "s.sqlite"
    store = Store(path)
    h = FakeHandle()
    h.bus.subscribe(store.write)
    h.run_start()
    for i in range(len(h.schedule)):
        h.trial(i, success=(i % 3 != 0))
    h.run_stop("done")
    store.close()
    app = SoftlabApp(StoreSource(h.run_id, path), participant_view=False)

    async def before(pilot):
        await _refresh(pilot)

    assert snap_compare(app, terminal_size=SIZE, run_before=before)
