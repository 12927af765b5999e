"""Draw the report's figures: each stage's figures from the table :data:`FIGURES`.

A :class:`ReportFigure` (:mod:`forcespace.report.elements`) is one PNG with everything
the report states beside it. The figures of a stage are declared in the table
:data:`FIGURES` (:mod:`forcespace.report.catalog`); :func:`stage_figures` draws them,
a per-point figure at the points :func:`figure_points` picks
(:mod:`forcespace.report.points`), an ``across_sigma`` figure as the results along
sigma at the largest phi, one panel each, and an ``every_point`` one as small
multiples over the grid. A figure whose results are not there yet (a partial report)
is listed in ``skipped``; a figure that fails raises: a broken figure is a bug, not a
line in the report.

The names of those modules are importable from here too, as before the split.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from forcespace.io.hdf5 import is_complete
from forcespace.report.catalog import (
    FIGURES,
    FORCE_UNIT_NOTE,
    HEADINGS,
    TABLE_STAGE,
    Figure,
    force_unit_note,
)
from forcespace.report.elements import ReportFigure, Table, point_title
from forcespace.report.load import StudyResults
from forcespace.report.paper import PAPER_TEXT, paper_value
from forcespace.report.points import (
    ACROSS_PHI_PANELS,
    PAPER_EXAMPLES,
    POINT_CHOICES,
    figure_points,
    representative_points,
    sequence_points,
)
from forcespace.report.summary import COLUMNS, StudySummary
from forcespace.study.config import StatePoint

__all__ = [
    "ACROSS_PHI_PANELS",
    "DPI",
    "FIGURES",
    "FORCE_UNIT_NOTE",
    "GRID_MAX_PX",
    "GRID_PANEL",
    "HEADINGS",
    "MAX_PNG_BYTES",
    "PAPER_EXAMPLES",
    "POINT_CHOICES",
    "SEQUENCE_COLUMNS",
    "SEQUENCE_PANEL",
    "TABLE_STAGE",
    "Figure",
    "ReportFigure",
    "Table",
    "data_axes",
    "figure_points",
    "force_unit_note",
    "point_title",
    "render_png",
    "representative_points",
    "sequence_layout",
    "sequence_points",
    "stage_figures",
    "state_table",
]


DPI = 200
"""Resolution of the report's PNGs: a 5.2 x 3.9 in figure is 1040 x 780 px (print quality;
the page shows it at half size, sharp on high-density screens)."""


MAX_PNG_BYTES = 300_000
"""A PNG larger than this (a noisy colour map) is stored with a 256-colour palette."""


def data_axes(fig: Any) -> list[Any]:
    """The axes of ``fig`` that hold data (every visible axes but the colour bars)."""
    return [ax for ax in fig.axes if getattr(ax, "_colorbar", None) is None and ax.get_visible()]


def _label_panels(fig: Any, titles: Sequence[str]) -> None:
    """Give each data axes without a title the matching entry of ``titles`` (or the
    only one, as the figure's title when several panels share one point)."""
    axes = data_axes(fig)
    if len(titles) == len(axes):
        for ax, title in zip(axes, titles):
            ax.set_title(
                f"{title}; {ax.get_title()}" if ax.get_title() else title, fontsize="medium"
            )
    elif len(titles) == 1:
        for ax in axes:
            if not ax.get_title():
                ax.set_title(titles[0], fontsize="medium")
        if all(ax.get_title() != titles[0] for ax in axes):
            fig.suptitle(titles[0], fontsize="medium")


def render_png(
    draw: Callable[[Any], None], figsize: tuple[float, float] = (5.2, 3.9), dpi: float = DPI
) -> bytes:
    """Run ``draw(fig)`` on a new Agg figure and return it as PNG bytes (:data:`DPI`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    draw(fig)
    return _png(fig, dpi)


def _png(fig: Any, dpi: float = DPI) -> bytes:
    """``fig`` as PNG bytes at :data:`DPI`; palette-quantized above :data:`MAX_PNG_BYTES`.

    Colour maps of noisy data compress badly at print resolution (a g2 map is about
    0.8 MB in RGBA); 256 colours are as many as a matplotlib colormap holds, so the
    quantized image loses nothing a reader sees (fewer, e.g. 64, lose the colour map's
    rare ends: g2 ~ 0 turned brown).
    """
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    png = buffer.getvalue()
    if len(png) <= MAX_PNG_BYTES:
        return png
    from PIL import Image

    image = Image.open(io.BytesIO(png)).convert("RGB").quantize(256)
    out = io.BytesIO()
    image.save(out, format="PNG", optimize=True)
    return out.getvalue() if out.tell() < len(png) else png


def _title(name: str) -> str:
    return HEADINGS.get(name, name.removeprefix("plot_").replace("_", " "))


def _point_table(summary: StudySummary, stage: str, k: int) -> Table | None:
    rows = []
    source = TABLE_STAGE.get(stage, stage)
    for col in COLUMNS:
        if col.stage != source:
            continue
        values, errors = summary.column(col.name)
        ref = paper_value(col.name, float(summary.phi[k]), float(summary.sigma[k]))
        rows.append((col.name, values[k], errors[k], col.unit, "" if ref is None else ref))
    if not rows:
        return None
    return Table(("quantity", "value", "error", "unit", "paper"), tuple(rows))


def _render(
    figure: Figure, arguments: tuple[Any, ...], n_panels: int, titles: Sequence[str]
) -> bytes:
    """The figure drawn with every panel titled: ``titles`` one per panel, or one for all."""

    def draw(fig: Any) -> None:
        if n_panels:
            figure.plot(*arguments, axes=fig.subplots(1, n_panels, squeeze=False)[0])
        else:
            figure.plot(*arguments, ax=fig.add_subplot())
        _label_panels(fig, titles)

    return render_png(draw, figure.size)


def stage_figures(
    results: StudyResults,
    summary: StudySummary,
    table: Mapping[str, Sequence[Figure]] = FIGURES,
    points: str = "representative",
) -> tuple[list[ReportFigure], list[str]]:
    """The figures of ``table`` (default :data:`FIGURES`) for the study's stages, the
    per-point ones at :func:`figure_points` ``(grid, points)`` (``build_report`` passes
    its own choice, by default ``"all"``).

    Also returns ``skipped``: a line for each figure not drawn because its results are
    missing (a partial report) or it does not apply (:attr:`Figure.needs`).
    """
    figures: list[ReportFigure] = []
    skipped: list[str] = []
    reps = figure_points(results.grid, points)
    for stage, entries in table.items():
        if not results.has(stage):
            continue
        points: Sequence[StatePoint | None] = reps if results.is_point_stage(stage) else (None,)
        for figure in entries:
            if figure.across_sigma or figure.across_phi:
                outcome = [_sequence_figure(results, stage, figure)]
            elif figure.every_point:
                outcome = [_grid_figure(results, stage, figure)]
            else:
                outcome = [_point_figure(results, summary, stage, figure, p) for p in points]
            for item in outcome:
                if isinstance(item, str):
                    skipped.append(item)
                else:
                    figures.append(item)
    return figures, skipped


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_")


def _point_figure(
    results: StudyResults,
    summary: StudySummary,
    stage: str,
    figure: Figure,
    point: StatePoint | None,
) -> ReportFigure | str:
    """``figure`` of ``stage`` at ``point``; or why it is not drawn (results missing, needs)."""
    where = "" if point is None else f" at {point.label}"
    sources = figure.sources or (stage,)
    tasks = [results.task(source, point) for source in sources]
    absent = [t.label for t in tasks if not is_complete(t.path)]
    if absent:
        return f"{stage}.plot_{figure.name}{where}: result missing ({', '.join(absent)})"
    loaded = tuple(results.load(source, point) for source in sources)
    if figure.needs is not None:
        reason = figure.needs(loaded[0])
        if reason:
            return f"{stage}.plot_{figure.name}{where}: not drawn ({reason})"
    arguments = loaded if figure.select is None else figure.select(*loaded)
    heading = figure.title or _title(figure.name)
    png = _render(
        figure, arguments, figure.panels, (heading if point is None else point_title(point),)
    )
    if figure.table is not None:
        table = figure.table(*arguments)
    else:
        table = None if point is None else _point_table(summary, stage, results.grid.index(point))
    title = heading if point is None else f"{heading}, at {point_title(point)}"
    return ReportFigure(
        id=_slug(f"{stage}_{figure.name}{'' if point is None else f'_{point.label}'}"),
        title=title,
        section=stage,
        png=png,
        stage=stage,
        keys=tuple(t.key for t in tasks),
        params=results.task(stage, point).params.canonical_json(),
        paper=PAPER_TEXT.get(figure.name, ""),
        table=table,
        caption=figure.caption,
        point=point,
    )


SEQUENCE_PANEL = (3.6, 3.4)
"""Size of one panel of an across-sigma or across-phi figure [in]."""


SEQUENCE_COLUMNS = 4
"""Most panels in a row of an across-sigma or across-phi figure: a workstation study's
seven stresses wrap onto two rows (one row of seven was 5160 px wide)."""


def sequence_layout(n_panels: int) -> tuple[int, int]:
    """(rows, columns) of an across-sigma or across-phi figure of ``n_panels`` panels:
    one row up to :data:`SEQUENCE_COLUMNS`, else the fewest rows of at most that many.

    >>> [sequence_layout(n) for n in (2, 4, 5, 7, 9)]
    [(1, 2), (1, 4), (2, 3), (2, 4), (3, 3)]
    """
    rows = math.ceil(n_panels / SEQUENCE_COLUMNS)
    return rows, math.ceil(n_panels / rows)


def _sequence_figure(results: StudyResults, stage: str, figure: Figure) -> ReportFigure | str:
    """A multi-panel plot across sigma at the largest phi, or across phi at one sigma."""
    along = "sigma" if figure.across_sigma else "phi"
    points, fixed = sequence_points(results.grid, along)
    tasks = [results.task(stage, p) for p in points]
    absent = [t.label for t in tasks if not is_complete(t.path)]
    if absent:
        return f"{stage}.plot_{figure.name}_across_{along}: result missing ({', '.join(absent)})"
    loaded = [results.load(stage, p) for p in points]
    rows, cols = sequence_layout(len(loaded))
    width, height = SEQUENCE_PANEL[0] * cols + 0.6, SEQUENCE_PANEL[1] * rows

    def draw(fig: Any) -> None:
        grid = fig.subplots(rows, cols, squeeze=False).ravel()
        for ax in grid[len(loaded) :]:
            ax.set_visible(False)
        figure.plot(loaded, axes=list(grid[: len(loaded)]))
        _label_panels(fig, [point_title(p) for p in points])

    png = render_png(draw, (width, height), dpi=min(DPI, GRID_MAX_PX / width))
    keys = tuple(t.key for t in tasks)
    table = Table(
        ("panel", "phi", "sigma", "result key"),
        tuple((i + 1, p.phi, p.sigma, k) for i, (p, k) in enumerate(zip(points, keys))),
    )
    varied = (
        r"$\sigma/\sigma_0$ = " + ", ".join(f"{p.sigma:g}" for p in points)
        if along == "sigma"
        else r"$\phi$ = " + ", ".join(f"{p.phi:g}" for p in points)
    )
    fixed_id = f"phi{points[0].phi:g}" if along == "sigma" else f"sigma{points[0].sigma:g}"
    return ReportFigure(
        id=_slug(f"{stage}_{figure.name}_{fixed_id}"),
        title=f"{figure.title or _title(figure.name)}, at {fixed}, {varied}",
        caption=figure.caption
        or "One colour scale for all panels, centred on $g_2$ = 1 (red: more vertex pairs "
        "than an ideal gas, blue: fewer); the clustering peak at $h$ = 0 saturates it. "
        + FORCE_UNIT_NOTE,
        section=stage,
        png=png,
        stage=stage,
        keys=keys,
        params=tasks[0].params.canonical_json(),
        paper="Paper (Fig. 2a): g2 maps at several (phi, sigma); the lobes rotate and the "
        "anisotropy grows as sigma and phi increase."
        if stage == "correlate"
        else "",
        table=table,
    )


GRID_PANEL = (2.7, 2.3)
"""Size of one panel of an every-point figure [in]."""


GRID_MAX_PX = 2000
"""Widest every-point figure [px]: a wide grid is drawn at a lower dpi (7 columns of sigma:
about 100 dpi, still 285 dpi printed at a page's width of 7 in), so that 28 noisy g2 maps
stay near 400 kB."""


def _grid_figure(results: StudyResults, stage: str, figure: Figure) -> ReportFigure | str:
    """Small multiples: ``figure`` at every grid point, rows phi (ascending), columns sigma."""
    phis = sorted({p.phi for p in results.grid})
    sigmas = sorted({p.sigma for p in results.grid})
    points = sorted(results.grid, key=lambda p: (p.phi, p.sigma))
    tasks = [results.task(stage, p) for p in points]
    absent = [t.label for t in tasks if not is_complete(t.path)]
    if absent:
        return f"{stage}.plot_{figure.name}: result missing ({', '.join(absent)})"
    loaded = [results.load(stage, p) for p in points]
    cells = {(phis.index(p.phi), sigmas.index(p.sigma)) for p in points}
    width = GRID_PANEL[0] * len(sigmas) + 0.8
    height = GRID_PANEL[1] * len(phis) + 0.4

    def draw(fig: Any) -> None:
        grid = fig.subplots(len(phis), len(sigmas), squeeze=False)
        for (i, j), ax in np.ndenumerate(grid):
            ax.set_visible((i, j) in cells)
        figure.plot(loaded, axes=[ax for ax in grid.ravel() if ax.get_visible()])
        _label_panels(fig, [point_title(p) for p in points])

    png = render_png(draw, (width, height), dpi=min(DPI, GRID_MAX_PX / width))
    keys = tuple(t.key for t in tasks)
    return ReportFigure(
        id=_slug(f"{stage}_{figure.name}_every_point"),
        title=f"{figure.title or _title(figure.name)}, at every state point "
        r"(rows: $\phi$, columns: $\sigma/\sigma_0$)",
        section=stage,
        png=png,
        stage=stage,
        keys=keys,
        params=tasks[0].params.canonical_json(),
        paper=PAPER_TEXT.get(figure.name, PAPER_TEXT.get(figure.name.removesuffix("s"), "")),
        table=Table(
            ("panel", "phi", "sigma", "result key"),
            tuple((i + 1, p.phi, p.sigma, k) for i, (p, k) in enumerate(zip(points, keys))),
        ),
        caption=figure.caption,
    )


def state_table(summary: StudySummary, column: str) -> Table:
    """phi, sigma, value, error and the paper's value (where it gives one) of a column."""
    values, errors = summary.column(column)
    rows = []
    for k in range(summary.n_points):
        ref = paper_value(column, float(summary.phi[k]), float(summary.sigma[k]))
        rows.append(
            (summary.phi[k], summary.sigma[k], values[k], errors[k], "" if ref is None else ref)
        )
    return Table(("phi", "sigma", column, "error", "paper"), tuple(rows))
