"""The success table: one row per (phase, cell), filling in as trials end."""

from __future__ import annotations

from textual.widgets import DataTable


class SuccessTable(DataTable):
    DEFAULT_CSS = """
    SuccessTable { height: 1fr; }
    """

    def on_mount(self) -> None:
        self.cursor_type = "none"
        self.zebra_stripes = True
        self.add_columns("phase", "cell", "ok", "done")

    def show(self, rows) -> None:
        self.clear()
        for row in rows:
            # successes of the judged trials; trials without a verdict yet are not in the denominator
            rate = f"{row.successes}/{row.judged}" if row.judged else "-"
            self.add_row(row.phase, row.label, rate, f"{row.trials}/{row.planned}")
