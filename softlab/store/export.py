"""Export of one run as tables: trials, schedule, events and one table per stream (CSV or Parquet).

``--out`` names a directory (created if missing). An export never overwrites
silently: if any file it would write is already there it refuses, naming
them, unless ``overwrite`` (``softlab export --force``) is given; an
``--out`` that is an existing file is refused either way (softlab does not
replace a file by a directory). A directory that cannot be written (read-only,
full disk) is one clear error naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path

from softlab.errors import SoftlabError

FORMATS = ("csv", "parquet")


def _safe(stream: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in stream)


def _prepare(out: Path, names: list[str], overwrite: bool) -> None:
    """Refuse an --out that is a file, or files already there (unless overwrite); create the directory."""
    from softlab.store.guard import StoreError, explain_os

    if out.exists() and not out.is_dir():
        raise StoreError(f"--out {out} is an existing file, not a directory",
                         hint="export writes a directory of files: give a new or existing directory")
    there = [n for n in names if (out / n).exists()]
    if there and not overwrite:
        listed = ", ".join(there[:4]) + (f" and {len(there) - 4} more" if len(there) > 4 else "")
        raise StoreError(f"export would overwrite {len(there)} file{'s' if len(there) > 1 else ''} in {out} "
                         f"({listed})", hint="give another --out, or --force to overwrite them")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise explain_os(exc, out, "create the export directory") from None


def export_run(reader, run_id: str, out: str | Path, fmt: str = "csv", overwrite: bool = False) -> list[Path]:
    """Write ``trials``, ``schedule``, ``events``, ``run`` (JSON) and ``stream-<name>`` files; returns them.

    Refuses to overwrite existing files unless ``overwrite`` (see the module's docstring).
    """
    import pandas as pd

    from softlab.store.guard import explain_os

    if fmt not in FORMATS:
        raise SoftlabError(f"unknown export format '{fmt}'", hint="use --format csv or --format parquet")
    out = Path(out)
    run_id = reader.resolve(run_id)
    info = reader.run(run_id)
    streams = reader.streams(run_id)
    names = [f"{n}.{fmt}" for n in ("trials", "schedule", "events")] + [f"stream-{_safe(s)}.{fmt}" for s in streams]
    _prepare(out, names + ["run.json"], overwrite)
    files: list[Path] = []

    def guarded(path: Path, fn) -> None:
        try:
            fn()
        except OSError as exc:  # read-only directory, full disk ...: one line naming the file
            raise explain_os(exc, path, "write the export file") from None
        files.append(path)

    def write(df, name: str) -> None:
        path = out / f"{name}.{fmt}"
        guarded(path, lambda: df.to_csv(path, index=False) if fmt == "csv" else df.to_parquet(path, index=False))

    write(reader.trials(run_id), "trials")
    sched_path = out / f"schedule.{fmt}"
    guarded(sched_path, lambda: _write_schedule(info["schedule"], sched_path, fmt))
    ev = reader.events(run_id)
    write(pd.DataFrame([{**e, "data": json.dumps(e["data"], sort_keys=True)} for e in ev],
                       columns=["id", "index", "attempt", "t", "wall", "kind", "message", "data"]), "events")
    for stream in streams:
        write(reader.stream(run_id, stream), f"stream-{_safe(stream)}")
    meta = out / "run.json"
    guarded(meta, lambda: meta.write_text(json.dumps({k: v for k, v in info.items() if k != "schedule"}, indent=2,
                                                     default=str)))
    return files


SCHEDULE_CHUNK = 5_000  # schedule rows per written chunk: an export of 10^6 trials stays small in memory


def _schedule_frame(specs, columns=None):
    import pandas as pd

    rows = [{**{k: v for k, v in s.items() if k not in ("levels", "codes")},
             **{f"level.{k}": v for k, v in s["levels"].items()},
             **{f"code.{k}": v for k, v in s["codes"].items()}} for s in specs]
    return pd.DataFrame(rows, columns=columns)


def _write_schedule(schedule, path: Path, fmt: str) -> Path:
    """The schedule table, written chunk by chunk (the stored schedule is a compact sequence, not a list).

    The columns, and for Parquet their types, are those the whole table would
    have: taken from one row per cell (its levels and codes) with the first
    chunk, so every chunk is written alike.
    """
    import itertools

    summary = schedule.cell_summary() if hasattr(schedule, "cell_summary") else None
    it = iter(schedule)
    first = list(itertools.islice(it, SCHEDULE_CHUNK))
    probe = first
    if summary:  # a row per cell as well, so that a level's column sees every level's type
        template = first[0] if first else {}
        probe = first + [{**template, "levels": c["levels"], "codes": c["codes"]} for c in summary]
    head = _schedule_frame(probe)
    columns = list(head.columns)
    if fmt == "csv":
        _schedule_frame(first, columns).to_csv(path, index=False)
        for chunk in iter(lambda: list(itertools.islice(it, SCHEDULE_CHUNK)), []):
            _schedule_frame(chunk, columns).to_csv(path, mode="a", header=False, index=False)
        return path
    import pyarrow as pa
    import pyarrow.parquet as pq

    schema = pa.Schema.from_pandas(head, preserve_index=False)
    with pq.ParquetWriter(path, schema) as w:
        w.write_table(pa.Table.from_pandas(_schedule_frame(first, columns), schema=schema, preserve_index=False))
        for chunk in iter(lambda: list(itertools.islice(it, SCHEDULE_CHUNK)), []):
            w.write_table(pa.Table.from_pandas(_schedule_frame(chunk, columns), schema=schema,
                                               preserve_index=False))
    return path
