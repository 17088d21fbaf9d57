"""The monitor's screens: the run screen (operator and participant views) and the modal screens."""

from softlab.tui.screens.modals import (NoteScreen, PromptScreen, QuestionnaireScreen, QuitScreen, StreamsScreen,
                                       VerdictScreen)
from softlab.tui.screens.run import RunScreen

__all__ = ["NoteScreen", "PromptScreen", "QuestionnaireScreen", "QuitScreen", "RunScreen", "StreamsScreen",
           "VerdictScreen"]
