"""`softlab runs`, `softlab show RUN` and `softlab export RUN`: what the store holds, summarised or exported."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True)

STORE_HELP = "store file (default $SOFTLAB_STORE or ./softlab-store.sqlite)"

from softlab.analysis.summary import _clean, summary  # noqa: E402,F401  (the `show` document; report uses it)


@app.command("runs")
def runs(
    store: Optional[Path] = typer.Option(None, "--store", help=STORE_HELP),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    """List the runs in the store."""
    from softlab.store.read import read_store

    with read_store(store) as r:
        rows = r.runs()
    if as_json:
        typer.echo(json.dumps(_clean(rows), indent=2))
    elif not rows:
        typer.echo("no runs")
    else:
        w = max(len(x["id"]) for x in rows)
        typer.echo(f"{'run':<{w}}  {'status':<8} {'trials':>11}  {'backend':<7} {'seed':>6}  started")
        for x in rows:
            typer.echo(f"{x['id']:<{w}}  {x['status']:<8} {x['n_finished']:>5}/{x['n_trials']:<5}  "
                       f"{x['backend']:<7} {x['seed']:>6}  {x['started'] or ''}")
    r.raise_if_damaged()  # a damaged store: what was readable is above, the damage on stderr (exit code 1)


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _has_tables(method) -> bool:
    """Whether a method's summary holds a table (records or keyed rows), not just scalars or an error."""
    return isinstance(method, dict) and "error" not in method and any(
        isinstance(v, (list, dict)) and v for v in method.values())


def _family(name: str) -> str:
    """A metric's family for grouping columns: its name up to the first ``_`` (sparc_x, sparc_y -> sparc)."""
    return name.split("_", 1)[0]


def metric_matrix(metrics: list[dict], width: int = 100) -> list[str]:
    """Metric means as tables: one row per phase and cell, one column per metric, families side by side.

    Columns are cut into blocks no wider than ``width`` characters, at a family's boundary when one fits,
    so that e.g. sparc_x, sparc_y and sparc_z stay in one block; each block repeats the row labels.
    """
    names = sorted(dict.fromkeys(x["metric"] for x in metrics), key=lambda n: (_family(n), n))
    rows = list(dict.fromkeys((x["phase"], x["cell"]) for x in metrics))
    value = {(x["phase"], x["cell"], x["metric"]): _fmt(x["mean"]) for x in metrics}
    label = [f"{ph}  {cell}".rstrip() if len({p for p, _ in rows}) > 1 else (cell or ph) for ph, cell in rows]
    wl = max([4] + [len(x) for x in label])
    col_w = {n: max(len(n), *(len(value.get((ph, c, n), "-")) for ph, c in rows)) for n in names}
    blocks: list[list[str]] = []
    cur: list[str] = []
    used = 2 + wl
    for i, n in enumerate(names):
        need = 2 + col_w[n]
        if cur and used + need > width:
            # cut before this column, or earlier at the start of its family when that keeps the family whole
            # and leaves the block at least half full
            fam_start = next((j for j, m in enumerate(cur) if _family(m) == _family(n)), None)
            if fam_start and 2 * fam_start >= len(cur):
                blocks.append(cur[:fam_start])
                cur = cur[fam_start:]
            else:
                blocks.append(cur)
                cur = []
            used = 2 + wl + sum(2 + col_w[m] for m in cur)
        cur.append(n)
        used += need
    if cur:
        blocks.append(cur)
    out: list[str] = []
    for k, block in enumerate(blocks):
        if k:
            out.append("")
        out.append(("  " + " " * wl + "".join(f"  {n:>{col_w[n]}}" for n in block)).rstrip())
        for (ph, c), lab in zip(rows, label):
            out.append("  " + f"{lab:<{wl}}" + "".join(f"  {value.get((ph, c, n), '-'):>{col_w[n]}}" for n in block))
    return out


