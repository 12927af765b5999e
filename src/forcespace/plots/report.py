"""Summary figures of a whole study (the report's figures across state points).

Each function draws on one :class:`~matplotlib.axes.Axes` (a new figure if
``ax`` is None) and returns it; none computes anything its inputs do not hold.

* :func:`plot_state`: any column of a :class:`~forcespace.report.summary.StudySummary`
  against sigma (one line per phi) or against phi (one line per sigma), with error
  bars and an optional reference line (the paper's value);
* :func:`plot_viscosity`: simulated eta_r(sigma) beside the theory
  eta = K mu* (mu* - mu_c)^-2 (seed Eq. 7, Fig. 4a);
* :func:`plot_eta_mu`: simulated eta_r against mu - mu_c (seed's constitutive plot);
* :func:`plot_mu_comparison`: theory mu* against simulated mu (decision 13);
* :func:`plot_flow_diagram`: the DST region S = d ln eta/d ln sigma > 1 in the
  (phi, sigma) plane, DST roots, jammed states (seed Fig. 4b);
* :func:`plot_mc_traces`: energy per vertex along each Monte Carlo run (convergence).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes

__all__ = [
    "plot_eta_mu",
    "plot_flow_diagram",
    "plot_mc_traces",
    "plot_mu_comparison",
    "plot_state",
    "plot_viscosity",
]


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.figure(figsize=(5.0, 3.8)).add_subplot()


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
) -> Axes:
    """Column ``column`` of ``summary`` against ``"sigma"`` (log axis) or ``"phi"``.

    One line per value of the other variable, error bars = the column's errors;
    ``reference`` draws a dashed horizontal line (e.g. the paper's sigma_box = 15).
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


def plot_viscosity(flow: Any, ax: Axes | None = None) -> Axes:
    """eta_r(sigma): simulation (points with errors) and theory (lines), per phi."""
    ax = _axes(ax)
    for a, colour in zip(range(flow.phi.size), _colours(flow.phi.size)):
        label = f"$\\phi = {flow.phi[a]:g}$"
        if flow.eta_sim is not None:
            err = None if flow.eta_sim_err is None else np.nan_to_num(flow.eta_sim_err[a])
            ax.errorbar(
                flow.sigma,
                flow.eta_sim[a],
                yerr=err,
                fmt="o",
                ms=4,
                capsize=2,
                color=colour,
                label=f"{label} simulation",
            )
        eta = np.where(np.isfinite(flow.eta_fine[a]), flow.eta_fine[a], np.nan)
        if np.any(np.isfinite(eta) & (eta > 0)):
            ax.plot(flow.sigma_fine, eta, "-", color=colour, lw=1.2, label=f"{label} theory")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\sigma_{xy}/\sigma_0$")
    ax.set_ylabel(r"$\eta_r$")
    ax.legend(fontsize="xx-small", ncol=2)
    return ax


def plot_eta_mu(flow: Any, ax: Axes | None = None) -> Axes:
    """Simulated eta_r against mu - mu_c (log-log), with the law's slope -2 as a guide."""
    ax = _axes(ax)
    if flow.eta_sim is None or flow.mu_sim is None:
        ax.text(0.5, 0.5, "no simulated rheology", ha="center", transform=ax.transAxes)
        return ax
    mu_c = flow.mu_c_simulation if flow.mu_c_simulation is not None else np.nanmin(flow.mu_sim)
    dmu = flow.mu_sim - mu_c
    for a, colour in zip(range(flow.phi.size), _colours(flow.phi.size)):
        ok = dmu[a] > 0
        ax.plot(
            dmu[a, ok], flow.eta_sim[a, ok], "o", color=colour, label=f"$\\phi={flow.phi[a]:g}$"
        )
    ok = dmu > 0
    if np.any(ok) and flow.sim_law_prefactor is not None and np.isfinite(flow.sim_law_prefactor):
        x = np.geomspace(dmu[ok].min(), dmu[ok].max(), 50)
        ax.plot(
            x,
            flow.sim_law_prefactor * (x + mu_c) * x**-2.0,
            "k--",
            lw=0.9,
            label=rf"$K\mu(\mu-\mu_c)^{{-2}}$, $\mu_c={mu_c:.3g}$",
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\mu - \mu_c$")
    ax.set_ylabel(r"$\eta_r$")
    ax.legend(fontsize="x-small")
    return ax


def plot_mu_comparison(summary: Any, ax: Axes | None = None) -> Axes:
    """Theory mu* (calibrated f_p*) against the simulated mu = sigma_xy/P, with y = x."""
    ax = _axes(ax)
    mu_sim, mu_sim_err = summary.column("mu_sim")
    mu_th, mu_th_err = summary.column("mu_star")
    phis = np.unique(summary.phi)
    for colour, phi in zip(_colours(phis.size), phis):
        idx = summary.phi == phi
        ax.errorbar(
            mu_sim[idx],
            mu_th[idx],
            xerr=np.nan_to_num(mu_sim_err[idx]),
            yerr=np.nan_to_num(mu_th_err[idx]),
            fmt="o",
            ms=4,
            capsize=2,
            color=colour,
            label=f"$\\phi = {phi:g}$",
        )
    finite = np.concatenate([mu_sim[np.isfinite(mu_sim)], mu_th[np.isfinite(mu_th)]])
    if finite.size:
        lo, hi = float(finite.min()), float(finite.max())
        pad = 0.05 * (hi - lo or 1.0)
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k:", lw=0.9, label="$y = x$")
    ax.set_xlabel(r"$\mu$ (simulation)")
    ax.set_ylabel(r"$\mu^*$ (theory)")
    ax.legend(fontsize="x-small")
    return ax


def plot_flow_diagram(flow: Any, ax: Axes | None = None) -> Axes:
    """DST region (S > 1, shaded), theory and simulation DST roots, jammed grid states."""
    ax = _axes(ax)
    phi, sig = flow.phi, flow.sigma_fine
    region = np.asarray(flow.dst_region_fine, dtype=float)
    if region.any() and phi.size >= 2:
        ax.contourf(sig, phi, region, levels=[0.5, 1.5], colors=["tab:orange"], alpha=0.35)
    for a in range(phi.size):
        roots = flow.dst_roots[a][np.isfinite(flow.dst_roots[a])]
        ax.plot(
            roots,
            np.full(roots.size, phi[a]),
            "o",
            color="tab:red",
            ms=5,
            label="theory DST root" if a == 0 else None,
        )
        sim_roots = getattr(flow, "dst_roots_sim", None)
        if sim_roots is not None:
            r = sim_roots[a][np.isfinite(sim_roots[a])]
            ax.plot(
                r,
                np.full(r.size, phi[a]),
                "s",
                mfc="none",
                color="tab:blue",
                ms=6,
                label="simulation DST root" if a == 0 else None,
            )
    pp, ss = np.meshgrid(phi, flow.sigma, indexing="ij")
    jam = np.asarray(flow.jammed, dtype=bool)
    ax.plot(ss[~jam], pp[~jam], ".", color="0.4", label="flowing ($\\mu^* > \\mu_c$)")
    ax.plot(ss[jam], pp[jam], "x", color="k", label="jammed ($\\mu^* \\leq \\mu_c$)")
    if getattr(flow, "dst_line_wc", None) is not None and flow.phi_line is not None:
        ax.plot(
            flow.dst_line_wc,
            flow.phi_line,
            "--",
            color="tab:green",
            lw=1.0,
            label="Wyart-Cates DST line",
        )
    if np.isfinite(flow.phi_dst):
        ax.axhline(
            flow.phi_dst,
            color="tab:red",
            lw=0.7,
            ls=":",
            label=f"$\\phi_{{DST}}$ = {flow.phi_dst:.3f}",
        )
    ax.set_xscale("log")
    ax.set_xlabel(r"$\sigma_{xy}/\sigma_0$")
    ax.set_ylabel(r"$\phi$")
    ax.legend(fontsize="xx-small")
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
