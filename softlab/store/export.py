"""Export of one run as tables: trials, schedule, events and one table per stream (CSV or Parquet)."""

from __future__ import annotations

import json
from pathlib import Path

from softlab.errors import SoftlabError

FORMATS = ("csv", "parquet")


def export_run(reader, run_id: str, out: str | Path, fmt: str = "csv") -> list[Path]:
    """Write ``trials``, ``schedule``, ``events``, ``run`` (JSON) and ``stream-<name>`` files; returns them."""
    import pandas as pd

    if fmt not in FORMATS:
        raise SoftlabError(f"unknown export format '{fmt}'", hint="use --format csv or --format parquet")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    run_id = reader.resolve(run_id)
    info = reader.run(run_id)
    files: list[Path] = []

    def write(df, name: str) -> None:
        path = out / f"{name}.{fmt}"
        if fmt == "csv":
            df.to_csv(path, index=False)
        else:
            df.to_parquet(path, index=False)
        files.append(path)

    write(reader.trials(run_id), "trials")
    files.append(_write_schedule(info["schedule"], out / f"schedule.{fmt}", fmt))
    ev = reader.events(run_id)
    write(pd.DataFrame([{**e, "data": json.dumps(e["data"], sort_keys=True)} for e in ev],
                       columns=["id", "index", "attempt", "t", "wall", "kind", "message", "data"]), "events")
    for stream in reader.streams(run_id):
        safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in stream)
        write(reader.stream(run_id, stream), f"stream-{safe}")
    meta = out / "run.json"
    meta.write_text(json.dumps({k: v for k, v in info.items() if k != "schedule"}, indent=2, default=str))
    files.append(meta)
    return files


SCHEDULE_CHUNK = 20_000  # schedule rows per written chunk: an export of 10^6 trials stays small in memory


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
