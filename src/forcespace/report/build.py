"""``build_report(root)``: one self-contained HTML report of a finished study.

Reads the results that :func:`forcespace.study.runner.plan_study` lists for the
study of ``root`` (nothing else), summarizes them per state point
(:mod:`forcespace.report.summary`), draws each stage's figures (the table
:data:`forcespace.report.catalog.FIGURES`, drawn by :mod:`forcespace.report.figures`)
and the study-wide figures (:mod:`forcespace.report.study_figures`), and writes

* ``<root>/report/index.html``: self-contained (PNGs as base64 data URIs), with the
  paper's value beside each figure, the numbers behind it, its provenance, the
  study file and the software versions;
* ``<root>/report/figures/<id>.png``: every figure, named in the page;
* ``<root>/report/summary.csv``: the per-point summary table.

Each stage's per-point figures are drawn at every grid point (``points="all"``, the
default) or only at the representative points (``points="representative"``: the
grid points nearest the paper's examples; a large study's report stays a few MB);
the page groups them by state point under each stage.

By default a study with a missing or incomplete result is refused
(:class:`~forcespace.errors.DataFormatError` naming the first one); with
``allow_missing=True`` the report is drawn from what exists and lists the rest.

The page's tables come from :mod:`~forcespace.report.comparison` (the paper's numbers;
theory against simulation), :mod:`~forcespace.report.trends`,
:mod:`~forcespace.report.rheology` (stage 7) and :mod:`~forcespace.report.provenance`
(overview, result files, software); :mod:`~forcespace.report.html` writes it.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import os
import tempfile
from pathlib import Path
from typing import Any

from forcespace.errors import DataFormatError
from forcespace.progress import ProgressCallback, report
from forcespace.report.catalog import FORCE_UNIT_NOTE, force_unit_note
from forcespace.report.comparison import (
    THEORY_CHI2_LIMIT,
    comparison_table,
    theory_table,
    theory_tables,
)
from forcespace.report.elements import ReportFigure
from forcespace.report.figures import POINT_CHOICES, stage_figures
from forcespace.report.html import render_html
from forcespace.report.load import StudyResults, collect_summary, open_study
from forcespace.report.numbers import phi_dst_text
from forcespace.report.provenance import overview_table, results_table, software_versions
from forcespace.report.rheology import (
    WC_AT_BOUND,
    WC_UNDETERMINED,
    with_rheology_tables,
    wyart_cates_at_bound,
    wyart_cates_flags,
    wyart_cates_rows,
    wyart_cates_text,
)
from forcespace.report.study_figures import STATE_FIGURES, summary_figures
from forcespace.report.summary import COLUMNS, StudySummary
from forcespace.report.trends import sigma_trend, trend, trend_table
from forcespace.study.runner import Task

__all__ = [  # the names of the modules build_report is made of are importable from here too
    "SECTIONS",
    "STATE_FIGURES",
    "THEORY_CHI2_LIMIT",
    "WC_AT_BOUND",
    "WC_UNDETERMINED",
    "build_report",
    "comparison_table",
    "phi_dst_text",
    "sigma_trend",
    "software_versions",
    "theory_table",
    "trend",
    "trend_table",
    "wyart_cates_at_bound",
    "wyart_cates_flags",
    "wyart_cates_rows",
    "wyart_cates_text",
]


SECTIONS: tuple[tuple[str, str, str], ...] = (
    (
        "simulate",
        "Stage 1: simulation",
        "Steady-state rheology of the sheared monolayer. With several replicas per state "
        "point ([grid] replicas), the trajectory figures show the first replica; the "
        "averages and tables pool all of them.",
    ),
    ("summarize", "Stage 1: simulated rheology across the grid", ""),
    (
        "tile",
        "Stage 2: force tilings",
        "Tiling box, tiling stresses and vertex density. " + FORCE_UNIT_NOTE,
    ),
    (
        "correlate",
        "Stage 3: pair correlation in force space",
        r"$g_2(\vec h)$, its clustering peak and lobes. " + FORCE_UNIT_NOTE,
    ),
    ("potential", "Stage 4: effective potential", ""),
    ("mc", "Stage 5: Monte Carlo of the vertex gas", ""),
    ("freeenergy", "Stage 6: free energy and mu*", ""),
    (
        "paper_route",
        "Stage 6: the paper's literal route to mu*",
        "The bare potential with the paper's uniform-sampling estimator and its N_v^3 "
        "extrapolation to the physical N_v, beside the corrected route above.",
    ),
    ("calibrate", "Stage 6: calibrated mu* across the grid", ""),
    ("rheology", "Stage 7: viscosity and DST flow diagram", ""),
)
"""(section key, heading, intro) in page order."""


def build_report(
    root: str | Path,
    study_path: str | Path | None = None,
    *,
    allow_missing: bool = False,
    progress: ProgressCallback | None = None,
    points: str = "all",
) -> Path:
    """Build ``<root>/report/index.html`` from the study's results; return its path.

    ``points`` (:data:`~forcespace.report.figures.POINT_CHOICES`): where the per-point
    figures are drawn, ``"all"`` grid points or the ``"representative"`` ones.
    """
    if points not in POINT_CHOICES:
        raise ValueError(f"points = {points!r}: expected one of {', '.join(POINT_CHOICES)}")
    import matplotlib

    matplotlib.use("Agg")
    results = open_study(root, study_path)
    missing = results.missing()
    if missing and not allow_missing:
        raise _missing_error(results, missing)
    report(progress, 0, 3, "summary")
    summary = collect_summary(results)
    report(progress, 1, 3, "stage figures")
    figures, skipped = stage_figures(results, summary, points=points)
    figures = with_rheology_tables(figures, results, summary)
    report(progress, 2, 3, "summary figures")
    figures.extend(summary_figures(results, summary))
    out = results.root / "report"
    unique = _write_figures(out / "figures", figures)
    _write_text(out / "summary.csv", _summary_csv(summary))
    note = _study_force_unit_note(results)
    unique = [
        dataclasses.replace(f, caption=f.caption.replace(FORCE_UNIT_NOTE, note)) for f in unique
    ]
    page = render_html(
        title=f"forcespace report: {results.study.name}",
        overview=overview_table(results, summary, missing, points),
        sections=_sections(unique, note),
        skipped=skipped + [f"{t.label}: result missing ({t.path})" for t in missing],
        results_table=results_table(results, missing),
        study_text=results.study_file.read_text(encoding="utf-8"),
        versions=software_versions(),
        comparison=comparison_table(summary),
        tables=theory_tables(results, summary),
    )
    index = out / "index.html"
    _write_text(index, page)
    report(progress, 3, 3, f"{len(unique)} figures")
    return index


def _missing_error(results: StudyResults, missing: tuple[Task, ...]) -> DataFormatError:
    """The refusal of a report with ``missing`` results, naming the first."""
    first = missing[0]
    return DataFormatError(
        f"{first.path}: no complete result for {first.label} ({len(missing)} of "
        f"{len(results.tasks)} results missing); run the study first, or allow a "
        "partial report (--partial)"
    )


def _write_figures(folder: Path, figures: list[ReportFigure]) -> list[ReportFigure]:
    """Write each figure to ``folder/<id>.png`` (the first of an id only) and remove an
    earlier report's PNGs that this one does not draw; return the figures written."""
    folder.mkdir(parents=True, exist_ok=True)
    seen: set[str] = set()
    unique = []
    for fig in figures:
        if fig.id in seen:
            continue
        seen.add(fig.id)
        unique.append(fig)
        _write_text(folder / f"{fig.id}.png", fig.png)
    for stale in folder.glob("*.png"):  # an earlier report's (other --points)
        if stale.stem not in seen:
            stale.unlink()
    return unique


