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
        self.query_one("#title", Static).update(text)


class RunStatus(Vertical):
    """The operator's summary of where the run is."""

    DEFAULT_CSS = """
    RunStatus { height: auto; padding: 0 1; }
    RunStatus > Static { height: auto; }
    RunStatus > ProgressBar { height: 1; }
    """

    def compose(self) -> ComposeResult:
        yield Static("", id="where")
        yield ProgressBar(total=1, show_eta=False, show_percentage=True, id="progress")
        yield Static("", id="eta")
        yield Static("", id="state")

    def show(self, model, participant_view: bool = False) -> None:
        total = model.total
        cond = model.participant_condition() if participant_view else model.operator_condition()
        self.query_one("#where", Static).update(
            f"phase [b]{escape(model.phase or '-')}[/b]  participant [b]{escape(model.participant or '-')}[/b]\n"
            f"trial [b]{model.current_number}[/b] of [b]{total}[/b]  {escape(cond)}"
        )
        bar = self.query_one("#progress", ProgressBar)
        bar.update(total=max(total, 1), progress=model.finished)
        self.query_one("#eta", Static).update(
            f"elapsed {model.elapsed_text()}  ETA {model.eta_text()} (run clock)"
        )
        state = model.method_state or "-"
        gate = "  [reverse] waiting for ready: g [/reverse]" if model.gate_waiting else ""
        self.query_one("#state", Static).update(f"state [b]{escape(state)}[/b]{gate}")