def render(s: dict, all_metrics: bool = False, width: int = 100) -> str:
    """The `show` text; ``all_metrics`` lists every metric of every cell (mean ± sd, n) as well."""
    r = s["run"]
    lines = [f"run {r['id']}  {r['protocol_name']}  {r['status']}" + (f" ({r['reason']})" if r["reason"] else ""),
             f"  backend {r['backend']}  seed {r['seed']}  started {r['started']}  ended {r['ended'] or '-'}"]
    c = s["counts"]
    lines.append(f"  trials: {c['final']}/{r['n_trials']} closed, {c['attempts']} attempts, {c['cutoff']} cut off; "
                 + ", ".join(f"{k} {v}" for k, v in c["by_status"].items()))
    if s["limit_hits"]:
        lines.append(f"  limit hits: {s['limit_hits']}")
    cl = s.get("control_loops") or {}
    if cl:
        lines.append(f"  control loops: {cl['loops']} on the wall clock, {cl['ticks']} cycles, "
                     f"{cl['missed_deadlines']} deadline misses, max lateness {cl['max_lateness_s'] * 1e3:.2f} ms, "
                     f"{cl['watchdog']} watchdog trips")
    if s["success"]:
        lines.append("")
        lines.append("success (final done trials; Wilson 95 % interval)")
        wp = max([5] + [len(x["phase"]) for x in s["success"]])
        wc = max([4] + [len(x["cell"]) for x in s["success"]])
        lines.append(f"  {'phase':<{wp}}  {'cell':<{wc}}  {'succ/judged':>11}  {'rate':>6}  interval")
        for x in s["success"]:
            frac = f"{x['successes']}/{x['judged']}"
            lines.append(f"  {x['phase']:<{wp}}  {x['cell']:<{wc}}  {frac:>11}  {_fmt(x['rate']):>6}  "
                         f"[{_fmt(x['ci_low'])}, {_fmt(x['ci_high'])}]")
    method_tables = _has_tables(s["method"])
    if s["metrics"] and all_metrics:
        lines.append("")
        lines.append("metrics (mean ± sd, n)")
        wp = max([5] + [len(x["phase"]) for x in s["metrics"]])
        wc = max([4] + [len(x["cell"]) for x in s["metrics"]])
        wm = max([6] + [len(x["metric"]) for x in s["metrics"]])
        for x in s["metrics"]:
            lines.append(f"  {x['phase']:<{wp}}  {x['cell']:<{wc}}  {x['metric']:<{wm}}  {_fmt(x['mean']):>10} ± "
                         f"{_fmt(x['std']):<10} n={x['n']}")
    elif s["metrics"] and method_tables:
        # the method's tables group the metrics as its chapter reports them; the full list is one flag away
        names = list(dict.fromkeys(x["metric"] for x in s["metrics"]))
        cells = list(dict.fromkeys((x["phase"], x["cell"]) for x in s["metrics"]))
        lines.append("")
        lines.append(f"metrics: {len(names)} per trial in {len(cells)} cells; the method's tables below group the "
                     "ones it reports, `--all` lists every one (mean ± sd, n)")
    elif s["metrics"]:
        lines.append("")
        lines.append("metrics (mean over final done trials, one column per metric; `--all` adds sd and n)")
        lines.extend(metric_matrix(s["metrics"], width))
    if s.get("questionnaires"):
        lines.append("")
        lines.append("questionnaires (% of participants per answer)")
        for x in s["questionnaires"]:
            shares = ", ".join(f"{k} {v:.0f}%" for k, v in x["percent"].items() if v == v)
            lines.append(f"  {x['questionnaire']}.{x['item']:<6} n={x['n']:<3} {shares}")
    if s["method"]:
        lines.append("")
        lines.append("method tables (`--json` for every field)")
        lines.extend(render_tables(_clean(s["method"])))
    return "\n".join(lines)


def _cell(v) -> str:
    """One table cell: mean ± sd for summaries, a / b / c for short vectors, numbers to 4 digits."""
    if isinstance(v, dict) and "mean" in v:
        sd = v.get("std")
        return _fmt(v["mean"]) + (f" ± {_fmt(sd)}" if sd is not None else "")
    if isinstance(v, list) and all(not isinstance(x, (dict, list)) for x in v):
        return " / ".join(_fmt(x) for x in v)
    if isinstance(v, dict):
        return "; ".join(f"{k}={_cell(x)}" for k, x in v.items())
    if isinstance(v, list):
        return json.dumps(v, default=str)
    return _fmt(v)


