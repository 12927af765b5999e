"""Figures of stage 5: the MC g2 beside the data g2 (seed Fig. 2c), mu trajectory and histogram."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes

from forcespace.paper import IDEAL_GAS_MU_STAR
from forcespace.plots.axes import axes_or_new
from forcespace.plots.correlation import FORCE_UNIT

__all__ = ["plot_g2_comparison", "plot_mu_histogram", "plot_mu_trajectory"]


_axes = axes_or_new


def plot_mu_trajectory(run: Any, ax: Axes | None = None, **kw: Any) -> Axes:
    """mu against production sweep; the title gives tau_mu and n_eff_mu when recorded."""
    ax = _axes(ax)
    kw.setdefault("lw", 0.8)
    ax.plot(run.sweep, run.mu, **kw)
    ax.set_xlim(float(np.min(run.sweep)), float(np.max(run.sweep)))
    ax.set_xlabel("Monte Carlo sweep")
    ax.set_ylabel(r"$\mu$")
    tau, n_eff = getattr(run, "tau_mu", np.nan), getattr(run, "n_eff_mu", np.nan)
    if np.isfinite(tau):
        every = run.params.record_every
        ok = "" if getattr(run, "converged", False) else ", not converged"
        ax.set_title(rf"$\tau_\mu$ = {tau * every:.3g} sweeps, $n_{{eff}}$ = {n_eff:.3g}{ok}")
    return ax


def plot_mu_histogram(run: Any, ax: Axes | None = None, bins: int = 40, **kw: Any) -> Axes:
    """Normalized histogram of the sampled mu (ideal-gas optimum 0.3572 marked)."""
    ax = _axes(ax)
    mu = np.asarray(run.mu, dtype=float)
    if mu.size and np.ptp(mu) == 0.0:  # the box never moved: a histogram has no width
        ax.axvline(mu[0], color="C0", lw=2.0,
                   label=rf"sampled: all {mu.size} records at $\mu$ = {mu[0]:.4g}")  # fmt: skip
        ax.set_yticks([])
    else:
        kw.setdefault("label", f"sampled ({len(run.mu)} records)")
        ax.hist(run.mu, bins=bins, density=True, **kw)
    ax.axvline(
        IDEAL_GAS_MU_STAR, color="k", ls="--", lw=0.8,
        label=rf"ideal gas $\mu^*$ = {IDEAL_GAS_MU_STAR:g}",
    )  # fmt: skip
    ax.set_xlabel(r"$\mu$")
    ax.set_ylabel(r"$P(\mu)$")
    ax.legend(fontsize="small")
    return ax


def plot_g2_comparison(
    target: Any, sampled: Any, axes: Any = None, h_max: float = 5.0, **kw: Any
) -> Any:
    """Three panels: target g2, sampled g2, their difference (on the target's bins)."""
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(1, 3, figsize=(12, 4))
    xe, ye = np.asarray(target.x_edges), np.asarray(target.y_edges)
    g_t, g_s = np.asarray(target.g2), np.asarray(sampled.g2)
    hi = float(np.nanpercentile(g_t, 99.5))
    for ax, g, title in ((axes[0], g_t, "data"), (axes[1], g_s, "Monte Carlo")):
        mesh = ax.pcolormesh(xe, ye, g.T, vmin=0, vmax=hi, **kw)
        ax.set_title(rf"$g_2$ ({title})")
        ax.figure.colorbar(mesh, ax=ax, label=r"$g_2(\vec h)$")
    d = g_s - g_t
    lim = float(np.nanpercentile(np.abs(d), 99)) or 1.0
    mesh = axes[2].pcolormesh(xe, ye, d.T, cmap="RdBu_r", vmin=-lim, vmax=lim)
    axes[2].set_title(r"Monte Carlo $-$ data")
    axes[2].figure.colorbar(mesh, ax=axes[2], label=r"$\Delta g_2$")
    for ax in axes:
        ax.set_xlim(-h_max, h_max)
        ax.set_ylim(-h_max, h_max)
        ax.set_aspect("equal")
        ax.set_xlabel(f"$h_x$ [{FORCE_UNIT}]")
        ax.set_ylabel(f"$h_y$ [{FORCE_UNIT}]")
    return axes
