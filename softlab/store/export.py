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
    sched = pd.DataFrame([{**{k: v for k, v in s.items() if k not in ("levels", "codes")},
                           **{f"level.{k}": v for k, v in s["levels"].items()},
                           **{f"code.{k}": v for k, v in s["codes"].items()}} for s in info["schedule"]])
    write(sched, "schedule")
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
