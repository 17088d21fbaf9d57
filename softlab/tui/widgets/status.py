"""Title bar and run status: protocol, phase, participant, trial i of N with progress and ETA, method state."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.markup import escape
from textual.widgets import Static

from softlab.tui.widgets.estop import EStopBanner


BAR_WIDTH = 26


def progress_bar(done: int, total: int, width: int = BAR_WIDTH) -> str:
    """A one-line bar in markup: finished trials in the accent colour, then the percentage."""
    frac = min(1.0, done / total) if total else 0.0
    full = int(round(frac * width))
    return f"[$accent]{'━' * full}[/][dim]{'━' * (width - full)}[/] {100 * frac:3.0f}%"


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
    """

    def compose(self) -> ComposeResult:
        yield Static("", id="where")
        yield Static("", id="trial")
        yield Static("", id="cond")
        yield Static("", id="progress")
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
        self._set("progress", progress_bar(model.finished, total))
        self._set("eta", f"run clock {model.elapsed_text()}  ETA {model.eta_text()}")
        state = model.method_state or "-"
        gate = "  [reverse] ready? press g [/reverse]" if model.gate_waiting else ""
        self._set("state", f"state [b]{escape(state)}[/b]{gate}")
