"""The reproduce report: the thesis's numbers beside softlab's, row by row, ahead of every run's own sections.

softlab's number of a row is read from the same ``softlab show --json``
document the report's run sections use (softlab.report.build.load_run), so
the two never disagree. Each row is marked ``within`` or ``outside`` its
band, ``no band`` when the data file states none, ``not built`` when the
chapter's protocol file is missing, ``not run`` when its run failed, and
``no value`` when the show document lacks the path; each links to the
documentation section that explains the difference. ``reproduce.json``
beside the page holds the same rows for scripts.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from softlab.report import Link, Section, Table
from softlab.reproduce import Chapter, PathMissing, extract, path_text
from softlab.reproduce.run import Outcome

COLUMNS = ["source", "quantity", "thesis", "softlab", "softlab − thesis", "band", "verdict", "explained in"]


def _doc_link(chapter: Chapter, anchor: str, out_dir: Path, docs_root: Path | None) -> Link | str:
    """The docs section as a link relative to the report's folder (a plain path when the page is not here)."""
    page, _, frag = (anchor if not anchor.startswith("#") else chapter.data.docs + anchor).partition("#")
    page = page or chapter.data.docs
    if not page:
        return "-"
    text = page + (f"#{frag}" if frag else "")
    target = (docs_root / page) if docs_root is not None else None
    if target is None or not target.is_file():
        return text
    href = Path(os.path.relpath(target, out_dir)).as_posix() + (f"#{frag}" if frag else "")
    return Link(text, href)


def rows_for(chapter: Chapter, outcomes: dict[tuple, Outcome], shows: dict[str, dict], out_dir: Path,
             docs_root: Path | None) -> list[dict]:
    """One dict per thesis number: the thesis's, softlab's (None when absent), the difference and the verdict."""
    rows = []
    for r in chapter.data.results:
        o = outcomes[(chapter.number, r.protocol)]
        value, why = None, ""
        if o.how == "not built":
            verdict, why = "not built", o.message
        elif o.how == "invalid":
            verdict, why = "not run", f"the protocol does not validate: {o.message}"
        elif o.run_id is None or o.run_id not in shows:
            verdict, why = "not run", o.message or "no run"
        else:
            try:
                value = extract(shows[o.run_id], r.value)
            except PathMissing as exc:
                verdict, why = "no value", f"{path_text(r.value.path)}: {exc}"
            else:
                verdict = "no band" if r.band is None else ("within" if r.band.holds(r.thesis, value) else "outside")
        rows.append({
            "chapter": chapter.number, "source": r.source, "quantity": r.quantity, "thesis": r.thesis,
            "thesis_text": r.thesis_text, "softlab": value,
            "difference": None if value is None else value - r.thesis,
            "band": r.band.model_dump(exclude_none=True) if r.band else None, "verdict": verdict,
            "protocol": r.protocol, "run": o.run_id, "path": path_text(r.value.path), "why": why,
            "docs": _doc_link(chapter, r.docs, out_dir, docs_root), "note": r.note,
        })
    return rows


def _table_row(row: dict) -> list:
    from softlab.reproduce import Band

    band = Band(**row["band"]).text() if row["band"] else "-"
    thesis = row["thesis_text"] + f" ({row['thesis']:.4g})" if row["thesis_text"] else row["thesis"]
    verdict = row["verdict"] + (f": {row['why']}" if row["why"] else "")
    return [row["source"], row["quantity"], thesis, row["softlab"], row["difference"], band, verdict, row["docs"]]


def sections(chapters: list[Chapter], order: list[Outcome], rows: list[dict], elapsed_s: float | None) -> list[Section]:
    """The report's opening sections: the verdict counts, the runs, and one table per chapter."""
    from collections import Counter

    count = Counter(r["verdict"] for r in rows)
    summary = ", ".join(f"{k} {count[k]}" for k in ("within", "outside", "no band", "no value", "not run", "not built")
                        if count[k])
    text = (f"{len(rows)} numbers of the thesis from {len(chapters)} chapter(s): {summary or 'none'}. "
            "Each row is marked within or outside the band its data file states; the last column links the "
            "documentation section that explains the difference. softlab's numbers are those of "
            "`softlab show --json` of the run named in the runs table.")
    if elapsed_s is not None:
        text += f"\nRunning the protocols took {elapsed_s:.1f} s this time (a reused run costs nothing)."
    runs = Table(["chapter", "protocol", "file", "how", "run", "status", "note"],
                 [[o.chapter, o.key, o.file, o.how, o.run_id or "-", o.status or "-", o.message or ""] for o in order],
                 "runs")
    out = [Section("Thesis beside softlab", text, [runs], source="softlab reproduce")]
    for ch in chapters:
        mine = [r for r in rows if r["chapter"] == ch.number]
        note = f"data file: {ch.path.name} (plugin {ch.plugin or '-'})"
        table = Table(COLUMNS, [_table_row(r) for r in mine], note=note)
        text = "" if mine else "This chapter's data file lists no thesis numbers."
        out.append(Section(f"Chapter {ch.number}: {ch.data.title}", text, [table] if mine else [],
                           source="softlab reproduce"))
    return out


def write_json(rows: list[dict], order: list[Outcome], folder: Path, name: str) -> Path:
    """``<name>.json``: the rows and the runs, for scripts (links as their text)."""
    def plain(v: Any) -> Any:
        return v.text if isinstance(v, Link) else v

    doc = {"rows": [{k: plain(v) for k, v in r.items()} for r in rows],
           "runs": [o.__dict__ for o in order]}
    path = folder / f"{name}.json"
    path.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    return path
