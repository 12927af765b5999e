"""How mu runs along sigma and phi: the trends of the simulation and of both theory routes.

:func:`sigma_trend` says, step by step, where a column does not fall along sigma;
:func:`trend` is the sign of one row from end to end, and :func:`trend_table` sets the
simulation's trends beside the theory's, flagging a direction that differs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from forcespace.report.elements import Table
from forcespace.report.summary import StudySummary

__all__ = ["sigma_trend", "trend", "trend_table"]


def sigma_trend(summary: StudySummary, column: str) -> str:
    """How ``column`` runs along sigma, row by phi row, step by step (not end to end).

    Counts the rows that fall at every step between adjacent stresses with a value, and
    names every run of steps that does not fall: where it rises (or is flat), between
    which stresses, at which phi, and whether the rise is within one combined standard
    error. A row with fewer values than stresses says how many it has.

    >>> s = StudySummary.from_rows(
    ...     np.array([0.76] * 3 + [0.78] * 3), np.array([1.0, 10, 100] * 2),
    ...     [{"mu_sim": (v, 0.001)} for v in (0.5, 0.4, 0.3, 0.5, 0.3, 0.4)])
    >>> sigma_trend(s, "mu_sim")
    'falls monotonically in 1 of 2 phi rows; rises between sigma = 10 and 100 at phi = 0.78'
    """
    values, errors = summary.column(column)
    monotone = total = 0
    notes: list[str] = []
    skipped: list[str] = []
    for phi in np.unique(summary.phi):
        idx = np.flatnonzero(summary.phi == phi)
        idx = idx[np.argsort(summary.sigma[idx])]
        ok = idx[np.isfinite(values[idx])]
        if ok.size < 2:
            if idx.size >= 2:
                skipped.append(f"phi = {phi:g} not counted ({ok.size} of {idx.size} values)")
            continue
        total += 1
        v, e, s = values[ok], errors[ok], summary.sigma[ok]
        steps = np.diff(v)
        if np.all(steps < 0):
            monotone += 1
        k = 0
        while k < steps.size:  # each run of steps that do not fall
            if steps[k] < 0:
                k += 1
                continue
            end = k
            while end + 1 < steps.size and steps[end + 1] >= 0:
                end += 1
            rise = v[end + 1] - v[k]
            err = math.hypot(*(x if np.isfinite(x) else 0.0 for x in (e[k], e[end + 1])))
            word = "rises" if rise > 0 else "is flat"
            within = " (within 1 s.e.)" if err > 0 and rise <= err else ""
            notes.append(
                f"{word} between sigma = {s[k]:g} and {s[end + 1]:g} at phi = {phi:g}{within}"
            )
            k = end + 1
        if ok.size < idx.size:
            notes.append(f"phi = {phi:g} has values at {ok.size} of {idx.size} stresses")
    if total == 0:
        return "n/a (no phi row with two values)"
    head = f"falls monotonically in {monotone} of {total} phi rows"
    return "; ".join([head, *notes, *skipped])


_SIGNS = {1: "rises", -1: "falls", 0: "flat"}


def trend(x: np.ndarray, y: np.ndarray) -> str:
    """Sign of dy/dx from the lowest to the highest x, and whether every step agrees.

    ``"falls (every step)"``, ``"rises (2 of 3 steps)"``, ...; ``"n/a"`` with fewer than
    two points or a NaN at either end; a NaN in between leaves the steps ``"n/a"``.

    >>> trend(np.array([1.0, 10.0, 100.0]), np.array([0.5, 0.4, 0.3]))
    'falls (every step)'
    >>> trend(np.array([1.0, 10.0, 100.0]), np.array([0.5, 0.6, 0.3]))
    'falls (1 of 2 steps)'
    >>> trend(np.array([1.0, 10.0]), np.array([np.nan, 0.3]))
    'n/a'
    """
    order = np.argsort(np.asarray(x, dtype=float))
    y = np.asarray(y, dtype=float)[order]
    if y.size < 2 or not np.all(np.isfinite(y[[0, -1]])):
        return "n/a"
    sign = int(np.sign(y[-1] - y[0]))
    if not np.all(np.isfinite(y)):
        return f"{_SIGNS[sign]} (steps n/a)"
    steps = np.sign(np.diff(y)).astype(int)
    agree = int(np.sum(steps == sign))
    if agree == steps.size:
        return f"{_SIGNS[sign]} (every step)"
    return f"{_SIGNS[sign]} ({agree} of {steps.size} steps)"


_TREND_ROUTES: tuple[tuple[str, str], ...] = (
    ("mu_sim", "simulation"),
    ("mu_star", "theory, corrected route"),
    ("mu_star_paper", "theory, paper's route"),
)


def trend_table(summary: StudySummary) -> Table:
    """d mu/d sigma at each phi and d mu/d phi at each sigma: simulation and both routes.

    A theory cell whose direction differs from the simulation's is flagged (red).
    """
    rows: list[tuple[Any, ...]] = []
    flagged: set[tuple[int, int]] = set()
    for along, fixed_name, fixed, moving in (
        ("sigma", "phi", summary.phi, summary.sigma),
        ("phi", "sigma", summary.sigma, summary.phi),
    ):
        for value in np.unique(fixed):
            idx = np.flatnonzero(fixed == value)
            cells = [trend(moving[idx], summary.column(c)[0][idx]) for c, _ in _TREND_ROUTES]
            sim = cells[0].split(" ")[0]
            for j, cell in enumerate(cells[1:], start=3):
                if sim != "n/a" and cell != "n/a" and cell.split(" ")[0] != sim:
                    flagged.add((len(rows), j))
            rows.append((f"d mu / d {along}", f"{fixed_name} = {value:g}", *cells))
    return Table(
        ("derivative", "at", *(label for _, label in _TREND_ROUTES)),
        tuple(rows),
        frozenset(flagged),
    )
