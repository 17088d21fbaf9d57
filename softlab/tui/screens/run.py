"""The run screen: the operator's view (status, success table, plots, event log) or the participant's.

The two views are siblings in one screen and the app toggles which one is
displayed; the participant view holds only the participant panel, so the
operator's widgets (with level names and metrics) are never on screen there.
"""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.screen import Screen

from softlab.tui.widgets import EventLog, KeyBar, ParticipantPanel, RunStatus, StreamPlots, SuccessTable, TitleBar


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
        yield KeyBar(id="keys")

    def on_mount(self) -> None:
        self.set_view(self.participant_view)
        if self.is_read_only:
            # no engine link (``softlab monitor``): say so where the E-STOP banner would be
            self.query_one("#estop").update("read-only: no engine link")

    def set_view(self, participant_view: bool) -> None:
        self.participant_view = participant_view
        self.query_one("#operator").display = not participant_view
        self.query_one("#participant").display = participant_view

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
        self.query_one(RunStatus).show(model, participant_view=False)
        self.query_one(SuccessTable).show(model.cell_rows(participant_view=False))
        self.query_one(EventLog).sync(model.events, model.events_total)
        self._fit(model)
        if windows is not None:
            self.query_one(StreamPlots).update_windows(windows, model.stream_descriptions)

    def on_resize(self, event) -> None:
        self._fit(None)

    def _fit(self, model) -> None:
        """Use the space: a wider status panel on wide terminals, a taller success table on tall ones."""
        width, height = self.size.width, self.size.height
        if width <= 0:
            return
        status = self.query_one("#status")
        want = 38 if width < 120 else min(56, width // 3)
        if status.styles.width is None or status.styles.width.value != want:
            status.styles.width = want
        if model is not None:
            self._cells = len(model.cell_rows(participant_view=False))
        rows = getattr(self, "_cells", 0) + 1  # the header
        top = max(7, min(rows, height // 3))
        top_w = self.query_one("#top")
        if top_w.styles.height is None or top_w.styles.height.value != top:
            top_w.styles.height = top
