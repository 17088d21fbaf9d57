"""The monitor on the real engine (in-process): verdicts and questionnaire answers given with keys reach the store."""

import asyncio

import pytest

from conftest import screen_text
import tuifake
from fake_plugins import fake_plugins

runner = pytest.importorskip("softlab.engine.runner", reason="the engine is not there yet")


@pytest.fixture
def pm():
    with fake_plugins(tuifake, "tuifake") as m:
        yield m


async def wait_for(pilot, predicate, deadline_s=30.0):
    """Let the app run until predicate() holds (a deadline guards against a hang; it asserts nothing on time)."""
    loop = asyncio.get_running_loop()
    end = loop.time() + deadline_s
    while loop.time() < end:
        pilot.app.refresh_model()
        await pilot.pause(0.05)
        if predicate():
            return True
    return predicate()


async def test_verdicts_and_questionnaires_reach_the_store(tmp_path, pm):
    from softlab.protocol.loader import load_protocol
    from softlab.store.read import read_store
    from softlab.tui.app import SoftlabApp
    from softlab.tui.screens import QuestionnaireScreen, VerdictScreen
    from softlab.tui.sources import LiveSource

    path = tmp_path / "p.yaml"
    path.write_text(tuifake.protocol_text(ticks=50, reps=1, operator=True, questionnaire=True, human=True))
    loaded = load_protocol(path, pm=pm)
    store = tmp_path / "s.sqlite"
    handle = runner.start_run(loaded, store=store, pm=pm, headless=False)
    app = SoftlabApp(LiveSource(handle), participant_view=False)
    verdicts, answers = {}, []
    try:
        async with app.run_test(size=(80, 24)) as pilot:
            while handle.state not in ("done", "stopped", "aborted", "failed"):
                assert await wait_for(
                    pilot,
                    lambda: isinstance(app.screen, (VerdictScreen, QuestionnaireScreen))
                    or handle.state in ("done", "failed"),
                ), screen_text(app)
                screen = app.screen
                if isinstance(screen, VerdictScreen):
                    ok = screen.index % 2 == 0
                    verdicts[screen.index] = ok
                    await pilot.press("y" if ok else "n")
                elif isinstance(screen, QuestionnaireScreen):
                    value = 2 + len(answers)  # 1-based scale point: "down" from the first moves one point
                    screen.query_one("#q0").focus()
                    await pilot.press(*(["down"] * (value - 1)), "enter")
                    await pilot.click("#submit")
                    answers.append(value)
                await pilot.pause()
            assert handle.wait(30) == "done"
            await wait_for(pilot, lambda: app.model.run_over)
            assert "DONE" in screen_text(app)
    finally:
        if handle.state not in ("done", "stopped", "aborted", "failed"):
            handle.stop()
            handle.wait(30)
    assert sorted(verdicts) == [0, 1, 2, 3]
    assert answers == [2, 3]
    with read_store(store) as reader:
        run_id = reader.runs()[0]["id"]
        rows = [r for r in reader.trial_rows(run_id) if r["final"]]
        assert {r["index"]: r["success"] for r in rows} == verdicts
        given = [e["data"]["answers"] for e in reader.events(run_id, kind="questionnaire-answer")]
        assert given == [{"ease": 2}, {"ease": 3}]


async def test_pause_resume_estop_and_stop_keys_on_the_real_engine(tmp_path, pm):
    """p/r pause and resume the engine, `!` puts the rig in its safe state (recorded as an event, the trial's
    record kept), `s` stops the run cleanly and the app leaves once the run has stopped."""
    from softlab.protocol.loader import load_protocol
    from softlab.store.read import read_store
    from softlab.tui.app import SoftlabApp
    from softlab.tui.sources import LiveSource

    path = tmp_path / "p.yaml"
    # real time per state so the run is still going while keys are pressed
    path.write_text(tuifake.protocol_text(ticks=20, wall_s=0.05, reps=20))
    loaded = load_protocol(path, pm=pm)
    store = tmp_path / "s.sqlite"
    handle = runner.start_run(loaded, store=store, pm=pm, headless=False)
    app = SoftlabApp(LiveSource(handle), participant_view=False)
    try:
        async with app.run_test(size=(80, 24)) as pilot:
            assert await wait_for(pilot, lambda: app.model.finished >= 1)
            await pilot.press("p")
            assert await wait_for(pilot, lambda: handle.state == "paused" and app.model.status == "paused")
            assert "PAUSED" in screen_text(app)
            await pilot.press("r")
            assert await wait_for(pilot, lambda: handle.state == "running" and app.model.status == "running")
            await pilot.press("exclamation_mark")
            assert await wait_for(pilot, lambda: any(e.kind == "estop" for e in app.model.events))
            assert "E-STOPPED" in screen_text(app)
            await pilot.press("s")
            assert await wait_for(pilot, lambda: handle.state == "stopped")
            await wait_for(pilot, lambda: not app.is_running, deadline_s=10)
        assert handle.wait(30) == "stopped"
    finally:
        if handle.state not in ("done", "stopped", "aborted", "failed"):
            handle.stop()
            handle.wait(30)
    with read_store(store) as reader:
        run = reader.runs()[0]
        kinds = [e["kind"] for e in reader.events(run["id"])]
        assert run["status"] == "stopped"
        assert {"pause", "resume", "estop", "stop"} <= set(kinds)
        assert run["n_finished"] >= 1
