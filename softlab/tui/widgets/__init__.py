"""The monitor's widgets: run status and progress, success table, event log, stream plots, E-STOP banner, participant panel (keys: Textual's Footer)."""

from softlab.tui.widgets.cells import SuccessTable
from softlab.tui.widgets.estop import EStopBanner
from softlab.tui.widgets.log import EventLog
from softlab.tui.widgets.participant import ParticipantPanel
from softlab.tui.widgets.plot import StreamPlot, StreamPlots
from softlab.tui.widgets.status import RunStatus, TitleBar

__all__ = [
    "EStopBanner",
    "EventLog",
    "ParticipantPanel",
    "RunStatus",
    "StreamPlot",
    "StreamPlots",
    "SuccessTable",
    "TitleBar",
]
