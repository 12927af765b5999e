"""Figures of stage 1: the viscosity time series and a snapshot's force network.

Never called by computation; each takes a result and an optional Axes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from forcespace.plots.axes import axes_or_new

_axes = axes_or_new


def plot_rheology(trajectory: Any, ax: Any = None, **kw: Any) -> Any:
    """Relative viscosity eta_r against strain (log scale), with the equilibration mark."""
    ax = _axes(ax)
    rh = trajectory.rheology
    kw.setdefault("label", "simulation")
    ax.semilogy(rh.strain, rh.eta_r, **kw)
    ax.axvline(trajectory.params.equilibration_strain, color="0.6", ls="--", lw=0.8,
               label="end of equilibration")  # fmt: skip
    ax.set_xlim(float(np.min(rh.strain)), float(np.max(rh.strain)))
    ax.set_xlabel(r"strain $\gamma$")
    ax.set_ylabel(r"$\eta_r = \eta/\eta_0$")
    ax.legend(fontsize="small")
    return ax


def plot_snapshot(snapshot: Any, ax: Any = None, *, max_width: float = 3.0) -> Any:
    """Disks and pair forces (line width proportional to |f|; contacts red, others blue)."""
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle

    ax = _axes(ax)
    disks = [Circle(tuple(x), r) for x, r in zip(snapshot.positions, snapshot.radii)]
    shown = ax.add_collection(PatchCollection(disks, facecolor="0.9", edgecolor="0.5", lw=0.3))
    # the box cuts disks and bonds at its edges: the cut-off parts must not take room
    # from the labels and the legend in a constrained layout
    shown.set_in_layout(False)
    start = snapshot.positions[snapshot.pair_i]
    end = start + snapshot.branch_vectors
    f = np.linalg.norm(snapshot.pair_force, axis=1)
    width = max_width * f / f.max() if f.size and f.max() > 0 else np.zeros_like(f)
    colors = np.where(
        snapshot.contact_state[:, None] > 0, [[0.8, 0.1, 0.1, 1.0]], [[0.1, 0.3, 0.8, 1.0]]
    )
    ax.add_collection(
        LineCollection(np.stack((start, end), axis=1), linewidths=width, colors=colors)
    ).set_in_layout(False)
    from matplotlib.lines import Line2D

    lx, ly = snapshot.box_size
    ax.set_xlim(-lx / 2, lx / 2)
    ax.set_ylim(-ly / 2, ly / 2)
    ax.set_aspect("equal")
    ax.set_anchor("W")  # the square box at the left of its slot, the legend beside it
    ax.set_xlabel("$x/a$")
    ax.set_ylabel("$y/a$")
    ax.legend(
        handles=[
            Line2D([], [], color=(0.8, 0.1, 0.1), label="contact"),
            Line2D([], [], color=(0.1, 0.3, 0.8), label="lubrication / repulsion"),
        ],
        title="width $\\propto |f|$",
        loc="upper left",  # beside the axes: inside, it hides the grains of a corner
        bbox_to_anchor=(1.02, 1.0),
        fontsize="x-small",
        title_fontsize="x-small",
    )
    return ax
