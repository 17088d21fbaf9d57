"""The report's content: the core's sections of every run, the plugins' sections, the comparisons of several runs.

Numbers come from the code ``softlab show`` and ``softlab compare`` use
(softlab.cli.results.summary, softlab.analysis.stats.compare_trials), so a
report and ``show --json`` of the same run agree. A plugin's
``report_sections`` hook that raises becomes a section saying so; the others
go on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from softlab.report import ReportRun, Section, Table

STATUS_NOTE = {
    "stopped": "stopped before its last trial",
    "aborted": "was aborted",
    "failed": "failed",
    "running": "had not ended when this report was made (or ended without closing its record)",
    "damaged": "has damaged records",
}


@dataclass
class RunReport:
    """One run's part of the report: its provenance, a banner when it did not finish, and its sections."""

    run: ReportRun
    banner: str
    provenance: list[tuple[str, str]]
    protocol_text: str
    rig_text: str
    seeds: Table
    sections: list[Section] = field(default_factory=list)


@dataclass
class Report:
    """What the renderer gets: one part per run and the sections comparing them."""

    title: str
    softlab_version: str
    created: str
    runs: list[RunReport]
    comparisons: list[Section] = field(default_factory=list)
    preface: list[Section] = field(default_factory=list)  # before the runs (softlab reproduce's thesis tables)


def load_run(reader: Any, run_id: str, pm: Any = None) -> ReportRun:
    """A stored run as a ReportRun (the show document computed once)."""
    import yaml

    from softlab.cli.results import _clean, summary

    rid = reader.resolve(run_id)
    info = reader.run(rid, schedule=False)
    trials = reader.trials(rid)
    show = _clean(summary(reader, rid, pm))
    protocol = None
    try:
        from softlab.protocol.schema import Protocol

        protocol = Protocol.model_validate(yaml.safe_load(info["protocol_text"]))
    except Exception:  # an old or damaged record: the core sections do without it
        protocol = None
    return ReportRun(reader, rid, info, trials, show, protocol)


def banner(run: ReportRun) -> str:
    """The warning at the top of a run that did not finish: its status, reason and how many trials closed."""
    if run.status == "done":
        return ""
    c = run.show.get("counts", {})
    n = run.info.get("n_trials")
    what = STATUS_NOTE.get(run.status, f"ended with status '{run.status}'")
    reason = f" ({run.info['reason']})" if run.info.get("reason") else ""
    return (f"This run {what}{reason}: {c.get('final', 0)} of {n} trials closed. "
            "Its tables and figures cover the closed trials only.")


def _provenance(run: ReportRun) -> list[tuple[str, str]]:
    from softlab import __version__

    i = run.info
    versions = i.get("versions") or {}
    rows = [
        ("run", run.id),
        ("status", run.status + (f" ({i['reason']})" if i.get("reason") else "")),
        ("protocol", f"{i.get('protocol_name')} (sha256 {str(i.get('protocol_hash') or '')[:12]}…)"),
        ("protocol file", str(i.get("protocol_path") or "-")),
        ("rig", str(i.get("rig_path") or "-")),
        ("method", run.method or "-"),
        ("backend", str(i.get("backend"))),
        ("seed", str(i.get("seed"))),
        ("participants", f"{len(i.get('participants') or [])} ({i.get('participant_kind') or '-'})"),
        ("trials", f"{run.show['counts']['final']} of {i.get('n_trials')} closed, "
                   f"{run.show['counts']['attempts']} attempts"),
        ("started", str(i.get("started") or "-")),
        ("ended", str(i.get("ended") or "-")),
        ("softlab (recorded)", str(versions.get("softlab", "-"))),
        ("softlab (this report)", __version__),
    ]
    rows += [(f"version: {k}", str(v)) for k, v in sorted(versions.items()) if k != "softlab"]
    return rows


def _seeds(run: ReportRun) -> Table:
    df = run.trials
    rows = []
    if not df.empty and "seed" in df:
        first = df.sort_values(["index", "attempt"]).drop_duplicates("index")
        rows = [[int(r["index"]), str(r["participant"]), str(r["phase"]), int(r["seed"])]
                for _, r in first.iterrows()]
    return Table(["trial", "participant", "phase", "seed"], rows, "trial seeds",
                 f"run seed {run.info.get('seed')}; each trial's seed is derived from it and fixed in the schedule")


MAX_BARS = 40  # more cells than this make an unreadable bar chart: the table alone says it


