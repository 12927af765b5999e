"""Write the report as one self-contained HTML page (PNGs inlined as base64 data URIs).

The page holds, in order: the overview (study, grid, study-wide numbers), its
contents (a link to each section and to each state point of a section), one
section per stage (its study-wide figures, then its per-point figures grouped by
state point, each group under its own heading with links to the others; each
figure with the paper's value, its provenance and its table), the list of figures
that could not be drawn, every result file, the study file and the software
versions. Every figure is also named by its file
under ``figures/`` (``data-file`` attribute and caption), so a reader can find it.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

from forcespace.report.elements import ReportFigure, Table, point_title
from forcespace.report.mathtext import math_html, math_text
from forcespace.study.config import StatePoint

__all__ = ["format_value", "render_html"]

_STYLE = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;margin-top:2em}
figure{display:inline-block;vertical-align:top;width:520px;margin:0 1em 2em 0}
figure img{width:100%;border:1px solid #ddd}
figcaption{font-size:.85em}
.file{color:#777}
.paper{background:#fff7e0;border-left:3px solid #e0a800;padding:.3em .6em;margin:.4em 0}
table{border-collapse:collapse;font-size:.8em;margin:.4em 0}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}
th{background:#f3f3f3}
pre{background:#f7f7f7;padding:.8em;overflow-x:auto;font-size:.8em}
details{font-size:.8em}
td.flag{color:#b00000;background:#ffe5e5;font-weight:600}
nav{font-size:.85em}nav li{margin:.15em 0}
.points{font-size:.85em;margin:.3em 0 1em 0}
h3{font-size:1.1em;margin-top:1.5em}
"""


def format_value(value: Any) -> str:
    """A table cell: floats to 6 significant digits, NaN as an empty cell, text with its
    ``$...$`` maths rendered (:func:`~forcespace.report.mathtext.math_html`)."""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float) or hasattr(value, "dtype"):
        try:
            x = float(value)
        except (TypeError, ValueError):
            return html.escape(str(value))
        if math.isnan(x):
            return ""
        return f"{x:.6g}"
    return math_html(str(value))


def _cell(value: Any, flagged: bool) -> str:
    return (
        f'<td class="flag">{format_value(value)}</td>'
        if flagged
        else f"<td>{format_value(value)}</td>"
    )


def _table(table: Table) -> str:
    """One table; cells in ``table.flagged`` get ``class="flag"`` (shown in red)."""
    head = "".join(f"<th>{math_html(c)}</th>" for c in table.columns)
    flagged = getattr(table, "flagged", frozenset())
    body = "".join(
        "<tr>" + "".join(_cell(v, (i, j) in flagged) for j, v in enumerate(row)) + "</tr>"
        for i, row in enumerate(table.rows)
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def _figure(fig: ReportFigure) -> str:
    data = base64.b64encode(fig.png).decode("ascii")
    file = f"figures/{fig.id}.png"
    paper = f'<div class="paper">{math_html(fig.paper)}</div>' if fig.paper else ""
    caption = f" {math_html(fig.caption)}" if fig.caption else ""
    table = _table(fig.table) if fig.table is not None else ""
    keys = ", ".join(html.escape(k[:16]) for k in fig.keys)
    return (
        f'<figure id="{html.escape(fig.id)}">'
        f'<img src="data:image/png;base64,{data}" alt="{html.escape(math_text(fig.title))}" '
        f'data-file="{html.escape(file)}">'
        f"<figcaption><b>{math_html(fig.title)}</b>{caption} "
        f'<span class="file">({html.escape(file)})</span>{paper}'
        f"<details><summary>provenance: stage {html.escape(fig.stage)}, results {keys}</summary>"
        f"<pre>{html.escape(fig.params)}</pre><p>full keys: "
        f"{'<br>'.join(html.escape(k) for k in fig.keys)}</p></details>"
        f"{table}</figcaption></figure>"
    )


def _anchor(text: str) -> str:
    """An HTML id from free text (letters, digits, ``-``, ``_``, ``.``)."""
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in text).strip("-")


