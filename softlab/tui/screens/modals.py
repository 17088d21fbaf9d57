"""Modal screens: operator prompts, questionnaires, verdicts, notes, the quit question and which plots show.

Each dismisses with its answer (or None when put off); the app sends the
answer to the engine through ``EngineControl``. Each has Textual's
``Footer``, so the keys at the bottom are the modal's own, not the app's. Texts pass through ``scrub``
(the identity in the operator's view) so a prompt shown in the participant
view never names a blinded level.

Scale answers (Likert, bipolar) are the 1-based position on the scale.
"""

from __future__ import annotations

from typing import Callable

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.content import Content
from textual.screen import ModalScreen
from textual.widgets import Button, Footer, Input, Label, RadioButton, RadioSet, SelectionList, Static

Scrub = Callable[[str], str]


def _same(text: str) -> str:
    return text


class _Modal(ModalScreen):
    # a modal screen stops the app's ordinary bindings: `!` must still reach the E-STOP (F12 is a priority
    # binding of the app); in a text field the field takes `!` first, so it can still be typed
    BINDINGS = [Binding("exclamation_mark", "app.emergency_stop", "E-STOP", show=False)]
    DEFAULT_CSS = """
    _Modal { align: center middle; }
    _Modal > Vertical { width: 76; max-height: 22; height: auto; border: thick $accent; background: $surface;
                        padding: 0 1; }
    _Modal .title { text-style: bold; width: 1fr; }
    _Modal Horizontal { height: auto; }
    _Modal Button { margin: 0 1 0 0; min-width: 8; }
    """

    def compose(self) -> ComposeResult:
        yield from self.body()
        yield Footer(compact=True)

    def body(self) -> ComposeResult:
        yield from ()


class VerdictScreen(_Modal):
    """The operator judges a trial: y (success) or n (failure); escape puts it off."""

    BINDINGS = [
        Binding("y", "verdict(True)", "Success"),
        Binding("n", "verdict(False)", "Failure"),
        Binding("escape", "later", "Later"),
    ]

    def __init__(self, index: int, what: str = "", scrub: Scrub = _same):
        super().__init__()
        self.index = index
        self.what = scrub(what)

    def body(self) -> ComposeResult:
        with Vertical():
            yield Label(f"Verdict for trial #{self.index}", classes="title")
            if self.what:
                yield Static(Content(self.what))
            yield Static("Did the trial succeed?  [b]y[/b] yes · [b]n[/b] no · [b]esc[/b] later")
            with Horizontal():
                yield Button("Yes (y)", id="yes", variant="success")
                yield Button("No (n)", id="no", variant="error")

    def action_verdict(self, success: bool) -> None:
        self.dismiss(bool(success))

    def action_later(self) -> None:
        self.dismiss(None)

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")


class PromptScreen(_Modal):
    """A method's question to the operator: pick a choice (1-9 or click), or type an answer."""

    BINDINGS = [Binding("escape", "later", "Later")]

    def __init__(self, prompt: str, choices: list[str] | None = None, default: str | None = None,
                 scrub: Scrub = _same):
        super().__init__()
        self.prompt = scrub(prompt)
        self.choices = [str(c) for c in (choices or [])]
        self.default = default
        self.scrub = scrub

    def body(self) -> ComposeResult:
        with Vertical():
            yield Label(Content(self.prompt), classes="title")
            if self.choices:
                with Horizontal():
                    for i, choice in enumerate(self.choices):
                        variant = "primary" if choice == self.default else "default"
                        yield Button(Content(f"{i + 1} {self.scrub(choice)}"), id=f"choice-{i}", variant=variant)
            else:
                yield Input(value=self.default or "", placeholder="answer, then Enter", id="answer")

    def on_key(self, event) -> None:
        if self.choices and event.character and event.character.isdigit():
            k = int(event.character) - 1
            if 0 <= k < len(self.choices):
                event.stop()
                self.dismiss(self.choices[k])

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(self.choices[int(str(event.button.id).split("-")[1])])

    def on_input_submitted(self, event: Input.Submitted) -> None:
        self.dismiss(event.value)

    def action_later(self) -> None:
        self.dismiss(None)


