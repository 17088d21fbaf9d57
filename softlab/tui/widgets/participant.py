"""The participant-facing view: codes and instructions only, never level names or metrics.

Everything shown here goes through ``RunModel.scrub`` or is built from codes,
the participant id and the trial count; tests render it and search the text
for every level name of every blinded variable.
"""

from __future__ import annotations

from textual.markup import escape
from textual.widgets import Static


class ParticipantPanel(Static):
    DEFAULT_CSS = """
    ParticipantPanel { height: 1fr; padding: 1 2; content-align: center middle; text-align: center; }
    """

    def show(self, model) -> None:
        lines = [f"[b]Participant {escape(model.participant or '-')}[/b]"]
        if model.total:
            lines.append(f"Trial {model.current_number} of {model.total}")
        cond = model.participant_condition()
        if cond:
            lines.append(escape(cond))
        lines.append("")
        instructions = model.scrub(model.instructions())
        if instructions:
            lines.append(escape(instructions))
        if model.status == "paused":
            lines.append("\n[reverse] Paused — please wait [/reverse]")
        elif model.run_over:
            lines.append("\nThe session is over. Thank you!")
        elif model.gate_waiting:
            lines.append("\nPlease wait for the experimenter.")
        text = "\n".join(lines)
        if getattr(self, "_last", None) != text:
            self._last = text
            self.update(text, layout=False)
