"""The run screen: the operator's view (status, success table, plots, event log) or the participant's.

The two views are siblings in one screen and the app toggles which one is
displayed; the participant view holds only the participant panel, so the
operator's widgets (with level names and metrics) are never on screen there.
Textual's ``Footer`` at the bottom shows the keys that work here.
"""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Footer

from softlab.tui.widgets import EventLog, ParticipantPanel, RunStatus, StreamPlots, SuccessTable, TitleBar


class RunScreen(Screen):
    def __init__(self, participant_view: bool = False, read_only: bool = False):
        super().__init__()
        self.participant_view = participant_view
        self.is_read_only = read_only

    def compose(self) -> ComposeResult:
        yield TitleBar(id="titlebar")
        with Vertical(id="operator"):
            with Horizontal(id="top"):
                yield RunStatus(id="status")
                yield SuccessTable(id="cells")
            yield StreamPlots(id="plots")
            yield EventLog(id="log")
        yield ParticipantPanel(id="participant")
        yield Footer(id="keys", compact=True)

    def on_mount(self) -> None:
        self.set_view(self.participant_view)
        if self.is_read_only:
            # no engine link (``softlab monitor``): say so where the E-STOP banner would be
            self.query_one("#estop").update("read-only: no engine link")

    def set_view(self, participant_view: bool) -> None:
        self.participant_view = participant_view
        self.query_one("#operator").display = not participant_view
        self.query_one("#participant").display = participant_view

    # -- which plots ------------------------------------------------------------------
    def stream_names(self) -> list[str]:
        """Every stream with a plot (shown or not), in order; none while the screen is being built (the app's
        ``check_action`` asks at any time, Textual's footer included)."""
        plots = self.query(StreamPlots)
        return plots.first().names() if plots else []

    def shown_streams(self) -> set[str]:
        return self.query_one(StreamPlots).shown()

    def show_streams(self, names: set[str]) -> None:
        self.query_one(StreamPlots).show_only(names)
        self._fit()  # the plots left share the room

    def show(self, model, windows: dict | None = None) -> None:
        """Redraw from the model; ``windows`` (stream -> columns, rows) when plots have new rows."""
        pv = self.participant_view
        name = model.protocol_name or "-"
        status = model.status.upper() if model.status else "-"
        if pv:
            self.query_one(TitleBar).show(f"softlab · session {model.participant or '-'}")
            self.query_one(ParticipantPanel).show(model)
            return
        self.query_one(TitleBar).show(f"softlab · {name} · {status}")
        self._fit()  # the status panel's width first: its lines wrap at it
        self.query_one(RunStatus).show(model, participant_view=False)
        self.query_one(SuccessTable).show(model.cell_rows(participant_view=False))
        self.query_one(EventLog).sync(model.events, model.events_total)
        if windows is not None:
            self.query_one(StreamPlots).update_windows(windows, model.stream_descriptions, model.stream_units)
        self._fit()

    def on_resize(self, event) -> None:
        self._fit()

    def _fit(self) -> None:
        """Use the space: a wider status panel on wide terminals, a taller success table on tall ones."""
        width, height = self.size.width, self.size.height
        if width <= 0 or not self.query(SuccessTable) or not self.query(StreamPlots):
            return  # not laid out, or not composed yet
        status = self.query_one("#status", RunStatus)
        want = 38 if width < 120 else min(56, width // 3)
        if status.styles.width is None or status.styles.width.value != want:
            status.styles.width = want
        status.text_width = want - 3  # less its padding and its border
        # the table's width: what the status panel (border included) leaves, less the table's padding
        lines = self.query_one(SuccessTable).height_for(max(1, width - want - 2))
        # the status panel whole (its lines wrap, never cut); the table as tall as it needs, up to a third
        top = max(7, status.height_needed(), min(lines, height // 3))
        top_w = self.query_one("#top")
        if top_w.styles.height is None or top_w.styles.height.value != top:
            top_w.styles.height = top
        # plots 6 lines each at 24 rows; a taller terminal shares half its extra rows among the plots shown,
        # the log keeps the rest (and at least 5 lines)
        plots = self.query_one(StreamPlots)
        shown = [plots.plots[n] for n in plots.names() if n not in plots.hidden]
        each = min(16, 6 + max(0, height - 24) // (2 * max(1, len(shown))))
        for plot in shown:
            if plot.styles.height is None or plot.styles.height.value != each:
                plot.styles.height = each
        room = max(6, height - top - 2 - 5)
        if plots.styles.max_height is None or plots.styles.max_height.value != room:
            plots.styles.max_height = room
