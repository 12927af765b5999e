"""Figures of stage 2: the force network (seed Fig. 1a) and the force tiling (Fig. 1b).

Plots only read results; computation never calls them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import EllipseCollection, LineCollection, PolyCollection

from forcespace.plots.axes import axes_or_new
from forcespace.plots.correlation import FORCE_UNIT

__all__ = ["plot_force_network", "plot_tiling"]


def _axes(ax: Any = None) -> Any:
    return axes_or_new(ax, figsize=(6, 6))


def plot_force_network(snapshot: Any, ax: Axes | None = None, *, width: float = 3.0) -> Axes:
    """Seed Fig. 1a: grains with their pair forces as lines between centres.

    Line width is proportional to |f_ij| (the largest gets ``width`` points);
    contacts (contact state > 0) are drawn in red, lubricated / repulsive pairs in
    blue. Bonds across the periodic boundary are drawn from i to the image of j.
    """
    ax = _axes(ax)
    pos = np.asarray(snapshot.positions)
    radii = np.asarray(snapshot.radii)
    ax.add_collection(
        EllipseCollection(
            2 * radii,
            2 * radii,
            np.zeros_like(radii),
            units="xy",
            offsets=pos,
            offset_transform=ax.transData,
            facecolors="0.92",
            edgecolors="0.5",
            linewidths=0.4,
        )
    )
    f = np.asarray(snapshot.pair_force)
    mag = np.hypot(f[:, 0], f[:, 1])
    start = pos[snapshot.pair_i]
    seg = np.stack([start, start + np.asarray(snapshot.branch_vectors)], axis=1)
    contact = np.asarray(snapshot.contact_state) > 0
    lw = width * mag / max(float(mag.max()), 1e-300)
    for sel, colour, label in (
        (~contact, "tab:blue", "lubrication / repulsion"),
        (contact, "tab:red", "contact"),
    ):
        ax.add_collection(LineCollection(seg[sel], linewidths=lw[sel], colors=colour, label=label))
    cell = snapshot.cell
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]) - 0.5
    ax.plot(*cell.cartesian(corners).T, color="k", lw=0.8, label="sheared periodic cell")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("$x/a$")
    ax.set_ylabel("$y/a$")
    # beside the axes: inside, it hides the grains of a corner
    ax.legend(
        title=r"width $\propto |f|$",
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        fontsize="x-small",
        title_fontsize="x-small",
    )
    return ax


def plot_tiling(
    tiling: Any, ax: Axes | None = None, *, copies: int = 1, show_box: bool = True
) -> Axes:
    """Seed Fig. 1b: the force tiling, one polygon per grain, periodic copies shaded.

    The tiles of the frame are drawn coloured by their area (larger: more stressed
    grains); the copies translated by k1 Gamma(a1) + k2 Gamma(a2), |k| <= ``copies``,
    in grey; virtual crossing vertices' tiles (degenerate parallelograms) in white.
    The box spanned by Gamma_x and Gamma_y is outlined.
    """
    ax = _axes(ax)
    off = np.asarray(tiling.tile_offsets)
    verts = np.asarray(tiling.tile_vertices)
    polys = [verts[off[k] : off[k + 1]] for k in range(off.size - 1)]
    real = np.asarray(tiling.node_particle) >= 0
    areas = np.array([0.5 * abs(np.sum(_shoelace(p))) for p in polys])
    lat = np.asarray(tiling.lattice)
    for k1 in range(-copies, copies + 1):
        for k2 in range(-copies, copies + 1):
            if k1 == 0 and k2 == 0:
                continue
            shift = k1 * lat[:, 0] + k2 * lat[:, 1]
            ax.add_collection(
                PolyCollection(
                    [p + shift for p in polys], facecolors="0.85", edgecolors="0.6", linewidths=0.2
                )
            )
    coll = PolyCollection(
        [p for p, r in zip(polys, real) if r],
        array=areas[real],
        cmap="viridis",
        edgecolors="k",
        linewidths=0.3,
    )
    ax.add_collection(coll)
    ax.add_collection(
        PolyCollection(
            [p for p, r in zip(polys, real) if not r],
            facecolors="w",
            edgecolors="k",
            linewidths=0.3,
        )
    )
    if show_box:
        gx, gy = np.asarray(tiling.gamma_x), np.asarray(tiling.gamma_y)
        box = np.array([[0, 0], gx, gx + gy, gy, [0, 0]]) + np.min(verts, axis=0)
        ax.plot(box[:, 0], box[:, 1], color="tab:red", lw=1.0, label=r"$\Gamma_x, \Gamma_y$")
        ax.legend(loc="upper right", fontsize="small")
    ax.figure.colorbar(coll, ax=ax, label=f"tile area [{FORCE_UNIT}$^2$]")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel(f"$h_x$ [{FORCE_UNIT}]")
    ax.set_ylabel(f"$h_y$ [{FORCE_UNIT}]")
    return ax


def _shoelace(p: np.ndarray) -> np.ndarray:
    return p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]
