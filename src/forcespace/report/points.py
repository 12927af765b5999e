"""Where the report draws its per-point figures, and the points of a multi-panel figure.

A per-point figure is drawn at every grid point (``points="all"``) or only at the
study's representative state points (``points="representative"``,
:func:`representative_points`: the grid points nearest the paper's examples (0.76,
10), (0.79, 5) and (0.80, 100)), which keeps a large study's report a few MB; an
``across_sigma`` or ``across_phi`` figure draws the points of :func:`sequence_points`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from forcespace.study.config import StatePoint

__all__ = [
    "ACROSS_PHI_PANELS",
    "PAPER_EXAMPLES",
    "POINT_CHOICES",
    "figure_points",
    "representative_points",
    "sequence_points",
]


PAPER_EXAMPLES: tuple[tuple[float, float], ...] = ((0.76, 10.0), (0.79, 5.0), (0.80, 100.0))
"""State points the paper shows in detail (radial fit; MC series; calibration point)."""


POINT_CHOICES: tuple[str, ...] = ("all", "representative")
"""Where the per-point figures are drawn (:func:`figure_points`): at every grid point, or
only at the :func:`representative_points` (a 26-point study's report stays a few MB)."""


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


def figure_points(grid: Sequence[StatePoint], points: str = "all") -> tuple[StatePoint, ...]:
    """The state points the per-point figures are drawn at (:data:`POINT_CHOICES`):
    ``"all"``, every grid point in order of phi then sigma; ``"representative"``, the
    :func:`representative_points`.

    >>> grid = [StatePoint(f, s) for f in (0.80, 0.76) for s in (100, 10)]
    >>> [p.label for p in figure_points(grid)]
    ['phi0.76_sigma10', 'phi0.76_sigma100', 'phi0.8_sigma10', 'phi0.8_sigma100']
    >>> len(figure_points(grid, "representative"))
    3
    """
    if points == "all":
        return tuple(sorted(grid, key=lambda p: (p.phi, p.sigma)))
    if points == "representative":
        return representative_points(grid)
    raise ValueError(f"points = {points!r}: expected one of {', '.join(POINT_CHOICES)}")


ACROSS_PHI_PANELS = 3
"""Panels of the ``across_phi`` figure: the paper's Fig. 2a shows three phi."""


def sequence_points(grid: Sequence[StatePoint], along: str) -> tuple[list[StatePoint], str]:
    """The points of an ``across_sigma`` (``along = "sigma"``: every sigma at the largest
    phi) or ``across_phi`` figure (the phi rows at the largest sigma that every phi row
    holds, else the largest sigma), in order, and the fixed coordinate as text.

    Across phi, a grid of more than :data:`ACROSS_PHI_PANELS` phi rows gives three, as
    the paper's Fig. 2a: the lowest, the middle one (the lower of two) and the highest,
    and the text says so.

    >>> grid = [StatePoint(f, s) for f in (0.76, 0.79) for s in (1, 20, 100)][:-1]
    >>> points, fixed = sequence_points(grid, "phi")
    >>> [p.label for p in points], fixed.endswith("= 20")
    (['phi0.76_sigma20', 'phi0.79_sigma20'], True)
    >>> grid = [StatePoint(f, 10) for f in (0.76, 0.77, 0.78, 0.79)]
    >>> points, fixed = sequence_points(grid, "phi")
    >>> [p.phi for p in points]
    [0.76, 0.77, 0.79]
    >>> print(fixed.split("; ")[1])
    3 of the 4 $\\phi$ rows: the lowest, the middle and the highest
    """
    if along == "sigma":
        phi = max(p.phi for p in grid)
        points = sorted((p for p in grid if p.phi == phi), key=lambda p: p.sigma)
        return points, f"$\\phi$ = {phi:g} (the grid's largest)"
    rows = {p.phi for p in grid}
    shared = [s for s in {p.sigma for p in grid} if {p.phi for p in grid if p.sigma == s} == rows]
    sigma = max(shared) if shared else max(p.sigma for p in grid)
    points = sorted((p for p in grid if p.sigma == sigma), key=lambda p: p.phi)
    fixed = f"$\\sigma/\\sigma_0$ = {sigma:g}"
    if len(points) > ACROSS_PHI_PANELS:
        n = len(points)
        points = [points[0], points[(n - 1) // 2], points[-1]]
        fixed += f"; 3 of the {n} $\\phi$ rows: the lowest, the middle and the highest"
    return points, fixed
