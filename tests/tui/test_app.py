"""The app driven with Pilot: keys, verdicts, prompts and questionnaire answers reach the engine handle."""

import pytest

from conftest import screen_text
from fakes import BLINDED_LEVELS, FakeHandle
from softlab.tui.app import SoftlabApp
from softlab.tui.screens import NoteScreen, PromptScreen, QuestionnaireScreen, QuitScreen, VerdictScreen
from softlab.tui.sources import LiveSource

SIZE = (80, 24)


def make(blinded=True, participant_view=False):
    h = FakeHandle(blinded=blinded)
    app = SoftlabApp(LiveSource(h), participant_view=participant_view)
    return h, app


async def settle(pilot):
    pilot.app.refresh_model()
    await pilot.pause()


async def test_operator_keys_reach_the_handle():
    h, app = make()
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        await settle(pilot)
        app.model.phases["training"]["gate"] = {"until": "operator_ready", "max_trials": 4}  # g needs a gate
        h.publish("trial-start", index=0, attempt=0, spec=h.schedule[0].to_dict())
        await settle(pilot)
        await pilot.press("p", "r", "a", "g")
        await pilot.press("n")
        assert isinstance(app.screen, NoteScreen)
        await pilot.press(*"gripper slipped", "enter")
        await pilot.pause()
    assert h.calls == [("pause",), ("resume",), ("abort_trial",), ("ready",), ("note", "gripper slipped")]


async def test_emergency_stop_is_always_reachable_and_shown():
    """`!` on the main screen; F12 (priority) even while typing a note, where `!` is only a character."""
    h, app = make()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("exclamation_mark")
        await pilot.pause()
        assert "E-STOPPED" in screen_text(app)
        await pilot.press("n", "h", "i", "exclamation_mark")
        assert isinstance(app.screen, NoteScreen)
        await pilot.press("f12")
        await pilot.pause()
        assert app.screen.query_one("#note").value == "hi!"
        await pilot.press("enter")
        await pilot.pause()
    assert h.calls == [("emergency_stop",), ("emergency_stop",), ("note", "hi!")]


async def test_stop_key_stops_the_run_and_leaves_when_it_has_stopped():
    h, app = make()
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        await settle(pilot)
        await pilot.press("s")
        assert h.calls == [("stop",)]
        assert app.is_running
        h.run_stop("stopped")
        await settle(pilot)
        await pilot.pause()
    assert app.return_code == 0


async def test_quit_while_running_asks_and_can_stop_cleanly():
    h, app = make()
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        await settle(pilot)
        await pilot.press("q")
        assert isinstance(app.screen, QuitScreen)
        await pilot.press("escape")
        assert not isinstance(app.screen, QuitScreen) and h.calls == []
        await pilot.press("q", "s")
        await pilot.pause()
        assert h.calls == [("stop",)]
        h.run_stop("stopped")
        await settle(pilot)


async def test_verdict_needed_opens_a_modal_and_the_answer_reaches_the_handle():
    h, app = make(blinded=False)
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        h.trial(0, success=None)
        h.event("verdict-needed", "judge trial 0", index=0, data={"index": 0})
        h.trial(1, success=None)
        h.event("verdict-needed", "judge trial 1", index=1, data={"index": 1})
        await settle(pilot)
        assert isinstance(app.screen, VerdictScreen) and app.screen.index == 0
        await pilot.press("n")
        await pilot.pause()
        assert isinstance(app.screen, VerdictScreen) and app.screen.index == 1
        await pilot.press("escape")  # later: stays pending, does not pop up again by itself
        await settle(pilot)
        assert not isinstance(app.screen, VerdictScreen)
        await pilot.press("v")
        await pilot.pause()
        assert isinstance(app.screen, VerdictScreen)
        await pilot.press("y")
        await settle(pilot)
        table = {(r.phase, r.label): r for r in app.model.cell_rows()}
    assert h.calls == [("verdict", 0, False), ("verdict", 1, True)]
    assert table[("training", "extended_patch")].judged == 1


async def test_prompt_choice_by_number_reaches_the_handle():
    h, app = make()
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        h.event("prompt", "Is the object in place?", index=0, id="p-1", prompt="Is the object in place?",
                choices=["yes", "no", "retry"], default="yes")
        await settle(pilot)
        assert isinstance(app.screen, PromptScreen)
        assert "Is the object in place?" in screen_text(app)
        await pilot.press("3")
        await pilot.pause()
    assert h.calls == [("answer", "p-1", "retry")]


async def test_free_text_prompt():
    h, app = make()
    async with app.run_test(size=SIZE) as pilot:
        h.event("prompt", "Object id?", id="p-2", prompt="Object id?", choices=None, default=None)
        await settle(pilot)
        await pilot.press(*"box7", "enter")
        await pilot.pause()
    assert h.calls == [("answer", "p-2", "box7")]


QUESTIONNAIRE = [
    {"id": "hand", "text": "Which hand did you use?", "type": "categorical", "choices": ["left", "right"]},
    {"id": "ease", "text": "The task was easy.", "type": "likert", "points": 5,
     "anchors": ["disagree", "agree"]},
    {"id": "feel", "text": "The plate felt", "type": "bipolar", "points": 7, "anchors": ["stiff", "soft"]},
    {"id": "comment", "text": "Anything else?", "type": "text"},
]


