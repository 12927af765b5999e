"""Figures of stage 4: the effective potential (seed Fig. 2b).

``plot_potential`` draws V on a Cartesian window (the tabulated potential evaluated by
its own kernel, hard core included); ``plot_potential_cuts`` draws V along rays.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import TwoSlopeNorm

from forcespace.plots.axes import axes_or_new
from forcespace.plots.correlation import FORCE_UNIT

__all__ = ["plot_potential", "plot_potential_cuts"]


_axes = axes_or_new


def plot_potential(
    potential: Any, ax: Axes | None = None, h_max: float = 5.0, n: int = 201,
    v_lim: float = 1.0, cmap: str = "RdBu_r", **kw: Any,
) -> Axes:  # fmt: skip
    """V(h_x, h_y) on [-h_max, h_max]^2, diverging colours clipped at +-``v_lim``."""
    ax = _axes(ax)
    x = np.linspace(-h_max, h_max, n)
    hx, hy = np.meshgrid(x, x, indexing="ij")
    v = potential.evaluate(np.stack([hx, hy], axis=-1))
    v = np.clip(np.where(np.isfinite(v), v, v_lim), -v_lim, v_lim)
    mesh = ax.pcolormesh(x, x, v.T, cmap=cmap, norm=TwoSlopeNorm(0.0, -v_lim, v_lim), **kw)
    ax.figure.colorbar(mesh, ax=ax, label=rf"$\beta V(\vec h)$ (clipped at $\pm${v_lim:g})")
    ax.set_aspect("equal")
    ax.set_xlabel(f"$h_x$ [{FORCE_UNIT}]")
    ax.set_ylabel(f"$h_y$ [{FORCE_UNIT}]")
    return ax


def plot_potential_cuts(
    potential: Any, ax: Axes | None = None, angles_deg: Sequence[float] = (0, 45, 90, 135),
    r_max: float | None = None, **kw: Any,
) -> Axes:  # fmt: skip
    """V along rays h = r (cos theta, sin theta) for a few angles theta."""
    ax = _axes(ax)
    r = np.linspace(0.05, r_max or potential.cutoff, 400)
    for a in angles_deg:
        t = np.deg2rad(a)
        ax.plot(r, potential.evaluate(np.column_stack([r * np.cos(t), r * np.sin(t)])),
                label=rf"$\theta = {a:g}^\circ$", **kw)  # fmt: skip
    ax.axhline(0.0, color="0.5", lw=0.5)
    ax.set_xlabel(rf"$|\vec h|$ [{FORCE_UNIT}]")
    ax.set_ylabel(r"$\beta V$")
    ax.set_xlim(float(r[0]), float(r[-1]))
    ax.legend(fontsize="small")
    return ax
