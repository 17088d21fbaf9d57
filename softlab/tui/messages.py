"""Messages the monitor posts to itself. ``EngineActivity`` is posted from the engine's thread."""

from __future__ import annotations

from textual.message import Message


class EngineActivity(Message):
    """Documents are waiting in the feed (posted from the engine's thread; Textual queues it thread-safely)."""


class RequestAnswered(Message):
    """A modal screen got its answer (a prompt, questionnaire or verdict)."""

    def __init__(self, request_id: str) -> None:
        super().__init__()
        self.request_id = request_id
