"""A report as one self-contained HTML page or as Markdown with its figures beside it (Jinja2 templates).

The HTML page needs no network: its CSS is inline and every figure is a
base64 PNG in a ``data:`` URI, with alt text; its layout reflows from a
1280 px screen down to a phone (tables scroll sideways, images shrink).
The Markdown variant writes each figure as a PNG file next to the ``.md``.
Templates are package data (``report.html.j2``, ``report.md.j2``).
"""

from __future__ import annotations

import base64
import re
from pathlib import Path
from typing import Callable

from softlab.report import Figure, Link, Section, Table
from softlab.report.build import Report, fmt

FORMATS = ("html", "md")


def _env(autoescape: bool):
    import jinja2

    return jinja2.Environment(loader=jinja2.PackageLoader("softlab.report", "."), autoescape=autoescape,
                              undefined=jinja2.StrictUndefined, keep_trailing_newline=True)


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")[:40] or "figure"


# -- HTML -----------------------------------------------------------------------------------------------------------
def _html_table(t: Table):
    from markupsafe import Markup, escape

    parts = []
    if t.title:
        parts.append(f"<h4>{escape(t.title)}</h4>")
    head = "".join(f"<th scope=\"col\">{escape(str(c))}</th>" for c in t.columns)
    body = []
    for row in t.rows:
        cells = "".join(f"<td class=\"num\">{escape(fmt(v))}</td>" if _is_num(v) else
                        f"<td><a href=\"{escape(v.href)}\">{escape(v.text)}</a></td>" if isinstance(v, Link) else
                        f"<td>{escape(fmt(v))}</td>" for v in row)
        body.append(f"<tr>{cells}</tr>")
    parts.append(f"<div class=\"scroll\"><table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody>"
                 "</table></div>")
    if t.note:
        parts.append(f"<p class=\"note\">{escape(t.note)}</p>")
    return Markup("\n".join(parts))


def _html_figure(f: Figure):
    from markupsafe import Markup, escape

    data = base64.b64encode(f.png_bytes()).decode("ascii")
    cap = f"<figcaption>{escape(f.caption)}</figcaption>" if f.caption else ""
    return Markup(f"<figure><img src=\"data:image/png;base64,{data}\" alt=\"{escape(f.alt)}\">{cap}</figure>")


def _html_section(s: Section, anchor: str = ""):
    from markupsafe import Markup, escape

    parts = [f"<section id=\"{escape(anchor)}\"><h3>{escape(s.title)}</h3>" if anchor else
             f"<section><h3>{escape(s.title)}</h3>"]
    if s.source:
        parts.append(f"<p class=\"source\">from {escape(s.source)}</p>")
    for para in [p for p in s.text.split("\n") if p.strip()]:
        parts.append(f"<p>{escape(para)}</p>")
    parts += [str(_html_table(t)) for t in s.tables]
    parts += [str(_html_figure(f)) for f in s.figures]
    parts.append("</section>")
    return Markup("\n".join(parts))


# -- Markdown -------------------------------------------------------------------------------------------------------
def _md_escape(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _md_table(t: Table) -> str:
    lines = [f"#### {t.title}", ""] if t.title else []
    lines.append("| " + " | ".join(_md_escape(c) or " " for c in t.columns) + " |")
    lines.append("|" + "|".join("---:" if t.rows and _is_num(t.rows[0][i]) else "---"
                                for i in range(len(t.columns))) + "|")
    lines += ["| " + " | ".join(f"[{_md_escape(v.text)}]({v.href})" if isinstance(v, Link) else _md_escape(fmt(v))
                                for v in row) + " |" for row in t.rows]
    if t.note:
        lines += ["", f"*{_md_escape(t.note)}*"]
    return "\n".join(lines) + "\n"


def _md_section(s: Section, save: Callable[[Figure], str]) -> str:
    out = [f"### {s.title}", ""]
    if s.source:
        out += [f"*from {s.source}*", ""]
    out += [p + "\n" for p in s.text.split("\n") if p.strip()]
    out += [_md_table(t) for t in s.tables]
    for f in s.figures:
        alt = f.alt.replace("[", "(").replace("]", ")").replace("\n", " ")
        out.append(f"![{alt}]({save(f)})\n")
        if f.caption:
            out.append(f"*{_md_escape(f.caption)}*\n")
    return "\n".join(out)


def write_report(report: Report, out_dir: Path, fmt_name: str = "html", name: str = "report") -> Path:
    """Write ``out_dir/<name>.html`` (self-contained) or ``<name>.md`` plus ``<name>-NN-*.png``; returns the page."""
    out_dir = Path(out_dir)
    if fmt_name == "html":
        env = _env(True)
        seen = [0]

        def section(s: Section):  # every section gets an anchor: links into the page, a screenshot per section
            seen[0] += 1
            return _html_section(s, f"s{seen[0]}-{_slug(s.title)}")

        text = env.get_template("report.html.j2").render(report=report, table=_html_table, section=section)
        page = out_dir / f"{name}.html"
        page.write_text(text, encoding="utf-8")
        return page
    env = _env(False)
    env.filters["md"] = _md_escape
    count = [0]

    def save(f: Figure) -> str:
        count[0] += 1
        fname = f"{name}-{count[0]:02d}-{_slug(f.alt)}.png"
        (out_dir / fname).write_bytes(f.png_bytes())
        return fname

    text = env.get_template("report.md.j2").render(report=report, table=_md_table,
                                                   section=lambda s: _md_section(s, save))
    page = out_dir / f"{name}.md"
    page.write_text(text, encoding="utf-8")
    return page
