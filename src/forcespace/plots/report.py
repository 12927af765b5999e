"""Summary figures of a whole study (the report's figures across state points).

Each function draws on one :class:`~matplotlib.axes.Axes` (a new figure if
``ax`` is None) and returns it; none computes anything its inputs do not hold.

* :func:`plot_state`: any column of a :class:`~forcespace.report.summary.StudySummary`
  against sigma (one line per phi) or against phi (one line per sigma), with error
  bars and an optional reference line (the paper's value);
* :func:`plot_mc_traces`: energy per vertex along each Monte Carlo run (convergence).

The stage-7 figures (viscosity, eta against mu, mu theory against simulation, the
DST flow diagram) are :mod:`forcespace.plots.rheology`'s; the report draws them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from forcespace.plots.axes import axes_or_new

__all__ = ["plot_mc_traces", "plot_state"]


def _axes(ax: Any = None) -> Any:
    return axes_or_new(ax, figsize=(5.0, 3.8))


def _colours(n: int) -> list[Any]:
    import matplotlib as mpl

    cmap = mpl.colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, 0.85, max(n, 1))]


def plot_state(
    summary: Any,
    column: str,
    ax: Axes | None = None,
    *,
    against: str = "sigma",
    reference: float | None = None,
    reference_label: str = "paper",
    log_y: bool | None = None,
) -> Axes:
    """Column ``column`` of ``summary`` against ``"sigma"`` (log axis) or ``"phi"``.

    One line per value of the other variable, error bars = the column's errors;
    ``reference`` draws a dashed horizontal line (e.g. the paper's sigma_box = 15).
    ``log_y``: a logarithmic y axis; by default (None) where the values are all positive
    and span more than a decade (a viscosity, a clustering peak), so that the lowest row
    is not a flat line at the bottom.
    """
    ax = _axes(ax)
    values, errors = summary.column(column)
    x_all, group_all = (
        (summary.sigma, summary.phi) if against == "sigma" else (summary.phi, summary.sigma)
    )
    groups = np.unique(group_all)
    for colour, group in zip(_colours(groups.size), groups):
        idx = np.flatnonzero(group_all == group)
        idx = idx[np.argsort(x_all[idx])]
        name = r"\phi" if against == "sigma" else r"\sigma/\sigma_0"
        err = np.where(np.isfinite(errors[idx]), errors[idx], 0.0)
        ax.errorbar(
            x_all[idx],
            values[idx],
            yerr=err,
            marker="o",
            ms=4,
            capsize=2,
            color=colour,
            label=f"${name} = {group:g}$",
        )
    finite = values[np.isfinite(values)]
    if log_y is None:
        log_y = bool(finite.size and finite.min() > 0 and finite.max() > 10.0 * finite.min())
    if log_y:
        ax.set_yscale("log")
    if reference is not None and np.isfinite(reference):
        ax.axhline(reference, ls="--", color="k", lw=0.9, label=f"{reference_label}: {reference:g}")
    if against == "sigma":
        ax.set_xscale("log")
        ax.set_xlabel(r"$\sigma_{xy}/\sigma_0$")
    else:
        ax.set_xlabel(r"$\phi$")
    ax.set_ylabel(summary.label(column))
    ax.legend(fontsize="x-small")
    return ax


def plot_mc_traces(runs: Sequence[Any], labels: Sequence[str], ax: Axes | None = None) -> Axes:
    """U/N_v against sweep for each Monte Carlo run (equilibration and convergence)."""
    ax = _axes(ax)
    for run, label, colour in zip(runs, labels, _colours(len(runs))):
        n_v = run.final_s.shape[0]
        ax.plot(run.sweep, np.asarray(run.energy) / n_v, "-", lw=0.9, color=colour, label=label)
    ax.set_xlabel("sweep")
    ax.set_ylabel(r"$U/N_v$")
    if len(runs) <= 12:
        ax.legend(fontsize="xx-small")
    return ax
