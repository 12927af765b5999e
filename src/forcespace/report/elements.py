"""What the report's page is made of: a :class:`Table` of numbers and a :class:`ReportFigure`.

A :class:`ReportFigure` is one PNG with everything the report states beside it:
its title, section, the stage and result keys it was drawn from, those results'
parameters (provenance), the paper's corresponding value, and a :class:`Table`
of the numbers behind it.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from forcespace.study.config import StatePoint

__all__ = ["ReportFigure", "Table", "point_title"]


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
    caption: str = ""  # what the marks are, in the page's words ($...$ maths allowed)
    point: StatePoint | None = None  # the state point of a per-point figure (page groups)


def point_title(point: StatePoint) -> str:
    """A panel's title naming its state point, e.g. ``$\\phi$ = 0.76, $\\sigma/\\sigma_0$ = 10``."""
    return rf"$\phi$ = {point.phi:g}, $\sigma/\sigma_0$ = {point.sigma:g}"
