"""Figures of stage 6 (seed Fig. 3, SI N_v scaling and convergence), from a FreeEnergyCurve.

Each function draws on ``ax`` (a new figure if None) and returns it; none is called
by the computation.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from forcespace.freeenergy.curve import FreeEnergyCurve
from forcespace.plots.axes import axes_or_new

_axes = axes_or_new


def plot_epsilon(curve: FreeEnergyCurve, ax: Any = None, n_v: int | None = None, **kw: Any) -> Any:
    """Seed Fig. 3: eps(mu, N_v) of the paper's estimator (largest N_v by default), with errors."""
    ax = _axes(ax)
    paper = curve.paper
    if paper is None:
        raise ValueError("the curve has no paper-estimator samples")
    sizes = paper.n_v.tolist()
    k = sizes.index(n_v) if n_v is not None else len(sizes) - 1
    kw.setdefault("label", f"$N_v$ = {sizes[k]}")
    ax.errorbar(paper.mu, paper.epsilon[k], yerr=paper.epsilon_err[k], marker="o", capsize=2, **kw)
    ax.set_xlabel(r"$\mu$")
    ax.set_ylabel(r"$\epsilon(\mu, N_v)$")
    ax.legend(fontsize="small", title=r"$\pm$ 1 s.e.", title_fontsize="small")
    return ax


def plot_free_energy(curve: FreeEnergyCurve, ax: Any = None, **kw: Any) -> Any:
    """Seed Fig. 3 inset: f(mu) (seed Eq. 6, min 0) by each estimator, mu* marked.

    The paper and mechanical curves are lines on the mu grid; the NPT estimate is
    drawn as markers on its histogram's own points (``npt_f_mu``), which may all lie
    between two grid points. A flagged mu* (``<name>_mu_star_flag``) is labelled so.
    """
    ax = _axes(ax)
    ax.plot(curve.mu, curve.f_ideal, color="0.6", ls=":", label="ideal gas")
    styles = {"paper": "o-", "mechanical": "s-", "npt": "^"}
    for name, (mu_star, err) in curve.estimates().items():
        f = getattr(curve, f"{name}_f")
        x = curve.mu
        if name == "npt" and curve.npt_f_mu is not None:
            x = curve.npt_f_mu
        label = f"{name}: $\\mu^*$={mu_star:.4f}"
        if getattr(curve, f"{name}_mu_star_flag", ""):
            label += " (flagged)"
        line = ax.plot(x, f, styles[name], label=label, **kw)
        if np.isfinite(mu_star) and np.isfinite(err):
            ax.axvspan(mu_star - err, mu_star + err, color=line[0].get_color(), alpha=0.2,
                       label=rf"{name}: $\mu^*$ $\pm$ 1 s.e.")  # fmt: skip
        elif np.isfinite(mu_star):  # no error worth drawing (e.g. the paper's at n_eff ~ 1)
            ax.axvline(mu_star, color=line[0].get_color(), ls="--", lw=0.8,
                       label=rf"{name}: $\mu^*$ (no error)")  # fmt: skip
    ax.set_xlabel(r"$\mu$")
    ax.set_ylabel(r"$f(\mu) - f_{\min}$")
    ax.legend(fontsize="small")
    return ax


def plot_nv_scaling(curve: FreeEnergyCurve, ax: Any = None, power: float = 3.0) -> Any:
    """SI scaling collapse: eps/N_v^power against mu for every N_v (log scale)."""
    ax = _axes(ax)
    paper = curve.paper
    if paper is None:
        raise ValueError("the curve has no paper-estimator samples")
    for k, n in enumerate(paper.n_v):
        scale = float(n) ** power
        ax.errorbar(paper.mu, np.abs(paper.epsilon[k]) / scale, yerr=paper.epsilon_err[k] / scale,
                    fmt="o-", ms=4, capsize=2, label=f"{n}")  # fmt: skip
    ax.set_yscale("log")
    ax.set_xlabel(r"$\mu$")
    ax.set_ylabel(rf"$|\epsilon| / N_v^{{{power:g}}}$")
    ax.legend(title=r"$N_v$ ($\pm$ 1 s.e.)", fontsize="small")
    return ax


def plot_convergence(curve: FreeEnergyCurve, ax: Any = None) -> Any:
    """SI convergence check: mu-average of eps against N_MC per N_v, min n_eff in the label."""
    ax = _axes(ax)
    paper = curve.paper
    if paper is None:
        raise ValueError("the curve has no paper-estimator samples")
    for k, n in enumerate(paper.n_v):
        mean = np.trapezoid(paper.epsilon_running[k], paper.mu, axis=0) / np.ptp(paper.mu)
        label = f"$N_v$={n}, min $n_{{eff}}$={np.nanmin(paper.n_eff[k]):.3g}"
        ax.plot(paper.checkpoints, mean, "o-", label=label)
    ax.set_xscale("log")
    ax.set_xlabel(r"$N_{MC}$")
    ax.set_ylabel(r"$\int \epsilon\, d\mu / \int d\mu$")
    ax.legend(fontsize="small")
    return ax


def plot_mechanical(curve: FreeEnergyCurve, ax: Any = None) -> Any:
    """The mechanical route: p_ex = <dU/dmu>/(N A') at the nodes and 1/A - f_p*; root = mu*."""
    from forcespace.freeenergy.ideal import box_area_array
    from forcespace.freeenergy.mechanical import fit_p_ex

    ax = _axes(ax)
    mech = curve.mechanical
    if mech is None:
        raise ValueError("the curve has no mechanical-route samples")
    fit = fit_p_ex(mech, curve.params.mechanical_degree)
    fine = np.linspace(mech.mu.min(), mech.mu.max(), 200)
    ax.errorbar(mech.mu, mech.p_ex, yerr=mech.p_ex_err, fmt="o", capsize=2,
                label=r"$p_{ex}$ (NVT) $\pm$ 1 s.e.")  # fmt: skip
    ax.plot(fine, fit(fine), "-", label="fit")
    ax.plot(fine, 1.0 / box_area_array(fine, mech.sigma) - curve.f_p_star, "--",
            label=r"$1/A - f_p^*$")  # fmt: skip
    if curve.mechanical_mu_star is not None and np.isfinite(curve.mechanical_mu_star):
        ax.axvline(curve.mechanical_mu_star, color="k", lw=0.8,
                   label=rf"root $\mu^*$ = {curve.mechanical_mu_star:.4f}")  # fmt: skip
    ax.set_xlabel(r"$\mu$")
    ax.set_ylabel(r"$\langle \partial U/\partial\mu \rangle / (N A')$ [$F_s^{-2}$]")
    ax.legend(fontsize="small")
    return ax