async def test_questionnaire_answers_reach_the_handle_and_missing_items_are_named():
    """Scale answers are 1-based positions: Likert 4 of 5, bipolar 2 of 7; a categorical answer is its label."""
    h, app = make()
    async with app.run_test(size=(80, 40)) as pilot:
        h.event("questionnaire", "end of participant", id="q-P01", questionnaire="comfort", participant="P01",
                items=QUESTIONNAIRE)
        await settle(pilot)
        assert isinstance(app.screen, QuestionnaireScreen)
        # keyboard only, as an operator would: focus a scale, move along it, Enter picks
        app.screen.query_one("#q0").focus()
        await pilot.press("down", "enter", "tab", "down", "down", "down", "enter")
        await pilot.click("#submit")
        await pilot.pause()
        assert "Please answer: feel" in screen_text(app)
        assert h.calls == []
        app.screen.query_one("#q2").focus()
        await pilot.press("down", "enter", "tab", *"fine")
        await pilot.click("#submit")
        await pilot.pause()
        assert not isinstance(app.screen, QuestionnaireScreen)
    assert h.calls == [("answer", "q-P01", {"hand": "right", "ease": 4, "feel": 2, "comment": "fine"})]


async def test_questionnaire_fits_80x24_and_scrolls():
    h, app = make()
    async with app.run_test(size=SIZE) as pilot:
        h.event("questionnaire", "", id="q-1", questionnaire="comfort", participant="P01", items=QUESTIONNAIRE)
        await settle(pilot)
        text = screen_text(app)
        assert "comfort — participant P01" in text and "Submit" in text


async def test_participant_view_never_shows_blinded_level_names():
    """Everything a participant can see (title, panel, footer, a prompt naming a level) holds no blinded level."""
    h, app = make(blinded=True, participant_view=None)  # blinded protocols start in the participant view
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        h.trial(0)
        h.trial(1, success=False)
        h.publish("trial-start", index=2, attempt=0, spec=h.schedule[2].to_dict())
        h.publish("state", index=2, state="contact")
        h.event("note", "extended_patch felt faster")
        await settle(pilot)
        assert app.run_screen.participant_view
        seen = [screen_text(app)]
        h.event("prompt", "Ready for the extended_patch trial?", id="p-9", prompt="Ready for the extended_patch trial?",
                choices=["yes", "no"])
        await settle(pilot)
        assert isinstance(app.screen, PromptScreen)
        seen.append(screen_text(app))
        await pilot.press("1")
        await pilot.pause()
        seen.append(screen_text(app))
        for text in seen:
            assert "Trial 3 of 8" in seen[0]
            for level in BLINDED_LEVELS:
                assert level not in text.lower(), text
        assert "condition K7" in seen[0]
        # the operator's view (toggle) shows both names and codes
        await pilot.press("b")
        await settle(pilot)
        operator = screen_text(app)
        assert "extended_patch" in operator and "K7" in operator
        assert "extended_patch felt faster" in operator


async def test_unblinded_protocol_starts_in_operator_view():
    h, app = make(blinded=False, participant_view=None)
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        await settle(pilot)
        assert not app.run_screen.participant_view
        assert "pick_place_demo" in screen_text(app)


async def test_samples_are_plotted_after_decimation():
    h, app = make(blinded=False)
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        h.trial(0, duration=3.0)
        await settle(pilot)
        plot = app.run_screen.query_one("#plot-ft")
        assert plot.columns == ["t", "fx", "fy", "fz"]
        assert 0 < plot.rows.shape[0] <= 320
        text = screen_text(app)
        # the legend: each series with its latest value (the last row kept) and the stream's unit
        last = plot.rows[-1]
        assert f"■ fx {last[1]:.3g} N  ■ fy {last[2]:.3g} N  ■ fz {last[3]:.3g} N" in text and "t (s)" in text
        assert any(0x2800 < ord(ch) <= 0x28FF for ch in text)


async def test_emergency_stop_works_over_a_modal():
    h, app = make(blinded=False)
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        h.trial(0, success=None)
        h.event("verdict-needed", "judge", index=0, data={"index": 0})
        await settle(pilot)
        assert isinstance(app.screen, VerdictScreen)
        await pilot.press("exclamation_mark")
        await pilot.press("f12")
        await pilot.pause()
        assert isinstance(app.screen, VerdictScreen)  # the verdict is still to be given
    assert h.calls == [("emergency_stop",), ("emergency_stop",)]


async def test_user_text_with_brackets_is_shown_as_written():
    """Codes, prompts and notes are plain text: "[Q2]" or "[b]" must not be taken for markup."""
    h, app = make(blinded=True)
    async with app.run_test(size=SIZE) as pilot:
        h.run_start()
        h.publish("trial-start", index=1, attempt=0, spec=h.schedule[1].to_dict())
        await settle(pilot)
        assert "method=single_patch [Q2]" in screen_text(app)
        h.event("prompt", "Press [b] now?", id="p-3", prompt="Press [b] now?", choices=["[ok]", "no"])
        await settle(pilot)
        text = screen_text(app)
        assert "Press [b] now?" in text and "1 [ok]" in text
