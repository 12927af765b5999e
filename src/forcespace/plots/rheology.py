"""Figures of stage 7 (seed Fig. 4, SI viscosity figures, the DST flow diagram), from a FlowDiagram.

Each function draws on ``ax`` (a new figure if None) and returns it; none is called
by the computation.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from forcespace.plots.axes import axes_or_new
from forcespace.rheology.diagram import FlowDiagram

_axes = axes_or_new

WYART_CATES_LABELS: dict[str, str] = {
    "phi_j0": r"$\phi_J^0$",
    "phi_jmu": r"$\phi_J^\mu$",
    "sigma_star": r"$\sigma^*/\sigma_0$",
    "beta": r"$\beta$",
    "alpha_s": r"$\alpha_s$",
}
"""The Wyart-Cates parameters' symbols (the legend's "at bound" note, the report's table)."""


def _legend(ax: Any, extra: list[tuple[str, str, str]], **kw: Any) -> None:
    """The axes' legend plus black proxy entries ``(linestyle, marker, label)`` for what the
    colours (one per phi) share, e.g. lines = theory, points = simulation."""
    from matplotlib.lines import Line2D

    handles, labels = ax.get_legend_handles_labels()
    for ls, marker, label in extra:
        handles.append(Line2D([], [], color="k", ls=ls, marker=marker, ms=4, lw=0.9))
        labels.append(label)
    kw.setdefault("fontsize", "x-small")
    ax.legend(handles, labels, **kw)


def _sigma_limits(ax: Any, fd: FlowDiagram) -> None:
    """The stress axis spans the grid's stresses (the fine curves run no further)."""
    ax.set_xlim(float(fd.sigma_fine[0]), float(fd.sigma_fine[-1]))


def log_window(reference: Any, fallback: Any, span: float = 30.0) -> tuple[float, float] | None:
    """Axis limits [min/span, max*span] of the finite positive ``reference`` values (the
    simulation's), or of ``fallback``'s 5-95 percentiles; None when there are none.

    Keeps a theory curve that diverges at mu* = mu_c (by construction at the point
    mu_c is taken from) from stretching a log axis over tens of decades.

    >>> log_window([10.0, 100.0], [1.0, 1e30], span=10.0)
    (1.0, 1000.0)
    """
    ref = np.asarray(reference, dtype=float) if reference is not None else np.empty(0)
    ref = ref[np.isfinite(ref) & (ref > 0)]
    if ref.size == 0:
        alt = np.asarray(fallback, dtype=float)
        alt = alt[np.isfinite(alt) & (alt > 0)]
        if alt.size == 0:
            return None
        ref = np.percentile(alt, [5.0, 95.0])
    return float(ref.min() / span), float(ref.max() * span)


def plot_mu_star(fd: FlowDiagram, ax: Any = None) -> Any:
    """Seed Fig. 4: mu*(sigma) per phi (points with errors, the interpolant as lines)."""
    ax = _axes(ax)
    for a, phi in enumerate(fd.phi):
        pts = ax.errorbar(fd.sigma, fd.mu_star[a], yerr=fd.mu_star_err[a], fmt="o",
                          label=f"$\\phi$={phi:.3f}")  # fmt: skip
        ax.plot(fd.sigma_fine, fd.mu_fine[a], "-", color=pts[0].get_color())
    ax.axhline(fd.mu_c, color="k", ls=":", lw=0.8, label=rf"$\mu_c$ = {fd.mu_c:.3f}")
    ax.set_xscale("log")
    _sigma_limits(ax, fd)
    ax.set_xlabel(r"$\sigma_{xy}/\sigma_0$")
    ax.set_ylabel(r"$\mu^*$")
    _legend(ax, [("none", "o", r"$\mu^*$ $\pm$ 1 s.e."), ("-", "", "interpolant")])
    return ax


def plot_dst_condition(fd: FlowDiagram, ax: Any = None, phi_index: int = -1) -> Any:
    """Seed Fig. 4 inset: both sides of Eq. 8 against sigma at one phi; crossings = DST."""
    ax = _axes(ax)
    a = phi_index % fd.phi.size
    ax.plot(fd.sigma_fine, fd.dst_lhs_fine[a], label=r"$(\sigma/\mu)|d\mu/d\sigma|$")
    ax.plot(fd.sigma_fine, fd.dst_rhs_fine[a], label=r"$(\mu-\mu_c)/(\mu+\mu_c)$")
    for k, r in enumerate(fd.dst_roots[a][np.isfinite(fd.dst_roots[a])]):
        ax.axvline(r, color="k", lw=0.6, ls="--", label="DST root" if k == 0 else None)
    ax.set_xscale("log")
    _sigma_limits(ax, fd)
    ax.set_xlabel(r"$\sigma_{xy}/\sigma_0$")
    ax.set_ylabel("the two sides of seed Eq. 8")
    ax.set_title(f"$\\phi$ = {fd.phi[a]:.3f}, $\\mu_c$ = {fd.mu_c:.3f}")
    ax.legend(fontsize="small")
    return ax


