"""Draw the report's figures: the stage plot modules' figures and the summary figures.

A :class:`ReportFigure` is one PNG with everything the report states beside it:
its title, section, the stage and result keys it was drawn from, those results'
parameters (provenance), the paper's corresponding value, and a :class:`Table`
of the numbers behind it.

Stage figures are found, not listed: every public ``plot_*`` function of a stage's
plot module (:data:`STAGE_PLOT_MODULES`) whose only required argument is the result
is drawn at the study's representative state points (:func:`representative_points`:
the grid points nearest the paper's examples (0.76, 10), (0.79, 5) and (0.80, 100)).
A plot function that takes a sequence of results (``axes=`` instead of ``ax=``) gets
the results along sigma at the largest phi. Sub-results are tried when the whole
result does not fit (a tiling series' last tiling; a trajectory's last snapshot and
its rheology). A function that fails is recorded in ``skipped`` with the reason, so
that the report says what it could not draw.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import io
import math
import re
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from forcespace.report.load import StudyResults
from forcespace.report.paper import PAPER_TEXT, paper_value
from forcespace.report.summary import COLUMNS, StudySummary
from forcespace.study.config import StatePoint

__all__ = [
    "STAGE_PLOT_MODULES",
    "ReportFigure",
    "Table",
    "render_png",
    "representative_points",
    "stage_figures",
]

STAGE_PLOT_MODULES: dict[str, tuple[str, ...]] = {
    "simulate": ("forcespace.plots.suspension", "forcespace.plots.simulation"),
    "tile": ("forcespace.plots.tiling",),
    "correlate": ("forcespace.plots.correlation",),
    "potential": ("forcespace.plots.potential",),
    "mc": ("forcespace.plots.montecarlo",),
    "freeenergy": ("forcespace.plots.freeenergy",),
    "rheology": ("forcespace.plots.rheology",),
}
"""Stage -> candidate plot modules (the first that imports is used)."""

PAPER_EXAMPLES: tuple[tuple[float, float], ...] = ((0.76, 10.0), (0.79, 5.0), (0.80, 100.0))
"""State points the paper shows in detail (radial fit; MC series; calibration point)."""

DPI = 90


@dataclasses.dataclass(frozen=True)
class Table:
    """A small table: column names and rows of plain values.

    ``flagged`` holds the ``(row, column)`` indices of cells the report shows in red
    (a value not to be trusted: a flagged mu*, a g2 not reproduced, an unconverged run).
    """

    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    flagged: frozenset[tuple[int, int]] = frozenset()


@dataclasses.dataclass(frozen=True)
class ReportFigure:
    """One figure of the report (PNG bytes plus what the report says beside it)."""

    id: str  # file stem, unique in the report: figures/<id>.png
    title: str
    section: str  # a stage name, or "summary"
    png: bytes
    stage: str  # stage whose results it draws
    keys: tuple[str, ...]  # content keys of those results
    params: str  # canonical JSON of the stage parameters (first point)
    paper: str = ""
    table: Table | None = None


def render_png(draw: Callable[[Any], None], figsize: tuple[float, float] = (5.2, 3.9)) -> bytes:
    """Run ``draw(fig)`` on a new Agg figure and return it as PNG bytes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    draw(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    return buffer.getvalue()


def representative_points(grid: Sequence[StatePoint]) -> tuple[StatePoint, ...]:
    """Grid points nearest the paper's examples (distance in phi and log10 sigma), unique."""
    out: list[StatePoint] = []
    for phi, sigma in PAPER_EXAMPLES:
        best = min(
            grid,
            key=lambda p: (
                ((p.phi - phi) / 0.01) ** 2 + (math.log10(p.sigma) - math.log10(sigma)) ** 2
            ),
        )
        if best not in out:
            out.append(best)
    return tuple(out)


def _plot_module(stage: str) -> Any | None:
    for name in STAGE_PLOT_MODULES.get(stage, ()):
        try:
            return importlib.import_module(name)
        except ImportError:
            continue
    return None


def _plot_functions(module: Any) -> list[tuple[str, Callable[..., Any], str]]:
    """``(name, function, mode)`` with mode ``"ax"`` (one result) or ``"axes"`` (a sequence)."""
    names = getattr(module, "__all__", None) or [n for n in dir(module) if n.startswith("plot_")]
    out = []
    for name in names:
        func = getattr(module, name, None)
        if not name.startswith("plot_") or not callable(func):
            continue
        try:
            sig = inspect.signature(func)
        except (TypeError, ValueError):
            continue
        required = [
            p
            for p in sig.parameters.values()
            if p.default is inspect.Parameter.empty
            and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
        ]
        if len(required) != 1:
            continue
        if "ax" in sig.parameters:
            out.append((name, func, "ax"))
        elif "axes" in sig.parameters:
            out.append((name, func, "axes"))
    return out


def _candidates(result: Any) -> list[Any]:
    """The result, then the sub-results a plot function may want instead."""
    out = [result]
    tilings = getattr(result, "tilings", None)
    if tilings:
        out.append(tilings[-1])
    snapshots = getattr(result, "snapshots", None)
    if snapshots:
        out.append(snapshots[-1])
    if getattr(result, "rheology", None) is not None:
        out.append(result.rheology)
    return out


def _all_candidates(
    results: StudyResults, stage: str, point: StatePoint | None, result: Any
) -> Iterator[Any]:
    """The result's candidates, then (loaded only if needed) its upstream results'."""
    yield from _candidates(result)
    spec = next(s for s in results.stages if s.name == stage)
    for up in spec.upstream:
        if results.is_point_stage(up) == (point is not None):
            try:
                upstream = results.load(up, point)
            except Exception:  # a missing upstream only removes candidates
                continue
            yield from _candidates(upstream)


def _title(name: str) -> str:
    return name.removeprefix("plot_").replace("_", " ")


TABLE_STAGE: dict[str, str] = {"simulate": "summarize", "potential": "correlate"}
"""Stage whose summary columns are tabled beside a stage's figures (default: itself)."""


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


def _draw_one(func: Callable[..., Any], mode: str, argument: Any, n_panels: int = 1) -> bytes:
    def draw(fig: Any) -> None:
        if mode == "ax":
            func(argument, ax=fig.add_subplot())
        else:
            func(argument, axes=fig.subplots(1, n_panels, squeeze=False)[0])

    size = (5.2, 3.9) if mode == "ax" else (3.6 * n_panels + 0.6, 3.4)
    return render_png(draw, size)


def stage_figures(
    results: StudyResults, summary: StudySummary
) -> tuple[list[ReportFigure], list[str]]:
    """Figures of every stage plot module; and ``skipped`` lines for those not drawn."""
    figures: list[ReportFigure] = []
    skipped: list[str] = []
    reps = representative_points(results.grid)
    for stage in STAGE_PLOT_MODULES:
        if not results.has(stage):
            continue
        module = _plot_module(stage)
        if module is None:
            skipped.append(f"{stage}: no plot module ({', '.join(STAGE_PLOT_MODULES[stage])})")
            continue
        functions = _plot_functions(module)
        point_stage = results.is_point_stage(stage)
        points: Sequence[StatePoint | None] = reps if point_stage else (None,)
        for name, func, mode in functions:
            if mode == "axes":
                fig = _sequence_figure(results, stage, name, func)
                if isinstance(fig, str):
                    skipped.append(fig)
                else:
                    figures.append(fig)
                continue
            for point in points:
                fig_or_reason = _point_figure(results, summary, stage, name, func, point)
                if isinstance(fig_or_reason, str):
                    skipped.append(fig_or_reason)
                else:
                    figures.append(fig_or_reason)
    return figures, skipped


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_")


def _point_figure(
    results: StudyResults,
    summary: StudySummary,
    stage: str,
    name: str,
    func: Callable[..., Any],
    point: StatePoint | None,
) -> ReportFigure | str:
    task = results.task(stage, point)
    where = "" if point is None else f" at {point.label}"
    try:
        result = results.load(stage, point)
    except Exception as exc:  # a missing result is reported, not fatal here
        return f"{stage}.{name}{where}: {exc}"
    errors = []
    png = None
    for candidate in _all_candidates(results, stage, point, result):
        try:
            png = _draw_one(func, "ax", candidate)
            break
        except Exception as exc:  # another engineer's plot may not fit this result
            errors.append(f"{type(exc).__name__}: {exc}")
    if png is None:
        return f"{stage}.{name}{where}: failed ({errors[0] if errors else 'no input'})"
    k = results.grid.index(point) if point is not None else None
    table = None if k is None else _point_table(summary, stage, k)
    suffix = "" if point is None else f"_{point.label}"
    return ReportFigure(
        id=_slug(f"{stage}_{name.removeprefix('plot_')}{suffix}"),
        title=f"{stage}: {_title(name)}{'' if point is None else f' ({point.label})'}",
        section=stage,
        png=png,
        stage=stage,
        keys=(task.key,),
        params=task.params.canonical_json(),
        paper=PAPER_TEXT.get(name.removeprefix("plot_"), ""),
        table=table,
    )


def _sequence_figure(
    results: StudyResults, stage: str, name: str, func: Callable[..., Any]
) -> ReportFigure | str:
    """A multi-panel plot across sigma at the largest phi."""
    phi = max(p.phi for p in results.grid)
    points = sorted((p for p in results.grid if p.phi == phi), key=lambda p: p.sigma)
    try:
        loaded = [results.load(stage, p) for p in points]
        png = _draw_one(func, "axes", loaded, n_panels=len(loaded))
    except Exception as exc:  # reported in the report's "not drawn" list
        return f"{stage}.{name}: failed ({type(exc).__name__}: {exc})"
    keys = tuple(results.task(stage, p).key for p in points)
    table = Table(
        ("panel", "phi", "sigma", "result key"),
        tuple((i + 1, p.phi, p.sigma, k) for i, (p, k) in enumerate(zip(points, keys))),
    )
    return ReportFigure(
        id=_slug(f"{stage}_{name.removeprefix('plot_')}_phi{phi:g}"),
        title=f"{stage}: {_title(name)} at phi = {phi:g}, sigma = "
        + ", ".join(f"{p.sigma:g}" for p in points),
        section=stage,
        png=png,
        stage=stage,
        keys=keys,
        params=results.task(stage, points[0]).params.canonical_json(),
        paper="Paper (Fig. 2a): g2 maps at several (phi, sigma); the lobes rotate and the "
        "anisotropy grows as sigma and phi increase."
        if stage == "correlate"
        else "",
        table=table,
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


def finite(values: np.ndarray) -> bool:
    """True if any entry is finite."""
    return bool(np.any(np.isfinite(np.asarray(values, dtype=float))))
