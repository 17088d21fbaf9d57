"""A request the run's state machine refuses (softlab.states) reaches the operator as a notification, never a crash."""

import pytest

import tuifake
from fake_plugins import fake_plugins

runner = pytest.importorskip("softlab.engine.runner", reason="the engine is not there yet")


@pytest.fixture
def pm():
    with fake_plugins(tuifake, "tuifake") as m:
        yield m


async def test_a_refused_request_is_shown_as_a_notification_and_logged(tmp_path, pm):
    from softlab.protocol.loader import load_protocol
    from softlab.tui.app import SoftlabApp
    from softlab.tui.sources import LiveSource

    path = tmp_path / "p.yaml"
    path.write_text(tuifake.protocol_text(ticks=5, reps=1))
    handle = runner.start_run(load_protocol(path, pm=pm), store=tmp_path / "s.sqlite", pm=pm)
    assert handle.wait(30) == "done"
    app = SoftlabApp(LiveSource(handle), participant_view=False)
    shown = []
    async with app.run_test(size=(80, 24)) as pilot:
        app.notify = lambda message, **kw: shown.append((message, kw.get("severity")))
        # the keys are hidden once the run is over; the call sites still meet a refusal from a late key press
        assert app._send("pause") is False
        assert app._send("note", "too late") is False
        await pilot.pause()
    assert shown == [("pause refused: cannot pause: the run is done", "warning"),
                     ("note refused: cannot add a note: the run is done", "warning")]
    assert [e.message for e in app.model.events if e.kind == "refused"] == [
        "pause: cannot pause: the run is done", "note: cannot add a note: the run is done"]
    assert handle.state == "done"