def plot_viscosity(fd: FlowDiagram, ax: Any = None, simulation: bool = True) -> Any:
    """SI viscosity figure: eta(sigma) per phi from the theory (lines), simulation (points)."""
    ax = _axes(ax)
    extra = [("-", "", r"theory $K\mu^*(\mu^*-\mu_c)^{-2}$")]
    sim = simulation and fd.eta_sim is not None
    if sim:
        extra.append((":", "o", r"simulation $\pm$ 1 s.e."))
    wc = fd.eta_wc_fine if simulation else None
    if wc is not None:
        at_bound = tuple(getattr(fd, "wyart_cates_at_bound", None) or ())
        note = f" ({', '.join(WYART_CATES_LABELS.get(n, n) for n in at_bound)} at bound)"
        extra.append(("--", "", "Wyart-Cates fit" + (note if at_bound else "")))
    for a, phi in enumerate(fd.phi):
        line = ax.plot(fd.sigma_fine, fd.eta_fine[a], "-", label=f"$\\phi$={phi:.3f}")
        if sim:
            err = None if fd.eta_sim_err is None else fd.eta_sim_err[a]
            ax.errorbar(fd.sigma, fd.eta_sim[a], yerr=err, fmt="o:", lw=0.8, capsize=2,
                        color=line[0].get_color())  # fmt: skip
        if wc is not None:
            ax.plot(fd.sigma_fine, wc[a], "--", lw=0.9, color=line[0].get_color())
    # the DST line eta ~ sigma (gamma_dot constant), through the data it is read against
    shown = fd.eta_sim if simulation and fd.eta_sim is not None else fd.eta_fine
    finite = shown[np.isfinite(shown)]
    if finite.size:
        ref = np.median(finite) * fd.sigma_fine / np.median(fd.sigma_fine)
        ax.plot(fd.sigma_fine, ref, color="0.4", ls="-.", lw=0.8, label=r"$\eta \sim \sigma$ (DST)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _sigma_limits(ax, fd)
    window = log_window(fd.eta_sim if simulation else None, fd.eta_fine, span=2.0)
    if window is not None:  # the theory diverges where mu* reaches mu_c
        ax.set_ylim(*window)
    ax.set_xlabel(r"$\sigma_{xy}/\sigma_0$")
    ax.set_ylabel(r"$\eta_r = \eta/\eta_0$")
    _legend(ax, extra)
    return ax


def plot_eta_vs_mu(fd: FlowDiagram, ax: Any = None) -> Any:
    """SI figure: simulated eta_r against simulated mu with K mu (mu - mu_c)^-2."""
    ax = _axes(ax)
    if fd.eta_sim is None or fd.mu_sim is None:
        raise ValueError("the diagram has no simulated eta and mu")
    for a, phi in enumerate(fd.phi):
        ax.errorbar(fd.mu_sim[a], fd.eta_sim[a],
                    yerr=None if fd.eta_sim_err is None else fd.eta_sim_err[a],
                    xerr=None if fd.mu_sim_err is None else fd.mu_sim_err[a],
                    fmt="o", ms=4, capsize=2, label=f"$\\phi$={phi:.3f}")  # fmt: skip
    mu_c = fd.mu_c_simulation if fd.mu_c_simulation is not None else fd.mu_c
    k = fd.sim_law_prefactor if fd.sim_law_prefactor is not None else 1.0
    lo, hi = np.nanmin(fd.mu_sim), np.nanmax(fd.mu_sim)
    mu = np.linspace(max(mu_c + 1e-3 * (hi - mu_c), lo), hi, 200)
    ax.plot(mu, k * mu / (mu - mu_c) ** 2, "k-",
            label=rf"${k:.3g}\,\mu(\mu-\mu_c)^{{-2}}$, $\mu_c$={mu_c:.3f}")  # fmt: skip
    ax.set_yscale("log")
    window = log_window(fd.eta_sim, fd.eta_sim, span=2.0)
    if window is not None:  # the law diverges at mu_c: the axis spans the data, not it
        ax.set_ylim(*window)
    ax.set_xlabel(r"$\mu = \sigma_{xy}/P$ (simulation)")
    ax.set_ylabel(r"$\eta_r = \eta/\eta_0$ (simulation)")
    ax.legend(
        fontsize="x-small", title=r"points: simulation $\pm$ 1 s.e.", title_fontsize="x-small"
    )
    return ax


def plot_flow_curves(fd: FlowDiagram, ax: Any = None) -> Any:
    """Flow curves gamma_dot(sigma) of the theory (lines) and the simulation (points)."""
    ax = _axes(ax)
    extra = [("-", "", "theory")]
    if fd.gamma_dot_sim is not None:
        extra.append(("none", "o", r"simulation $\pm$ 1 s.e."))
    for a, phi in enumerate(fd.phi):
        line = ax.plot(fd.gamma_dot_fine[a], fd.sigma_fine, "-", label=f"$\\phi$={phi:.3f}")
        if fd.gamma_dot_sim is not None:
            # gamma_dot = sigma / eta_r: its relative error is eta_r's
            rel = None if fd.eta_sim_err is None or fd.eta_sim is None else (
                fd.eta_sim_err[a] / fd.eta_sim[a])  # fmt: skip
            ax.errorbar(fd.gamma_dot_sim[a], fd.sigma, fmt="o", ms=4, capsize=2,
                        xerr=None if rel is None else np.abs(fd.gamma_dot_sim[a] * rel),
                        color=line[0].get_color())  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(float(fd.sigma_fine[0]), float(fd.sigma_fine[-1]))
    window = log_window(fd.gamma_dot_sim, fd.gamma_dot_fine, span=2.0)
    if window is not None:  # the theory's rate falls to zero where mu* reaches mu_c
        ax.set_xlim(*window)
    ax.set_xlabel(r"$\dot\gamma/\dot\gamma_0$")
    ax.set_ylabel(r"$\sigma_{xy}/\sigma_0$")
    _legend(ax, extra)
    return ax


def plot_flow_diagram(fd: FlowDiagram, ax: Any = None) -> Any:
    """DST flow diagram in (phi, sigma): theory, simulation and Wyart-Cates side by side."""
    ax = _axes(ax)
    pp = np.repeat(fd.phi[:, None], fd.sigma_fine.size, axis=1)
    ss = np.repeat(fd.sigma_fine[None, :], fd.phi.size, axis=0)
    ax.scatter(pp[fd.dst_region_fine], ss[fd.dst_region_fine], s=4, color="C0", alpha=0.3,
               label="DST region (theory)")  # fmt: skip
    for k in range(fd.dst_roots.shape[1]):
        ax.errorbar(fd.phi, fd.dst_roots[:, k], yerr=np.nan_to_num(fd.dst_roots_err[:, k]),
                    fmt="o", c="C0", label="DST roots (theory)" if not k else None)  # fmt: skip
        if fd.dst_roots_sim is not None:
            ax.plot(fd.phi, fd.dst_roots_sim[:, k], "s", mfc="none", color="C1",
                    label="DST roots (simulation)" if k == 0 else None)  # fmt: skip
    lo, hi = float(fd.sigma_fine[0]), float(fd.sigma_fine[-1])

    def shown(y: Any) -> bool:  # a line with a point in the window (else no legend entry)
        y = np.asarray(y, dtype=float)
        return bool(np.any(np.isfinite(y) & (y >= lo) & (y <= hi)))

    if fd.dst_line_wc is not None and fd.phi_line is not None:
        drawn = [k for k in range(fd.dst_line_wc.shape[1]) if shown(fd.dst_line_wc[:, k])]
        for k in drawn:
            ax.plot(fd.phi_line, fd.dst_line_wc[:, k], "-", color="C2",
                    label="Wyart-Cates DST" if k == drawn[0] else None)  # fmt: skip
        if fd.sigma_sj_wc is not None and shown(fd.sigma_sj_wc):
            ax.plot(fd.phi_line, fd.sigma_sj_wc, "--", color="C3", label="Wyart-Cates SJ")
    jam = fd.jammed
    if np.any(jam):
        pj, sj = np.meshgrid(fd.phi, fd.sigma, indexing="ij")
        ax.plot(pj[jam], sj[jam], "x", color="k", label=r"$\mu^* \leq \mu_c$")
    ax.set_yscale("log")
    ax.set_ylim(lo, hi)
    ax.set_xlabel(r"$\phi$")
    ax.set_ylabel(r"$\sigma_{xy}/\sigma_0$")
    ax.legend(fontsize="x-small")
    return ax


def plot_mu_comparison(fd: FlowDiagram, ax: Any = None) -> Any:
    """mu* from the theory against mu from the simulations, with the diagonal."""
    ax = _axes(ax)
    if fd.mu_sim is None:
        raise ValueError("the diagram has no simulated mu")
    for a, phi in enumerate(fd.phi):
        ax.errorbar(fd.mu_sim[a], fd.mu_star[a], yerr=fd.mu_star_err[a],
                    xerr=None if fd.mu_sim_err is None else fd.mu_sim_err[a], fmt="o",
                    label=f"$\\phi$={phi:.3f}")  # fmt: skip
    lo = float(np.nanmin([np.nanmin(fd.mu_sim), np.nanmin(fd.mu_star)]))
    hi = float(np.nanmax([np.nanmax(fd.mu_sim), np.nanmax(fd.mu_star)]))
    ax.plot([lo, hi], [lo, hi], "k:", lw=0.8, label=r"$\mu^* = \mu$")
    ax.set_xlabel(r"$\mu = \sigma_{xy}/P$ (simulation)")
    ax.set_ylabel(r"$\mu^*$ (theory)")
    ax.legend(fontsize="x-small", title=r"$\pm$ 1 s.e.", title_fontsize="x-small")
    return ax
