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

    _shown: tuple = ()

    def show(self, rows) -> None:
        # successes of the judged trials; trials without a verdict yet are not in the denominator
        table = tuple(
            (row.phase, row.label, f"{row.successes}/{row.judged}" if row.judged else "-", f"{row.trials}/{row.planned}")
            for row in rows
        )
        if table == self._shown:
            return  # a redraw with nothing new must not rebuild the table
        same_rows = [r[:2] for r in table] == [r[:2] for r in self._shown]
        if same_rows:
            for i, (new, old) in enumerate(zip(table, self._shown)):
                for j in (2, 3):
                    if new[j] != old[j]:
                        self.update_cell_at((i, j), new[j])
        else:
            self.clear()
            for r in table:
                self.add_row(*r)
        self._shown = table
