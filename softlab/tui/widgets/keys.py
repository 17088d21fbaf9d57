"""The key bar: the app's shown bindings on one line, built once (a Footer recomposes as bindings refresh)."""

from __future__ import annotations

from textual.markup import escape
from textual.widgets import Static


class KeyBar(Static):
    DEFAULT_CSS = """
    KeyBar { dock: bottom; height: 1; background: $panel; color: $text-muted; padding: 0 1; }
    """

    def on_mount(self) -> None:
        parts = []
        for binding in self.app.BINDINGS:
            if not binding.show or self.app.check_action(binding.action, ()) is False:
                continue
            key = binding.key_display or binding.key
            parts.append(f"[b]{escape(key)}[/b] {escape(binding.description)}")
        self.update("  ".join(parts), layout=False)
