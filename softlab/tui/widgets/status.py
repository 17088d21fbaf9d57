"""Title bar and run status: protocol, phase, participant, trial i of N with progress, the wall-clock
elapsed time beside the run clock, the pace (trials per minute) and the ETA from it, method state."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.content import Content
from textual.widgets import Static

from softlab.tui.widgets.cells import wrap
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
    """The operator's summary of where the run is. Nothing is cut: a line too long for the panel (a long
    phase name, a condition of several variables) wraps onto more lines, and ``height_needed`` tells the
    screen how tall the panel must be."""

    DEFAULT_CSS = """
    RunStatus { height: auto; padding: 0 1; }
    RunStatus > Static { height: 1; text-wrap: nowrap; }
    """

    LINES = ("where", "trial", "cond", "progress", "time", "eta", "state")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.text_width = 36  # characters a line may take (the screen sets it from the panel's width)

    def compose(self) -> ComposeResult:
        for wid in self.LINES:
            yield Static("", id=wid)

    def height_needed(self) -> int:
        return sum(getattr(self.query_one(f"#{wid}", Static), "_height", 1) for wid in self.LINES)

    def _set(self, wid: str, text) -> None:
        # fixed-height statics: nothing at all when the text is the same, and no relayout unless a line wraps
        # onto more lines than it ever took (a line never shrinks: conditions of alternating lengths would
        # otherwise re-lay out the screen at every trial, which costs the engine time)
        w = self.query_one(f"#{wid}", Static)
        key = text if isinstance(text, str) else (text.plain, tuple(text.spans))
        if getattr(w, "_last", None) != key:
            w._last = key
            height = text.count("\n") + 1 if isinstance(text, str) else len(text.plain.split("\n"))
            if height > getattr(w, "_height", 1):
                w._height = height
                w.styles.height = height
            w.update(text, layout=False)

    def _wrapped(self, *parts) -> Content:
        """Plain and (text, style) parts as one Content, wrapped at ``text_width`` (never cut)."""
        content = Content.assemble(*parts)
        lines = wrap(content.plain, max(8, self.text_width))
        if len(lines) == 1:
            return content
        # cut the styled content where the plain text was wrapped (the dropped break spaces included)
        out, pos = [], 0
        for line in lines:
            start = content.plain.index(line, pos)
            out.append(content[start:start + len(line)])
            pos = start + len(line)
        return Content("\n").join(out)

    def show(self, model, participant_view: bool = False) -> None:
        total = model.total
        cond = model.participant_condition() if participant_view else model.operator_condition()
        # user text (phases, ids, levels, states) as plain Content: never parsed as markup
        self._set("where", self._wrapped("phase ", (model.phase or "-", "bold")))
        self._set("trial", self._wrapped("trial ", (str(model.current_number), "bold"), " of ", (str(total), "bold"),
                                         "  participant ", (model.participant or "-", "bold")))
        self._set("cond", self._wrapped(cond))
        self._set("progress", progress_bar(model.finished, total))
        # elapsed, pace and ETA are in wall time (what the operator waits for); the run clock may be
        # virtual (a simulation runs ahead of the wall)
        self._set("time", self._wrapped("elapsed ", (model.wall_elapsed_text(), "bold"),
                                        "  run clock ", model.elapsed_text()))
        self._set("eta", self._wrapped("pace ", (model.pace_text(), "bold"), "  ETA ", (model.eta_text(), "bold")))
        state = model.method_state or "-"
        gate = ("  ready? press g ", "reverse") if model.gate_waiting else ""
        self._set("state", self._wrapped("state ", (state, "bold"), gate))
