"""Messages the monitor posts to itself. ``EngineActivity`` is posted from the engine's thread."""

from __future__ import annotations

from textual.message import Message


class EngineActivity(Message):
    """Documents are waiting in the feed (posted from the engine's thread; Textual queues it thread-safely)."""
