"""Key hints come from Textual's Footer and the bindings: on every screen (the run screen in its views, the
read-only monitor, each modal) the footer shows exactly the keys that work there, and follows the run."""

import pytest
from textual.widgets import Footer
from textual.widgets._footer import FooterKey

from fakes import FakeHandle
from softlab.tui.app import SoftlabApp
from softlab.tui.screens import (NoteScreen, PromptScreen, QuestionnaireScreen, QuitScreen, StreamsScreen,
                                 VerdictScreen)
from softlab.tui.sources import LiveSource, StoreSource

SIZE = (80, 24)


async def settle(pilot):
    pilot.app.refresh_model()
    await pilot.pause()
    await pilot.pause()  # the footer rebuilds itself after a refresh


def footer_keys(screen) -> dict[str, str]:
    """Action -> the key the footer shows for it (one per action)."""
    (footer,) = screen.query(Footer)  # one footer per screen
    return {k.action: k.key for k in footer.query(FooterKey)}


def working_keys(screen) -> dict[str, set[str]]:
    """Action -> its keys, of the bindings the screen acts on now and that are meant to be shown (Textual's
    own view of them)."""
    out: dict[str, set[str]] = {}
    for key, active in screen.active_bindings.items():
        if active.binding.show and active.enabled:
            out.setdefault(active.binding.action, set()).add(key)
    return out


def assert_footer_is_true(app) -> set[str]:
    """The footer shows every working action, by one of its keys, and nothing else; returns the keys shown."""
    shown, working = footer_keys(app.screen), working_keys(app.screen)
    name = type(app.screen).__name__
    assert set(shown) == set(working), name
    assert all(shown[action] in working[action] for action in shown), name
    return set(shown.values())


async def test_every_screen_shows_the_keys_that_work_there():
    h = FakeHandle(blinded=False)
    app = SoftlabApp(LiveSource(h), participant_view=False)
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        h.trial(0, success=True)
        await settle(pilot)
        run_keys = assert_footer_is_true(app)
        assert {"exclamation_mark", "p", "a", "s", "n", "t", "b", "q"} <= run_keys
        assert not {"r", "g", "v"} & run_keys  # not paused, no gate, nothing put off

        modals = [
            ("n", NoteScreen, {"escape"}),
            ("q", QuitScreen, {"s", "escape"}),
            ("t", StreamsScreen, {"enter", "escape"}),
        ]
        for key, kind, expected in modals:
            await pilot.press(key)
            await pilot.pause()
            assert isinstance(app.screen, kind)
            keys = assert_footer_is_true(app)
            assert keys == expected and not keys & {"p", "a", "t", "b"}  # the app's keys do not work here
            await pilot.press("escape")
            await pilot.pause()

        h.event("prompt", "Ready?", index=1, id="p-1", prompt="Ready?", choices=["yes", "no"])
        await settle(pilot)
        assert isinstance(app.screen, PromptScreen) and assert_footer_is_true(app) == {"escape"}
        await pilot.press("1")
        await settle(pilot)
        h.event("prompt", "Box id?", index=1, id="p-2", prompt="Box id?")  # typed: the input has the focus
        await settle(pilot)
        assert isinstance(app.screen, PromptScreen) and assert_footer_is_true(app) == {"escape"}
        await pilot.press(*"b7", "enter")
        await settle(pilot)
        h.event("questionnaire", "comfort", data={"id": "questionnaire-c:P01:", "questionnaire": "comfort",
                                                  "participant": "P01", "items": [
                                                      {"id": "e", "text": "Easy?", "type": "likert", "points": 5,
                                                       "anchors": ["no", "yes"]}]})
        await settle(pilot)
        assert isinstance(app.screen, QuestionnaireScreen) and "escape" in assert_footer_is_true(app)
        await pilot.press("escape")  # put off: `v` brings it back, and the footer says so
        await settle(pilot)
        assert "v" in assert_footer_is_true(app)
        h.trial(1, success=None)
        h.event("verdict-needed", "judge trial 1", index=1, data={"index": 1})
        await pilot.press("v")
        await settle(pilot)
        assert isinstance(app.screen, QuestionnaireScreen)
        await pilot.press("escape")
        await settle(pilot)
        assert isinstance(app.screen, VerdictScreen)
        assert assert_footer_is_true(app) == {"y", "n", "escape"}
        await pilot.press("y")
        await settle(pilot)

        await pilot.press("b")  # the participant's view: no plots to pick there
        await settle(pilot)
        assert "t" not in assert_footer_is_true(app)


async def test_the_footer_follows_the_run():
    h = FakeHandle()
    app = SoftlabApp(LiveSource(h), participant_view=False)
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        await settle(pilot)
        await pilot.press("p")  # shown at once, before the engine's pause event comes back
        await settle(pilot)
        keys = assert_footer_is_true(app)
        assert "r" in keys and "p" not in keys
        h.event("pause", "paused")
        h.event("resume", "resumed")  # the documents have the last word
        await settle(pilot)
        keys = assert_footer_is_true(app)
        assert "p" in keys and "r" not in keys

        app.model.phases["training"]["gate"] = {"until": "operator_ready", "max_trials": 4}
        h.publish("trial-start", index=0, attempt=0, spec=h.schedule[0].to_dict())
        await settle(pilot)
        assert "g" in assert_footer_is_true(app)
        await pilot.press("g")
        await settle(pilot)
        assert "g" not in assert_footer_is_true(app)

        h.run_stop("done")
        await settle(pilot)
        keys = assert_footer_is_true(app)
        assert keys == {"exclamation_mark", "b", "q"}  # the run's controls are gone; the E-STOP stays (no stream: no t)
        before = list(h.calls)
        await pilot.press("p", "a", "s", "n")  # hidden keys do nothing
        await pilot.pause()
        assert h.calls == before and not isinstance(app.screen, NoteScreen)


async def test_a_read_only_monitor_shows_no_control_key(tmp_path):
    store_writer = pytest.importorskip("softlab.store.writer")
    store = store_writer.Store(tmp_path / "s.sqlite")
    h = FakeHandle()
    h.bus.subscribe(store.write)
    h.run_start()
    h.trial(0, success=True)
    store.flush()
    app = SoftlabApp(StoreSource(h.run_id, tmp_path / "s.sqlite"), participant_view=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        assert assert_footer_is_true(app) == {"t", "b", "q"}
    store.close()


async def test_asking_which_keys_work_never_fails_while_the_screen_is_built():
    """Textual asks check_action at any time, the footer's first rendering included: a run screen whose
    plots are not there (yet) has no stream to pick and raises nothing."""
    h = FakeHandle()
    app = SoftlabApp(LiveSource(h), participant_view=False)
    async with app.run_test(size=SIZE) as pilot:
        await app.run_screen.query_one("#plots").remove()
        await pilot.pause()
        assert app.run_screen.stream_names() == []
        assert app.check_action("pick_streams", ()) is False
        app.run_screen._fit()  # nothing to size, no error
