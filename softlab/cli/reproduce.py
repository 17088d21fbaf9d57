"""Re-run the thesis in simulation and write one report with the thesis's numbers beside softlab's.

    softlab reproduce thesis [--chapters 1,2,3,4,5] [--executor process|thread|dask] [--out DIR]
                             [--store S] [--quick] [--protocols DIR]

The chapters, their protocols and the thesis's numbers come from the plugins
(the ``thesis_results`` hook, softlab.reproduce). Runs already in the store
are reused and unfinished ones resumed, so an interrupted reproduce continues
where it stopped when run again. Exit code 0 when every protocol that is built
ran to its end, 1 when one failed or stopped, 2 for bad input, 130 on Ctrl-C.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False, rich_markup_mode=None)


@app.callback()
def _group() -> None:
    """Re-run the thesis's experiments in simulation: one report, the thesis's numbers beside softlab's."""


def _protocol_dirs(given: Path | None) -> tuple[Path, list[Path]]:
    """The protocols folder (--protocols, else ./protocols) and, after it, the source tree's own."""
    import softlab

    first = given if given is not None else Path("protocols")
    if given is not None and not given.is_dir():
        from softlab.errors import SoftlabError

        raise SoftlabError(f"--protocols {given} is not a folder", hint="give the folder holding the protocol files")
    extra = [] if given is not None else [Path(softlab.__file__).resolve().parents[1] / "protocols"]
    return first, [d for d in extra if d.is_dir() and d.resolve() != first.resolve()]


@app.command("thesis")
def thesis(
    chapters: Optional[str] = typer.Option(None, "--chapters", help="comma-separated chapter numbers (default: all)"),
    executor: str = typer.Option("process", "--executor", help="campaign executor: process, thread, inprocess, dask"),
    workers: Optional[int] = typer.Option(None, "--workers", help="parallel runs (default: the executor's)"),
    out: Path = typer.Option(Path("reproduce"), "--out", help="folder to write the report into (created)"),
    store: Optional[Path] = typer.Option(None, "--store", help="store file (default $SOFTLAB_STORE or ./softlab-store.sqlite)"),
    quick: bool = typer.Option(False, "--quick", help="the chapters' reduced protocols (few trials)"),
    protocols: Optional[Path] = typer.Option(None, "--protocols", help="folder of the protocol files (default ./protocols)"),
    fmt: str = typer.Option("html", "--format", help="html (one self-contained page) or md (Markdown + PNG files)"),
) -> None:
    """Run every chapter's protocols in simulation and write one report: the thesis beside softlab, row by row."""
    import time

    from softlab.cli.report import _check_out
    from softlab.errors import SoftlabError
    from softlab.plugins import get_plugin_manager
    from softlab.reproduce import collect_chapters, parse_chapters
    from softlab.reproduce.run import plan_jobs, run_jobs

    if fmt not in ("html", "md"):
        raise SoftlabError(f"--format must be html or md, not '{fmt}'")
    if workers is not None and not 1 <= workers <= 256:
        raise SoftlabError(f"--workers {workers}: give 1 to 256")
    pm = get_plugin_manager()
    found = collect_chapters(pm)
    wanted = parse_chapters(chapters, [c.number for c in found])
    selected = [c for c in found if c.number in wanted]
    pm.get("executor", executor)  # an unknown executor: one error line naming the installed ones
    protocols_dir, extra = _protocol_dirs(protocols)
    if store is not None and not store.parent.is_dir():  # every worker would fail on it: say it once, here
        raise SoftlabError(f"--store {store}: the folder {store.parent} does not exist",
                           hint="give a store file in an existing folder (it is created if missing)")
    folder = _check_out(out)
    store_arg = str(store) if store is not None else None

    def say(line: str) -> None:
        typer.echo(line, err=True)

    jobs, order, known = plan_jobs(selected, protocols_dir, store_arg, quick, extra)
    n = {k: sum(o.how == k for o in order) for k in ("reused", "not built")}
    say(f"reproduce: chapter(s) {', '.join(map(str, wanted))}{' (quick)' if quick else ''}: {len(order)} protocols, "
        f"{len(jobs)} to run ({sum(bool(j.resume) for j in jobs)} resumed), {n['reused']} reused, "
        f"{n['not built']} not built; executor {executor}")
    for o in order:
        if o.how == "not built":
            say(f"  ch{o.chapter} {o.key}: not built ({o.message})")
    t0 = time.perf_counter()
    try:
        run_jobs(jobs, known, executor, workers, pm, say)
    except KeyboardInterrupt:
        say("interrupted: run the same command again to continue (finished runs are reused, "
            "the interrupted ones resumed)")
        raise typer.Exit(130)
    elapsed = time.perf_counter() - t0
    page = write(selected, order, folder, store_arg, pm, fmt, elapsed, protocols_dir)
    typer.echo(str(page))
    bad = [o for o in order if o.how in ("failed", "invalid") or (o.status not in (None, "done"))]
    for o in bad:
        say(f"ch{o.chapter} {o.key}: {o.how} {o.status or ''} {o.message}".rstrip())
    if bad:
        raise typer.Exit(1)


def write(chapters: list, order: list, folder: Path, store: str | None, pm, fmt: str, elapsed: float | None,
          protocols_dir: Path) -> Path:
    """Build the report (the thesis tables, then every run's own sections) and write it with reproduce.json."""
    from datetime import datetime, timezone

    from softlab import __version__
    from softlab.errors import SoftlabError
    from softlab.report.build import Report, build_report
    from softlab.report.render import write_report
    from softlab.reproduce.report import rows_for, sections, write_json
    from softlab.store.read import read_store

    ids = [o.run_id for o in order if o.run_id]
    docs_root = protocols_dir.resolve().parent
    if ids:
        with read_store(store) as reader:
            rep = build_report(reader, list(dict.fromkeys(ids)), pm, compare=False)
    else:
        rep = Report("", __version__, datetime.now(timezone.utc).isoformat(timespec="seconds"), [])
    shows = {part.run.id: part.run.show for part in rep.runs}
    known = {(o.chapter, o.key): o for o in order}
    rows = [r for ch in chapters for r in rows_for(ch, known, shows, folder.resolve(), docs_root)]
    rep.title = "softlab reproduce thesis: chapter(s) " + ", ".join(str(c.number) for c in chapters)
    rep.preface = sections(chapters, order, rows, elapsed)
    try:
        page = write_report(rep, folder, fmt, "reproduce")
        write_json(rows, order, folder, "reproduce")
    except OSError as exc:
        raise SoftlabError(f"cannot write the report into {folder}: {exc.strerror or exc}",
                           hint="choose a folder you can write to") from None
    return page
