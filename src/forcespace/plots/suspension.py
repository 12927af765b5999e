"""Figures of stage 1: the viscosity time series and a snapshot's force network.

Never called by computation; each takes a result and an optional Axes.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _axes(ax: Any) -> Any:
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots()
    return ax


def plot_rheology(trajectory: Any, ax: Any = None, **kw: Any) -> Any:
    """Relative viscosity eta_r against strain (log scale), with the equilibration mark."""
    ax = _axes(ax)
    rh = trajectory.rheology
    ax.semilogy(rh.strain, rh.eta_r, **kw)
    ax.axvline(trajectory.params.equilibration_strain, color="0.6", ls="--", lw=0.8)
    ax.set_xlabel("strain")
    ax.set_ylabel(r"$\eta_r$")
    return ax


def plot_snapshot(snapshot: Any, ax: Any = None, *, max_width: float = 3.0) -> Any:
    """Disks and pair forces (line width proportional to |f|; contacts red, others blue)."""
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle

    ax = _axes(ax)
    disks = [Circle(tuple(x), r) for x, r in zip(snapshot.positions, snapshot.radii)]
    ax.add_collection(PatchCollection(disks, facecolor="0.9", edgecolor="0.5", lw=0.3))
    start = snapshot.positions[snapshot.pair_i]
    end = start + snapshot.branch_vectors
    f = np.linalg.norm(snapshot.pair_force, axis=1)
    width = max_width * f / f.max() if f.size and f.max() > 0 else np.zeros_like(f)
    colors = np.where(
        snapshot.contact_state[:, None] > 0, [[0.8, 0.1, 0.1, 1.0]], [[0.1, 0.3, 0.8, 1.0]]
    )
    ax.add_collection(
        LineCollection(np.stack((start, end), axis=1), linewidths=width, colors=colors)
    )
    lx, ly = snapshot.box_size
    ax.set_xlim(-lx / 2, lx / 2)
    ax.set_ylim(-ly / 2, ly / 2)
    ax.set_aspect("equal")
    return ax