def success_figure(rows: list[dict]):
    """Success rate per cell as bars with their Wilson 95 % intervals (cells with judged trials only)."""
    from matplotlib.figure import Figure as MplFigure

    from softlab.report import Figure

    phases = len({x["phase"] for x in rows})
    labels = [(f"{x['phase']}\n" if phases > 1 else "") + (x["cell"] or x["phase"]).replace(",", "\n")
              for x in rows]
    rate = [x["rate"] for x in rows]
    err = [[max(0.0, r - x["ci_low"]) for r, x in zip(rate, rows)], [max(0.0, x["ci_high"] - r) for r, x in zip(rate, rows)]]
    fig = MplFigure(figsize=(max(5.0, 0.9 * len(rows) + 1.5), 3.6))
    ax = fig.add_subplot()
    ax.bar(range(len(rows)), rate, yerr=err, capsize=4, color="#4c78a8")
    for i, x in enumerate(rows):
        ax.text(i, 1.04, f"{x['successes']}/{x['judged']}", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(range(len(rows)), labels, fontsize=7)
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("success rate")
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    return Figure(alt=f"Bar chart of the success rate of {len(rows)} cell(s), each with its Wilson 95 % interval "
                      "and its count of successes over judged trials", figure=fig,
                  caption="Success per cell: bars are the rates, whiskers the Wilson 95 % intervals.")


def core_sections(run: ReportRun) -> list[Section]:
    """Success per cell (Wilson 95 %), the metric table, questionnaire percentages: the show document's numbers."""
    s = run.show
    out = []
    c = s["counts"]
    status = ", ".join(f"{k} {v}" for k, v in c["by_status"].items()) or "none"
    text = (f"{c['final']} trials closed, {c['attempts']} attempts, {c['cutoff']} cut off; attempts by status: "
            f"{status}. Success counts final attempts that ran to the end (status done); the interval is "
            "Wilson's score interval (95 %).")
    rows = [[x["phase"], x["cell"], x["trials"], x["judged"], x["successes"], x["rate"], x["ci_low"], x["ci_high"]]
            for x in s["success"]]
    if not rows:
        text += " No trial has closed: there is nothing to tabulate yet."
    judged = [x for x in s["success"] if x["judged"]]
    figures = [success_figure(judged)] if judged and len(judged) <= MAX_BARS else []
    out.append(Section("Success per cell", text, [Table(
        ["phase", "cell", "trials", "judged", "successes", "rate", "95 % low", "95 % high"], rows)] if rows else [],
        figures, source="softlab"))
    if s["metrics"]:
        rows = [[x["phase"], x["cell"], x["metric"], x["n"], x["mean"], x["std"], x["min"], x["max"]]
                for x in s["metrics"]]
        out.append(Section("Metrics", "Per phase, cell and metric over the final done trials (sd with ddof = 1).",
                           [Table(["phase", "cell", "metric", "n", "mean", "sd", "min", "max"], rows)],
                           source="softlab"))
    if s.get("questionnaires"):
        tables = []
        for x in s["questionnaires"]:
            tables.append(Table(["answer", "% of participants"], [[k, v] for k, v in x["percent"].items()],
                                f"{x['questionnaire']}.{x['item']}: {x['text'] or ''}",
                                f"{x['type']}, n = {x['n']} answered"))
        out.append(Section("Questionnaires", "Share of participants per answer; unanswered items lower every share.",
                           tables, source="softlab"))
    return out


def method_tables_section(run: ReportRun) -> Section | None:
    """The method's ``summarize`` tables (those ``softlab show`` prints), for a method with no report section."""
    method = run.show.get("method") or {}
    if not method:
        return None
    tables, lines = [], []
    _collect(method, "", tables, lines)
    return Section("Method tables", "\n".join(lines), tables, source=run.method or "method")


def _collect(value: Any, name: str, tables: list, lines: list) -> None:
    from softlab.cli.results import _cell

    if isinstance(value, list) and value and all(isinstance(r, dict) for r in value):
        records = [{k: _cell(v) if isinstance(v, (dict, list)) else v for k, v in r.items()} for r in value]
        tables.append(Table.from_records(records, name))
    elif isinstance(value, dict) and value and all(isinstance(v, dict) for v in value.values()) and all(
            not isinstance(x, dict) or "mean" in x for v in value.values() for x in v.values()):
        tables.append(Table.from_records([{"": k, **{c: _cell(x) if isinstance(x, (dict, list)) else x
                                                      for c, x in v.items()}} for k, v in value.items()], name))
    elif isinstance(value, dict):
        for k, v in value.items():
            _collect(v, f"{name} / {k}" if name else str(k), tables, lines)
    else:
        lines.append(f"{name}: {_cell(value)}")


def plugin_sections(run: ReportRun, pm: Any) -> list[Section]:
    """Every plugin's ``report_sections(run)``; one that raises or returns something else is reported, not fatal."""
    try:
        impls = pm.hookimpls("report_sections") if hasattr(pm, "hookimpls") else \
            pm.hook.report_sections.get_hookimpls()
    except Exception:
        return []
    out: list[Section] = []
    for impl in reversed(impls):  # pluggy lists the last registered first; report in registration order
        try:
            result = impl.function(**{k: v for k, v in {"run": run}.items() if k in impl.argnames})
            items = [result] if isinstance(result, Section) else list(result or [])
            bad = [type(x).__name__ for x in items if not isinstance(x, Section)]
            if bad:
                raise TypeError(f"returned {', '.join(sorted(set(bad)))} instead of softlab.report.Section")
        except Exception as exc:
            out.append(Section(f"Plugin '{impl.plugin_name}' failed",
                               f"its report_sections hook raised {type(exc).__name__}: {exc}",
                               source=impl.plugin_name))
            continue
        for x in items:
            x.source = x.source or impl.plugin_name
        out += items
    return out


def _comparison_rows(rows: list[dict]) -> list[list]:
    return [[" ".join(f"{k}={v}" for k, v in r["cell"].items()) or "(all)", r["test"], r["statistic"], r["p"], r["d"],
             r["n"] if r["test"] not in ("welch_t", "student_t") else f"{r['n_a']}+{r['n_b']}",
             r["mean_a"], r["mean_b"], r["mean_diff"], r["reason"]] for r in rows]


def comparisons(runs: list[ReportRun], metrics: list[str] | None = None) -> list[Section]:
    """``softlab compare`` on the combined trials of several runs.

    Two runs: every shared metric between the runs (independent groups,
    the runs' participants being different people). Any number: every
    metric within each variable that has two levels (paired by participant
    within a run). A comparison the data do not allow (one level, too few
    pairs) is left out with its reason.
    """
    import pandas as pd

    from softlab.analysis.stats import compare_trials
    from softlab.errors import SoftlabError

    frames = []
    for r in runs:
        df = r.trials.copy()
        df.insert(0, "run", r.id)
        frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    shared = set.intersection(*(set(c[2:] for c in r.trials.columns if c.startswith("m.")) for r in runs))
    names = [m for m in sorted(shared) if metrics is None or m in metrics]
    head = ["cell", "test", "statistic", "p", "d", "n", "mean A", "mean B", "A − B", "why"]
    out = []
    skipped: list[str] = []

    def add(title: str, note: str, **kw) -> list[Table]:
        tables = []
        for m in names:
            try:
                rows = compare_trials(df, m, **kw)
            except SoftlabError as exc:
                skipped.append(f"{m}: {exc.problems[0] if exc.problems else exc}")
                continue
            if rows:
                tables.append(Table(head, _comparison_rows(rows), f"{m}: A = {rows[0]['a']}, B = {rows[0]['b']}", note))
        return tables

    if len(runs) == 2:
        df["level.run"] = df["run"]
        by = [c[6:] for c in df.columns if c.startswith("level.") and c != "level.run" and df[c].nunique() > 1]
        tables = add("between runs", "", between="run", by=["phase", *by])
        if tables:
            out.append(Section("Comparison between the runs", "Each metric, run A against run B, per phase and cell "
                               "(independent groups; `softlab compare --between`).", tables, source="softlab"))
        df = df.drop(columns=["level.run"])
    variables = [c[6:] for c in df.columns if c.startswith("level.")
                 and df[c].dropna().astype(str).nunique() == 2]
    for var in variables:
        tables = add(var, "", within=var)
        if tables:
            out.append(Section(f"Comparison within '{var}'", f"Each metric between the two levels of '{var}', paired "
                               "by participant within each run (`softlab compare --within`).", tables,
                               source="softlab"))
    if skipped and out:
        out[-1].text += " Left out: " + "; ".join(dict.fromkeys(skipped)) + "."
    return out


def build_report(reader: Any, run_ids: list[str], pm: Any = None, compare: bool = True) -> Report:
    """Every section of every run, in order: provenance, core sections, the plugins', then the comparisons."""
    from datetime import datetime, timezone

    from softlab import __version__

    if pm is None:
        from softlab.plugins import get_plugin_manager

        pm = get_plugin_manager()
    runs = [load_run(reader, r, pm) for r in run_ids]
    parts = []
    for run in runs:
        sections = core_sections(run)
        own = plugin_sections(run, pm)
        if not own:
            extra = method_tables_section(run)
            if extra is not None:
                own = [extra]
        parts.append(RunReport(run, banner(run), _provenance(run), run.info.get("protocol_text") or "",
                               run.info.get("rig_text") or "", _seeds(run), sections + own))
    title = "softlab report: " + ", ".join(r.id for r in runs)
    created = datetime.now(timezone.utc).isoformat(timespec="seconds")
    return Report(title, __version__, created, parts, comparisons(runs) if compare and len(runs) > 1 else [])


def fmt(v: Any) -> str:
    """A table cell as text: numbers to 4 significant digits, NaN and None as '–'."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return " / ".join(fmt(x) for x in v)
    return str(v)
