"""Title bar and run status: protocol, phase, participant, trial i of N with progress and ETA, method state."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.markup import escape
from textual.widgets import ProgressBar, Static

from softlab.tui.widgets.estop import EStopBanner


class TitleBar(Horizontal):
    """One line: what is running and its status, with the E-STOP banner at the right."""

    DEFAULT_CSS = """
    TitleBar { height: 1; background: $panel; }
    TitleBar > #title { width: 1fr; padding: 0 1; text-style: bold; }
    """

    def compose(self) -> ComposeResult:
        yield Static("softlab", id="title")
        yield EStopBanner(id="estop")

    def show(self, text: str) -> None:
        w = self.query_one("#title", Static)
        if getattr(w, "_last", None) != text:
            w._last = text
            w.update(text, layout=False)


class RunStatus(Vertical):
    """The operator's summary of where the run is."""

    DEFAULT_CSS = """
    RunStatus { height: auto; padding: 0 1; }
    RunStatus > Static { height: 1; text-wrap: nowrap; text-overflow: ellipsis; }
    RunStatus > ProgressBar { height: 1; }
    """

    def compose(self) -> ComposeResult:
        yield Static("", id="where")
        yield Static("", id="trial")
        yield Static("", id="cond")
        yield ProgressBar(total=1, show_eta=False, show_percentage=True, id="progress")
        yield Static("", id="eta")
        yield Static("", id="state")

    def _set(self, wid: str, text: str) -> None:
        # fixed one-line statics: no relayout, and nothing at all when the text is the same
        w = self.query_one(f"#{wid}", Static)
        if getattr(w, "_last", None) != text:
            w._last = text
            w.update(text, layout=False)

    def show(self, model, participant_view: bool = False) -> None:
        total = model.total
        cond = model.participant_condition() if participant_view else model.operator_condition()
        self._set("where", f"phase [b]{escape(model.phase or '-')}[/b]  participant [b]{escape(model.participant or '-')}[/b]")
        self._set("trial", f"trial [b]{model.current_number}[/b] of [b]{total}[/b]")
        self._set("cond", escape(cond))
        bar = self.query_one("#progress", ProgressBar)
        if (bar.total, bar.progress) != (max(total, 1), model.finished):
            bar.update(total=max(total, 1), progress=model.finished)
        self._set("eta", f"run clock {model.elapsed_text()}  ETA {model.eta_text()}")
        state = model.method_state or "-"
        gate = "  [reverse] ready? press g [/reverse]" if model.gate_waiting else ""
        self._set("state", f"state [b]{escape(state)}[/b]{gate}")