class QuestionnaireScreen(_Modal):
    """Questionnaire items (categorical, Likert, bipolar, text); Submit sends item id -> answer."""

    BINDINGS = [Binding("escape", "later", "Later")]
    DEFAULT_CSS = """
    QuestionnaireScreen VerticalScroll { height: auto; max-height: 16; }
    QuestionnaireScreen RadioSet { layout: horizontal; width: 1fr; height: auto; border: none; padding: 0; }
    QuestionnaireScreen RadioButton { width: auto; padding: 0 1 0 0; }
    QuestionnaireScreen .item { margin: 1 0 0 0; text-style: bold; }
    QuestionnaireScreen .anchors { color: $text-muted; }
    QuestionnaireScreen #missing { color: $error; height: auto; }
    """

    def __init__(self, name: str, items: list[dict], participant: str = "", scrub: Scrub = _same):
        super().__init__()
        self.qname = name
        self.items = [dict(i) for i in items]
        self.participant = participant
        self.scrub = scrub

    def body(self) -> ComposeResult:
        with Vertical():
            who = f" — participant {self.participant}" if self.participant else ""
            yield Label(Content(f"{self.scrub(self.qname)}{who}"), classes="title")
            with VerticalScroll():
                for k, item in enumerate(self.items):
                    yield Static(Content(f"{k + 1}. {self.scrub(str(item.get('text', '')))}"), classes="item")
                    kind = item.get("type")
                    if kind == "text":
                        yield Input(placeholder="answer", id=f"q{k}")
                        continue
                    anchors = [self.scrub(str(a)) for a in (item.get("anchors") or [])]
                    if kind in ("likert", "bipolar") and len(anchors) >= 2:
                        yield Static(Content(f"1 = {anchors[0]}  …  {item.get('points')} = {anchors[-1]}"),
                                     classes="anchors")
                    with RadioSet(id=f"q{k}"):
                        for j, label in enumerate(self._options(item)):
                            yield RadioButton(Content(label), id=f"q{k}-{j}")
            yield Static("", id="missing")
            with Horizontal():
                yield Button("Submit", id="submit", variant="primary")

    def _options(self, item: dict) -> list[str]:
        if item.get("type") == "categorical":
            return [self.scrub(str(c)) for c in item.get("choices") or []]
        return [str(p) for p in range(1, int(item.get("points") or 2) + 1)]

    def answers(self) -> tuple[dict, list[str]]:
        """Item id -> answer, and the ids of items not answered yet."""
        out, missing = {}, []
        for k, item in enumerate(self.items):
            widget = self.query_one(f"#q{k}")
            if isinstance(widget, Input):
                out[item["id"]] = widget.value
                continue
            chosen = widget.pressed_index
            if chosen < 0:
                missing.append(str(item["id"]))
            elif item.get("type") == "categorical":
                out[item["id"]] = str((item.get("choices") or [])[chosen])
            else:
                out[item["id"]] = chosen + 1
        return out, missing

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id != "submit":
            return
        values, missing = self.answers()
        if missing:
            self.query_one("#missing", Static).update(f"Please answer: {', '.join(missing)}")
            return
        self.dismiss(values)

    def action_later(self) -> None:
        self.dismiss(None)


class NoteScreen(_Modal):
    """A free-text note for the run's record."""

    BINDINGS = [Binding("escape", "cancel", "Cancel")]

    def body(self) -> ComposeResult:
        with Vertical():
            yield Label("Note for the record (Enter saves, Esc cancels)", classes="title")
            yield Input(placeholder="note", id="note")

    def on_input_submitted(self, event: Input.Submitted) -> None:
        self.dismiss(event.value.strip() or None)

    def action_cancel(self) -> None:
        self.dismiss(None)


class QuitScreen(_Modal):
    """Leaving while the run is going: stop it cleanly first, or stay."""

    BINDINGS = [
        Binding("s", "choose('stop')", "Stop run and quit"),
        Binding("escape,c", "choose('cancel')", "Stay"),
    ]

    def body(self) -> ComposeResult:
        with Vertical():
            yield Label("The run is still going.", classes="title")
            yield Static("[b]s[/b] stop the run cleanly and quit · [b]esc[/b] stay")
            with Horizontal():
                yield Button("Stop and quit (s)", id="stop", variant="warning")
                yield Button("Stay (esc)", id="cancel")

    def action_choose(self, choice: str) -> None:
        self.dismiss(choice)

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(str(event.button.id))


class StreamsScreen(_Modal):
    """Which streams the operator's view plots: space ticks or unticks, Enter applies, Esc leaves it as it was."""

    BINDINGS = [
        Binding("enter", "apply", "Apply", priority=True),  # before the list's own Enter (which ticks)
        Binding("escape", "later", "Cancel"),
    ]
    DEFAULT_CSS = """
    StreamsScreen SelectionList { height: auto; max-height: 14; border: none; }
    """

    def __init__(self, names: list[str], shown: set[str]):
        super().__init__()
        self.names = list(names)
        self.shown = set(shown)

    def body(self) -> ComposeResult:
        with Vertical():
            yield Label("Plots: space shows or hides a stream, Enter applies", classes="title")
            yield SelectionList[str](*((name, name, name in self.shown) for name in self.names), id="streams")

    def chosen(self) -> list[str]:
        return list(self.query_one(SelectionList).selected)

    def action_apply(self) -> None:
        self.dismiss(self.chosen())

    def action_later(self) -> None:
        self.dismiss(None)
