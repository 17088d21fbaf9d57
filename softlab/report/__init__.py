"""Reports of runs: what a section is (title, text, tables, figures) and what a plugin gets to build one.

``softlab report RUN...`` (softlab.cli.report) builds the core's sections
(provenance, success per cell, metrics, questionnaires, comparisons) and asks
every plugin's ``report_sections(run)`` hook for more; :mod:`.render` turns
them into one self-contained HTML page or a Markdown file with its figures
beside it. A plugin returns :class:`Section` objects made of plain data:
tables as rows, figures as matplotlib figures or PNG bytes, always with alt
text. Nothing heavy is imported here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence


@dataclass
class Table:
    """A table: column names and rows of values (numbers are formatted by the renderer)."""

    columns: Sequence[str]
    rows: Sequence[Sequence[Any]]
    title: str = ""
    note: str = ""

    @classmethod
    def from_records(cls, records: Sequence[dict], title: str = "", note: str = "",
                     columns: Sequence[str] | None = None) -> "Table":
        """A table from dicts (one per row); the columns are the keys in order of first appearance."""
        cols = list(columns or dict.fromkeys(k for r in records for k in r))
        return cls(cols, [[r.get(c) for c in cols] for r in records], title, note)


@dataclass
class Link:
    """A table cell that links somewhere (a docs section): ``text`` shown, ``href`` relative to the page."""

    text: str
    href: str

    def __str__(self) -> str:
        return self.text


@dataclass
class Figure:
    """A figure: a matplotlib Figure (``figure``) or PNG bytes (``png``), with the alt text every image needs."""

    alt: str
    figure: Any = None
    png: bytes | None = None
    caption: str = ""

    def png_bytes(self, dpi: int = 100) -> bytes:
        """The PNG: the given bytes, or the matplotlib figure drawn by Agg (and closed)."""
        if self.png is not None:
            return self.png
        if self.figure is None:
            raise ValueError("a report figure needs a matplotlib figure or PNG bytes")
        import io

        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(self.figure)  # draw off-screen whatever backend pyplot was given
        buf = io.BytesIO()
        self.figure.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
        import sys

        plt = sys.modules.get("matplotlib.pyplot")  # a pyplot figure is closed; importing pyplot here could pick
        if plt is not None:                          # a GUI backend, and a plain Figure has nothing to close
            plt.close(self.figure)
        self.png = buf.getvalue()
        self.figure = None
        return self.png


@dataclass
class Section:
    """One section of a report: a title, short text, tables and figures; ``source`` names who made it."""

    title: str
    text: str = ""
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    source: str = ""


class ReportRun:
    """What a ``report_sections`` hook gets for one run: read-only views of the stored run.

    Attributes: ``id``, ``status`` (done, stopped, aborted, failed...),
    ``info`` (the store's run record: protocol text, rig text, seed,
    backend, versions), ``protocol`` (the validated Protocol, None when it no
    longer validates), ``method`` (the method plugin's name), ``trials`` (the
    store's trials DataFrame, one row per attempt) and ``show`` (the
    ``softlab show --json`` document of the run). :meth:`stream` reads a
    recorded stream.
    """

    def __init__(self, reader: Any, run_id: str, info: dict, trials: Any, show: dict, protocol: Any):
        self._reader = reader
        self.id = run_id
        self.info = info
        self.trials = trials
        self.show = show
        self.protocol = protocol
        self.status = str(info.get("status") or "")
        method = getattr(protocol, "method", None)
        self.method = getattr(method, "plugin", None) or ""

    @property
    def method_options(self) -> dict:
        """The protocol's ``method.options`` as written (empty when none)."""
        return dict(getattr(getattr(self.protocol, "method", None), "options", None) or {})

    def streams(self) -> list[str]:
        """Names of the streams this run recorded."""
        return self._reader.streams(self.id)

    def stream(self, name: str, index: int | None = None, attempt: int | None = None) -> Any:
        """Samples of a stream (DataFrame: t, its columns, index, attempt), of one trial when ``index`` is given."""
        return self._reader.stream(self.id, name, index=index, attempt=attempt)

    def final_trials(self) -> Any:
        """Final attempts that ran to the end (status done): the rows the tables summarise."""
        from softlab.analysis.tables import finished

        return finished(self.trials)
