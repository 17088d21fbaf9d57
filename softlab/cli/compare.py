"""Compare a metric between conditions with the right statistical test, per cell of the design.

    softlab compare RUN [RUN ...] --metric M --within VAR [--paired-by participant]
    softlab compare RUN [RUN ...] --metric M --between VAR [--levels A,B]

Reads each run's trials from the store (final, completed attempts only),
averages each participant's instances per cell, and prints for every cell
(e.g. per phase and figure) the test chosen and why, the statistic, p,
Cohen's d and n. The difference is A − B for ``--levels A,B`` (default: the
variable's two levels in the order they appear). The procedure is
``softlab.analysis.stats``'s: see docs/analysis.md.
"""

from __future__ import annotations

import json
import math
from typing import Optional

import typer

app = typer.Typer(add_completion=False, rich_markup_mode=None)


def load_trials(runs: list[str], store: str | None, reader=None):
    """The trials of several runs in one DataFrame with a ``run`` column (from ``reader`` if given)."""
    import pandas as pd

    from softlab.store.read import read_store

    if reader is None:
        with read_store(store) as own:
            return load_trials(runs, store, own)
    frames = []
    for run in runs:
        rid = reader.resolve(run)
        df = reader.trials(rid)
        df.insert(0, "run", rid)
        frames.append(df)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"
    return str(v)


def format_rows(rows: list[dict]) -> str:
    """The comparison table as plain text."""
    if not rows:
        return "(no cells)"
    head = ["cell", "test", "statistic", "p", "d", "n", "mean A", "mean B", "A−B", "sd/se"]
    body = []
    for r in rows:
        cell = " ".join(f"{k}={v}" for k, v in r["cell"].items()) or "(all)"
        body.append([cell, r["test"], _fmt(r["statistic"]), _fmt(r["p"]), _fmt(r["d"]),
                     str(r["n"]) if r["test"] != "welch_t" and r["test"] != "student_t" else f"{r['n_a']}+{r['n_b']}",
                     _fmt(r["mean_a"]), _fmt(r["mean_b"]), _fmt(r["mean_diff"]), _fmt(r["spread"])])
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths))]
    for b, r in zip(body, rows):
        lines.append("  ".join(v.ljust(w) for v, w in zip(b, widths)))
        lines.append("    why: " + r["reason"])
    return "\n".join(lines)


@app.command("compare")
def compare(
    runs: list[str] = typer.Argument(..., help="run ids (or unique prefixes); several runs are combined"),
    metric: str = typer.Option(..., "--metric", "-m", help="metric name (the store's m.<name> column)"),
    within: Optional[str] = typer.Option(None, "--within", help="within-subject variable (paired test)"),
    between: Optional[str] = typer.Option(None, "--between", help="between-groups variable (independent test)"),
    paired_by: str = typer.Option("participant", "--paired-by", help="column that identifies a subject"),
    levels: Optional[str] = typer.Option(None, "--levels", help="two levels A,B; the difference is A − B"),
    by: Optional[str] = typer.Option(None, "--by", help="comma-separated cell columns (default: phase and varying levels)"),
    alpha: float = typer.Option(0.05, "--alpha", help="significance level of the normality check"),
    nonparametric: str = typer.Option("signed_rank", "--nonparametric", help="signed_rank (default) or sign"),
    equal_var: bool = typer.Option(False, "--equal-var", help="between groups: Student's t instead of Welch's"),
    store: Optional[str] = typer.Option(None, "--store", help="store file (default $SOFTLAB_STORE or ./softlab-store.sqlite)"),
    as_json: bool = typer.Option(False, "--json", help="print the rows as JSON"),
) -> None:
    """Compare a metric between two conditions, per cell, with the test the data call for."""
    from softlab.analysis.stats import compare_trials
    from softlab.errors import SoftlabError

    if nonparametric not in ("signed_rank", "sign"):
        raise SoftlabError(f"--nonparametric must be signed_rank or sign, not '{nonparametric}'")
    from softlab.store.read import read_store

    with read_store(store) as reader:  # a damaged store: errors here name the damage too
        df = load_trials(runs, store, reader)
        if df.empty:
            raise SoftlabError("these runs have no trials", hint="softlab runs lists the runs in the store")
        rows = compare_trials(
            df, metric, within=within, between=between, paired_by=paired_by,
            levels=[x.strip() for x in levels.split(",")] if levels else None,
            by=[x.strip() for x in by.split(",") if x.strip()] if by else None,
            alpha=alpha, nonparametric=nonparametric, equal_var=equal_var,
        )
    if as_json:
        typer.echo(json.dumps(rows, indent=2, default=str))
    else:
        if rows:
            r0 = rows[0]
            design = f"within {r0['variable']} (paired by {paired_by})" if within else f"between {r0['variable']}"
            typer.echo(f"{metric}: A = {r0['a']}, B = {r0['b']}; {design}; runs {', '.join(sorted(set(df['run'])))}")
        typer.echo(format_rows(rows))
    reader.raise_if_damaged()  # what was readable is compared above; the damage on stderr (exit code 1)