def _study_force_unit_note(results: StudyResults) -> str:
    """:data:`FORCE_UNIT_NOTE` for the study's own tiling parameters (the first point's)."""
    if results.has("tile") and results.grid:
        return force_unit_note(results.task("tile", results.grid[0]).params)
    return FORCE_UNIT_NOTE


def _sections(figures: list[ReportFigure], note: str) -> list[tuple[str, str, list[ReportFigure]]]:
    """(heading, intro, figures) of each of :data:`SECTIONS`, the intro's force unit
    note the study's own (``note``)."""
    return [
        (heading, intro.replace(FORCE_UNIT_NOTE, note), [f for f in figures if f.section == key])
        for key, heading, intro in SECTIONS
    ]


def _summary_csv(summary: StudySummary) -> str:
    out = io.StringIO()
    writer = csv.writer(out)
    names = [c.name for c in COLUMNS]
    writer.writerow(["phi", "sigma", *[x for n in names for x in (n, f"{n}_err")]])
    for k in range(summary.n_points):
        row: list[Any] = [summary.phi[k], summary.sigma[k]]
        for n in names:
            v, e = summary.column(n)
            row.extend([repr(float(v[k])), repr(float(e[k]))])
        writer.writerow(row)
    return out.getvalue()


def _write_text(path: Path, text: str | bytes) -> None:
    """Write atomically (temporary name, then rename)."""
    data = text.encode("utf-8") if isinstance(text, str) else text
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