def _by_point(
    figures: Sequence[ReportFigure],
) -> tuple[list[ReportFigure], list[tuple[StatePoint, list[ReportFigure]]]]:
    """A section's study-wide figures, and its per-point ones grouped by state point
    (points in order of phi, then sigma; figures in the section's order)."""
    study = [f for f in figures if f.point is None]
    groups: dict[StatePoint, list[ReportFigure]] = {}
    for f in figures:
        if f.point is not None:
            groups.setdefault(f.point, []).append(f)
    return study, sorted(groups.items(), key=lambda item: (item[0].phi, item[0].sigma))


def _point_links(section: str, points: Sequence[StatePoint]) -> str:
    return ", ".join(
        f'<a href="#{_anchor(f"{section}-{p.label}")}">{math_html(point_title(p))}</a>'
        for p in points
    )


def _section(number: int, heading: str, intro: str, figures: Sequence[ReportFigure]) -> str:
    """One stage's section: study-wide figures first, then one group per state point."""
    key = f"s{number}"
    study, groups = _by_point(figures)
    parts = [f'<h2 id="{key}">{math_html(heading)}</h2>']
    if intro:
        parts.append(f"<p>{math_html(intro)}</p>")
    parts.extend(_figure(f) for f in study)
    points = [p for p, _ in groups]
    for point, group in groups:
        parts.append(
            f'<h3 id="{_anchor(f"{key}-{point.label}")}">{math_html(heading)}: at '
            f"{math_html(point_title(point))}</h3>"
        )
        if len(points) > 1:
            parts.append(f'<p class="points">state points: {_point_links(key, points)}</p>')
        parts.extend(_figure(f) for f in group)
    return "\n".join(parts)


def _contents(sections: Sequence[tuple[str, str, Sequence[ReportFigure]]]) -> str:
    """Links to every section with figures and, under it, to each of its state points."""
    items = []
    for number, (heading, _, figures) in enumerate(sections):
        if not figures:
            continue
        points = [p for p, _ in _by_point(figures)[1]]
        sub = f"<br>state points: {_point_links(f's{number}', points)}" if points else ""
        items.append(
            f'<li><a href="#s{number}">{math_html(heading)}</a> ({len(figures)} figures){sub}</li>'
        )
    return f"<nav><h2>Contents</h2><ul>{''.join(items)}</ul></nav>" if items else ""


def render_html(
    *,
    title: str,
    overview: Table,
    sections: Sequence[tuple[str, str, Sequence[ReportFigure]]],
    skipped: Sequence[str],
    results_table: Table,
    study_text: str,
    versions: Mapping[str, str],
    notes: Sequence[str] = (),
    comparison: Table | None = None,
    tables: Sequence[tuple[str, str, Table]] = (),
) -> str:
    """The whole page; ``sections`` are ``(heading, intro, figures)``.

    ``tables`` are ``(heading, intro, table)`` drawn after the comparison with the
    paper (e.g. the theory against the simulation, point by point).
    """
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        "<p>Figures regenerated from this study's own results, each beside the paper's "
        "corresponding value where the paper gives one (Thomas, Ramola, Singh, Mari, Morris, "
        "Chakraborty, 'Microscopic origin of frictional rheology in dense suspensions: "
        "correlations in force space', Phys. Rev. Lett. 121, 128002 (2018), main text and "
        "Supplemental Material).</p>",
        _table(overview),
    ]
    parts.extend(f"<p>{math_html(n)}</p>" for n in notes)
    parts.append(_contents(sections))
    if comparison is not None:
        parts.append("<h2>This study against the paper</h2>")
        parts.append(_table(comparison))
    for heading, intro, table in tables:
        parts.append(f"<h2>{math_html(heading)}</h2>")
        if intro:
            parts.append(f"<p>{math_html(intro)}</p>")
        parts.append(_table(table))
    for number, (heading, intro, figures) in enumerate(sections):
        if figures:
            parts.append(_section(number, heading, intro, figures))
    if skipped:
        parts.append("<h2>Figures not drawn</h2><ul>")
        parts.extend(f"<li>{html.escape(s)}</li>" for s in skipped)
        parts.append("</ul>")
    parts.append("<h2>Results</h2>")
    parts.append(_table(results_table))
    parts.append("<h2>Study file</h2>")
    parts.append(f"<pre>{html.escape(study_text)}</pre>")
    parts.append("<h2>Software</h2>")
    parts.append(_table(Table(("package", "version"), tuple(versions.items()))))
    parts.append("</body></html>")
    return "\n".join(parts)
