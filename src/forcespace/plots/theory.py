"""The test the paper proposes: the theory's mu* beside the simulated mu, point by point.

Each function draws on one :class:`~matplotlib.axes.Axes` (a new figure if ``ax``
is None) and returns it; none computes anything its inputs do not hold (the
summary's columns ``mu_sim``, ``mu_star``, ``mu_star_paper``, ``f_p_star_implied``
and its scalars ``f_p_star``, ``paper_f_p_star``).

* :func:`plot_theory_vs_simulation`: mu* by the corrected route and by the paper's
  literal route against the simulated mu, with error bars and the line y = x;
* :func:`plot_implied_f_p_star`: the f_p* for which each point's own box is the
  free-energy minimum, against sigma (one line per phi), with the grid's calibrated
  f_p* as a horizontal line. A theory with one f_p* can only track mu if these agree.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from forcespace.plots.axes import axes_or_new

__all__ = ["plot_implied_f_p_star", "plot_theory_vs_simulation"]

ROUTES: tuple[tuple[str, str, str], ...] = (
    ("mu_star", "o", r"$\mu^*$ corrected route"),
    ("mu_star_paper", "s", r"$\mu^*$ paper's literal route"),
)
"""(summary column, marker, legend label) of the theory routes drawn."""


def _axes(ax: Any = None) -> Any:
    return axes_or_new(ax, figsize=(5.0, 3.8))


def _zero_nan(errors: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(errors), errors, 0.0)


def plot_theory_vs_simulation(summary: Any, ax: Axes | None = None) -> Axes:
    """mu* (both routes, different markers) against the simulated mu, and y = x.

    The axes span the finite data (values plus their error bars) with a small margin,
    the same range on both axes, so that a point on the diagonal is a theory that
    reproduces the simulation.
    """
    ax = _axes(ax)
    x, x_err = summary.column("mu_sim")
    lo, hi = math.inf, -math.inf
    for column, marker, label in ROUTES:
        y, y_err = summary.column(column)
        ok = np.isfinite(x) & np.isfinite(y)
        if not np.any(ok):
            continue
        ex, ey = _zero_nan(x_err[ok]), _zero_nan(y_err[ok])
        ax.errorbar(
            x[ok],
            y[ok],
            xerr=ex,
            yerr=ey,
            marker=marker,
            ms=5,
            ls="none",
            capsize=2,
            mfc="none" if marker == "s" else None,
            label=label,
        )
        lo = min(lo, float(np.min(x[ok] - ex)), float(np.min(y[ok] - ey)))
        hi = max(hi, float(np.max(x[ok] + ex)), float(np.max(y[ok] + ey)))
    if not math.isfinite(lo):  # nothing to draw: show the empty comparison on [0, 1]
        lo, hi = 0.0, 1.0
    pad = 0.05 * (hi - lo) if hi > lo else 0.05 * max(abs(hi), 1e-3)
    lo, hi = lo - pad, hi + pad
    ax.plot([lo, hi], [lo, hi], "k--", lw=0.9, label="$y = x$")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_xlabel(r"$\mu = \sigma_{xy}/P$ (simulation)")
    ax.set_ylabel(r"$\mu^*$ (theory)")
    ax.legend(fontsize="x-small")
    return ax


def plot_implied_f_p_star(summary: Any, ax: Axes | None = None) -> Axes:
    """f_p* implied by each point's own box against sigma, one line per phi.

    The grid's calibrated f_p* (``summary.scalars["f_p_star"]``) is the dashed line,
    the paper route's (``"paper_f_p_star"``) the dotted one, where finite.
    """
    import matplotlib as mpl

    ax = _axes(ax)
    values, errors = summary.column("f_p_star_implied")
    groups = np.unique(summary.phi)
    cmap = mpl.colormaps["viridis"]
    for colour, phi in zip(cmap(np.linspace(0.0, 0.85, max(groups.size, 1))), groups):
        idx = np.flatnonzero(summary.phi == phi)
        idx = idx[np.argsort(summary.sigma[idx])]
        ax.errorbar(
            summary.sigma[idx],
            values[idx],
            yerr=_zero_nan(errors[idx]),
            marker="o",
            ms=4,
            capsize=2,
            color=colour,
            label=rf"$\phi = {phi:g}$",
        )
    for key, style, label in (
        ("f_p_star", "--", "calibrated"),
        ("paper_f_p_star", ":", "paper route"),
    ):
        ref = float(summary.scalars.get(key, math.nan))
        if math.isfinite(ref):
            ax.axhline(ref, ls=style, color="k", lw=0.9, label=f"{label} $f_p^*$ = {ref:.3g}")
    sigma = np.asarray(summary.sigma, dtype=float)
    sigma = sigma[np.isfinite(sigma) & (sigma > 0)]
    if sigma.size:  # limits from the grid, so that an all-NaN column still has a log axis
        ax.set_xscale("log")
        ax.set_xlim(float(sigma.min()) / 1.5, float(sigma.max()) * 1.5)
    if not np.any(np.isfinite(values)):
        ax.text(
            0.5,
            0.3,
            "no implied $f_p^*$ (no NVT runs)",
            transform=ax.transAxes,
            ha="center",
            va="center",
            fontsize="small",
        )
    ax.set_xlabel(r"$\sigma_{xy}/\sigma_0$")
    ax.set_ylabel(r"$f_p^*$ implied by the point's box")
    ax.legend(fontsize="x-small")
    return ax
