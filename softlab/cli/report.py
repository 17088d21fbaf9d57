"""Write a report of one or more runs: provenance, tables and figures, as one HTML page or Markdown.

    softlab report RUN [RUN ...] [--out DIR] [--format html|md]

The HTML page is self-contained (figures embedded, no network needed); the
Markdown variant writes its figures as PNG files beside it. Every method's
plugin may add sections (the ``report_sections`` hook, docs/plugins.md).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False, rich_markup_mode=None)


def _check_out(out: Path) -> Path:
    """The output folder, created; an unusable one is one error line naming it."""
    from softlab.errors import SoftlabError

    if out.exists() and not out.is_dir():
        raise SoftlabError(f"--out {out} is a file, not a folder", hint="give a folder (it is created if missing)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SoftlabError(f"cannot create the folder --out {out}: {exc.strerror or exc}",
                           hint="choose a folder you can write to") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise SoftlabError(f"cannot write to the folder --out {out}: permission denied",
                           hint="choose a folder you can write to")
    return out


@app.command("report")
def report(
    runs: list[str] = typer.Argument(..., metavar="RUN", help="run ids (or unique prefixes); several runs are compared"),
    out: Path = typer.Option(Path("."), "--out", help="folder to write the report into (created)"),
    fmt: str = typer.Option("html", "--format", help="html (one self-contained page) or md (Markdown + PNG files)"),
    name: str = typer.Option("report", "--name", help="file name of the page, without extension"),
    store: Optional[Path] = typer.Option(None, "--store", help="store file (default $SOFTLAB_STORE or ./softlab-store.sqlite)"),
) -> None:
    """Write a report of runs: provenance, success, metrics, questionnaires, the methods' tables and figures."""
    from softlab.errors import SoftlabError
    from softlab.report.render import FORMATS

    if fmt not in FORMATS:
        raise SoftlabError(f"--format must be html or md, not '{fmt}'")
    if not name or Path(name).name != name or name.startswith("."):
        raise SoftlabError(f"--name '{name}' is not a plain file name", hint="e.g. --name ch4-report")
    from softlab.report.build import build_report
    from softlab.report.render import write_report
    from softlab.store.read import read_store

    with read_store(store) as reader:
        ids = [reader.resolve(r) for r in runs]  # an unknown run fails before any folder is made
        folder = _check_out(out)
        rep = build_report(reader, list(dict.fromkeys(ids)))
        try:
            page = write_report(rep, folder, fmt, name)
        except OSError as exc:
            raise SoftlabError(f"cannot write the report into {folder}: {exc.strerror or exc}",
                               hint="choose a folder you can write to") from None
    typer.echo(str(page))
    for part in rep.runs:
        if part.banner:
            typer.echo(f"note: {part.run.id}: {part.banner}", err=True)
    reader.raise_if_damaged()  # what was readable is in the report; the damage on stderr (exit code 1)
