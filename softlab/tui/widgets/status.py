"""Title bar and run status: protocol, phase, participant, trial i of N with progress and ETA, method state."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.content import Content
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
            w.update(Content(text), layout=False)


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

    def _set(self, wid: str, text) -> None:
        # fixed one-line statics: no relayout, and nothing at all when the text is the same
        w = self.query_one(f"#{wid}", Static)
        key = text if isinstance(text, str) else (text.plain, tuple(text.spans))
        if getattr(w, "_last", None) != key:
            w._last = key
            w.update(text, layout=False)

    def show(self, model, participant_view: bool = False) -> None:
        total = model.total
        cond = model.participant_condition() if participant_view else model.operator_condition()
        # user text (phases, ids, levels, states) as plain Content: never parsed as markup
        self._set("where", Content.assemble("phase ", (model.phase or "-", "bold"), "  participant ",
                                            (model.participant or "-", "bold")))
        self._set("trial", Content.assemble("trial ", (str(model.current_number), "bold"), " of ",
                                            (str(total), "bold")))
        self._set("cond", Content(cond))
        self._set("progress", progress_bar(model.finished, total))
        # the ETA is in wall time (what the operator waits for); the run clock may be virtual (simulation)
        self._set("eta", f"ETA {model.eta_text()}  elapsed {model.wall_elapsed_text()}  "
                         f"clock {model.elapsed_text()}")
        state = model.method_state or "-"
        gate = ("  ready? press g ", "reverse") if model.gate_waiting else ""
        self._set("state", Content.assemble("state ", (state, "bold"), gate))
