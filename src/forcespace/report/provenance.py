"""The page's tables about the study itself: the overview (study, grid, results,
study-wide numbers), every result file, and the software versions."""

from __future__ import annotations

import importlib.metadata
import math
import platform
from collections.abc import Sequence
from typing import Any

from forcespace.report.elements import Table
from forcespace.report.load import StudyResults
from forcespace.report.numbers import phi_dst_text
from forcespace.report.points import figure_points
from forcespace.report.summary import StudySummary
from forcespace.study.runner import Task

__all__ = ["overview_table", "results_table", "software_versions"]


def software_versions() -> dict[str, str]:
    """Versions of Python, forcespace and its numerical stack, and the sparse solver."""
    out = {"Python": platform.python_version(), "platform": platform.platform()}
    for name in (
        "forcespace",
        "numpy",
        "scipy",
        "numba",
        "h5py",
        "dask",
        "distributed",
        "matplotlib",
        "mkl",
        "qdldl",
        "scikit-sparse",
        "freud-analysis",
    ):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    from forcespace.suspension.resistance import resolve_solver

    names = {"pardiso": "oneMKL PARDISO", "cholmod": "CHOLMOD (scikit-sparse)", "qdldl": "qdldl"}
    small, large = resolve_solver("auto", 200), resolve_solver("auto", 2000)
    out["sparse solver"] = (
        names[large] if small == large else f"{names[small]} (N < 1000), {names[large]}"
    )
    return out


def _points_text(results: StudyResults, points: str) -> str:
    """Where the per-point figures are drawn, for the overview."""
    drawn = figure_points(results.grid, points)
    if points == "all":
        return f"at every state point ({len(drawn)}; forcespace report --points all)"
    return (
        f"at {len(drawn)} of {len(results.grid)} state points, those nearest the paper's "
        f"examples: {', '.join(p.label for p in drawn)} (forcespace report --points "
        "representative; --points all draws every point)"
    )


def _overview_scalars(summary: StudySummary) -> list[tuple[str, Any]]:
    """The study-wide numbers, phi_DST as a value or a bound (:func:`phi_dst_text`)."""
    sc = summary.scalars
    rows: list[tuple[str, Any]] = []
    for key, value in sc.items():
        if key == "phi_dst":
            value = phi_dst_text(value, summary.phi, sc.get("phi_dst_err", math.nan))
        elif key == "phi_dst_sim":
            value = phi_dst_text(value, summary.phi)
        elif key == "phi_dst_err":
            continue
        rows.append((key, value))
    return rows


def overview_table(
    results: StudyResults, summary: StudySummary, missing: Sequence[Task], points: str
) -> Table:
    """The page's first table: the study, its grid, how many results are complete
    (``missing``: the tasks without one), where the per-point figures are drawn, and the
    study-wide numbers."""
    study = results.study
    return Table(
        ("item", "value"),
        (
            ("study", study.name),
            ("study file", str(results.study_file)),
            (
                "state points",
                f"{len(study.grid)}: phi in {sorted({p.phi for p in study.grid})}, "
                f"sigma in {sorted({p.sigma for p in study.grid})}",
            ),
            ("results", f"{len(results.tasks) - len(missing)} of {len(results.tasks)} complete"),
            ("per-point figures", _points_text(results, points)),
            *_overview_scalars(summary),
        ),
    )


def results_table(results: StudyResults, missing: Sequence[Task]) -> Table:
    """Every result of the study: its stage, point, content key, file and whether it is
    complete (not in ``missing``)."""
    return Table(
        ("stage", "point", "key", "file", "complete"),
        tuple(
            (
                t.stage,
                t.point.label if t.point else "(study)",
                t.key,
                str(t.path.relative_to(results.root)),
                t not in missing,
            )
            for t in results.tasks
        ),
    )
