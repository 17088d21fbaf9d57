"""The participant-facing view: codes and instructions only, never level names or metrics.

Everything shown here goes through ``RunModel.scrub`` or is built from codes,
the participant id and the trial count; tests render it and search the text
for every level name of every blinded variable.
"""

from __future__ import annotations

from textual.content import Content
from textual.widgets import Static


class ParticipantPanel(Static):
    DEFAULT_CSS = """
    ParticipantPanel { height: 1fr; padding: 1 2; content-align: center middle; text-align: center; }
    """

    def show(self, model) -> None:
        # plain Content throughout: ids, codes and instructions are never parsed as markup
        lines: list = [Content.styled(f"Participant {model.participant or '-'}", "bold")]
        if model.total:
            lines.append(Content(f"Trial {model.current_number} of {model.total}"))
        cond = model.participant_condition()
        if cond:
            lines.append(Content(cond))
        lines.append(Content(""))
        instructions = model.scrub(model.instructions())
        if instructions:
            lines.append(Content(instructions))
        if model.status == "paused":
            lines += [Content(""), Content.styled(" Paused — please wait ", "reverse")]
        elif model.run_over:
            lines += [Content(""), Content("The session is over. Thank you!")]
        elif model.gate_waiting:
            lines += [Content(""), Content("Please wait for the experimenter.")]
        text = Content("\n").join(lines)
        if getattr(self, "_last", None) != text.plain:
            self._last = text.plain
            self.update(text, layout=False)