def _flat(v) -> bool:
    return isinstance(v, dict) and all(
        not isinstance(x, (dict, list)) or (isinstance(x, dict) and "mean" in x)
        or (isinstance(x, list) and all(not isinstance(y, (dict, list)) for y in x))
        for x in v.values()
    )


def _table(records: list[dict], indent: str) -> list[str]:
    cols = list(dict.fromkeys(k for r in records for k in r))
    rows = [[_cell(r.get(c)) for c in cols] for r in records]
    widths = [max(len(str(c)), *(len(row[i]) for row in rows)) for i, c in enumerate(cols)]
    out = [(indent + "  ".join(f"{c:<{w}}" for c, w in zip(cols, widths))).rstrip()]
    out.extend((indent + "  ".join(f"{x:<{w}}" for x, w in zip(row, widths))).rstrip() for row in rows)
    return out


def render_tables(tables, indent: str = "  ") -> list[str]:
    """A method's summary as text: records and keyed rows become aligned tables, scalars `key: value`."""
    out: list[str] = []
    if not isinstance(tables, dict):
        return [indent + _cell(tables)]
    for name, value in tables.items():
        if isinstance(value, list) and value and all(isinstance(r, dict) for r in value):
            out += ["", f"{indent}{name}"] + _table(value, indent + "  ")
        elif isinstance(value, dict) and value and all(_flat(v) for v in value.values()):
            # rows keyed by name (sp: {...}, ep: {...}): the key becomes the first column
            out += ["", f"{indent}{name}"] + _table([{"": k, **v} for k, v in value.items()], indent + "  ")
        elif isinstance(value, dict) and value and all(isinstance(v, (dict, list)) for v in value.values()):
            out += ["", f"{indent}{name}"] + render_tables(value, indent + "  ")
        else:
            out.append(f"{indent}{name}: {_cell(value)}")
    return out


@app.command("show")
def show(
    run_id: str = typer.Argument(..., metavar="RUN", help="run id (or a unique prefix)"),
    store: Optional[Path] = typer.Option(None, "--store", help=STORE_HELP),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
    all_metrics: bool = typer.Option(False, "--all", help="list every metric of every cell (mean ± sd, n)"),
) -> None:
    """Summarise a run: status counts, success table, metrics."""
    from softlab.store.read import read_store

    from softlab.analysis.summary import load

    with read_store(store) as r:
        rid = r.resolve(run_id)
        # the copy kept when the run ended, if record and code are unchanged (no pandas); else computed
        s = load(r, rid) or summary(r, rid)
    if as_json:
        typer.echo(json.dumps(_clean(s), indent=2, default=str))
    else:
        import shutil

        typer.echo(render(s, all_metrics=all_metrics, width=max(60, shutil.get_terminal_size((100, 24)).columns - 2)))
    r.raise_if_damaged()  # a damaged store: what was readable is above, the damage on stderr (exit code 1)


@app.command("export")
def export(
    run_id: str = typer.Argument(..., metavar="RUN", help="run id (or a unique prefix)"),
    fmt: str = typer.Option("csv", "--format", help="csv or parquet"),
    out: Path = typer.Option(..., "--out", help="output directory (created)"),
    store: Optional[Path] = typer.Option(None, "--store", help=STORE_HELP),
    force: bool = typer.Option(False, "--force", help="overwrite files a previous export left in --out"),
) -> None:
    """Export a run's trials, events and streams as CSV or Parquet."""
    from softlab.store.export import export_run
    from softlab.store.read import read_store

    with read_store(store) as r:
        files = export_run(r, r.resolve(run_id), out, fmt, overwrite=force)
    for f in files:
        typer.echo(str(f))
    sys.stdout.flush()
    r.raise_if_damaged()  # a damaged store: what was readable is exported, the damage on stderr (exit code 1)
