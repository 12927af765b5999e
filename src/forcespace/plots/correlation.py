"""Figures of stage 3: g2 maps (seed Fig. 2a), the radial fit (SI), clustering and lobe measures.

Plots read :class:`~forcespace.correlation.g2.PairCorrelation` values and never
compute anything the result does not hold (except evaluating the fitted form).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize, TwoSlopeNorm

from forcespace.correlation.clustering import g2_model
from forcespace.plots.axes import axes_or_new

__all__ = [
    "FORCE_UNIT",
    "MEASURES",
    "g2_norm",
    "plot_g2_map",
    "plot_g2_maps",
    "plot_lobe_profile",
    "plot_measure",
    "plot_radial_fit",
    "plot_radial_fits",
]


FORCE_UNIT = "$F_s$"
"""The tiling's force unit, on every force-space axis: the state point's forces divided by
one constant so that the mean Gamma_yy of its frames is 15 (``TilingParams.scale``)."""


def _err(cov: float, boot: float) -> float:
    """The frame-bootstrap error where it was made, else the covariance error."""
    return boot if np.isfinite(boot) else cov


# name -> (label, value getter, error getter)
MEASURES: dict[str, tuple[str, Any, Any]] = {
    "peak_height": (
        "$H$",
        lambda c: c.clustering.peak_height,
        lambda c: _err(c.clustering.peak_height_err, c.clustering.peak_height_boot_err),
    ),
    "xi_hwhm": (
        r"$\xi$ (HWHM)",
        lambda c: c.clustering.xi_hwhm,
        lambda c: _err(c.clustering.xi_hwhm_err, c.clustering.xi_hwhm_boot_err),
    ),
    "xi_fwhm": (
        r"$2\xi$ (FWHM)",
        lambda c: c.clustering.xi_fwhm,
        lambda c: 2 * _err(c.clustering.xi_hwhm_err, c.clustering.xi_hwhm_boot_err),
    ),
    "intensity": (
        r"$\mathcal{I}$",
        lambda c: c.clustering.intensity,
        lambda c: _err(c.clustering.intensity_err, c.clustering.intensity_boot_err),
    ),
    "theta_1": (r"$\theta_1$ [deg]", lambda c: c.lobes.theta_1, lambda c: c.lobes.theta_1_err),
    "theta_2": (r"$\theta_2$ [deg]", lambda c: c.lobes.theta_2, lambda c: c.lobes.theta_2_err),
}


_axes = axes_or_new


def g2_norm(
    results: Sequence[Any], extent: float | None = None, spread: float | None = None
) -> Normalize:
    """A colour scale centred on g2 = 1 shared by ``results``.

    ``spread``: half-range of the scale (default: the 99th percentile of |g2 - 1| over
    the maps, within ``extent`` of the origin if given, ignoring the clustering peak
    |h| < 0.5, and at most 1 so that the scale starts at g2 >= 0). A percentile, not the
    maximum, so that a few noisy bins do not wash out the anisotropy; the saturated
    clustering peak is the price.
    """
    if spread is None:
        spread = 0.0
        for corr in results:
            xc, yc = np.meshgrid(corr.x_centres, corr.y_centres, indexing="ij")
            r = np.hypot(xc, yc)
            keep = r >= 0.5
            if extent is not None:
                keep &= r <= extent
            if np.any(keep):
                spread = max(spread, float(np.nanpercentile(np.abs(corr.g2[keep] - 1.0), 99)))
        spread = min(spread, 1.0) or 1.0
    return TwoSlopeNorm(vcenter=1.0, vmin=1.0 - spread, vmax=1.0 + spread)


def plot_g2_map(
    corr: Any,
    ax: Axes | None = None,
    *,
    norm: Normalize | None = None,
    extent: float | None = None,
    cmap: str = "RdBu_r",
    colorbar: bool = True,
    title: str | None = None,
) -> Axes:
    """The 2D g2(h_x, h_y) map (seed Fig. 2a), colour scale centred on 1.

    ``extent``: show |h_x|, |h_y| <= extent (default: the whole window).
    """
    ax = _axes(ax)
    norm = g2_norm([corr], extent) if norm is None else norm
    mesh = ax.pcolormesh(
        corr.x_edges, corr.y_edges, corr.g2.T, cmap=cmap, norm=norm, shading="flat"
    )
    ax.set_aspect("equal")
    if extent is not None:
        ax.set_xlim(-extent, extent)
        ax.set_ylim(-extent, extent)
    ax.set_xlabel(f"$h_x$ [{FORCE_UNIT}]")
    ax.set_ylabel(f"$h_y$ [{FORCE_UNIT}]")
    if title:
        ax.set_title(title)
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, label=r"$g_2(\vec h)$")
    return ax


def plot_g2_maps(
    results: Sequence[Any],
    axes: Sequence[Axes] | None = None,
    *,
    titles: Sequence[str] | None = None,
    extent: float | None = 6.0,
    cmap: str = "RdBu_r",
) -> list[Axes]:
    """Several g2 maps side by side on one shared colour scale centred on 1."""
    if axes is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(4 * len(results), 3.6))
        axes = fig.subplots(1, len(results), squeeze=False)[0]
    norm = g2_norm(results, extent)
    out = []
    for k, (corr, ax) in enumerate(zip(results, axes)):
        title = titles[k] if titles is not None else None
        last = k == len(results) - 1
        out.append(
            plot_g2_map(corr, ax, norm=norm, extent=extent, cmap=cmap, colorbar=last, title=title)
        )
    return out


def plot_radial_fit(
    corr: Any, ax: Axes | None = None, *, h_max: float | None = None, log: bool = False
) -> Axes:
    """Radial g2(h) with errors and the SI fit 1 + C(exp(1/(a + b h^2)) - 1) (SI figure).

    ``h_max``: right end of the plot (default 2 x the fit range); ``log``: log-log axes
    of g2 - 1 (the SI inset).
    """
    ax = _axes(ax)
    h_max = 2.0 * corr.clustering.fit_h_max if h_max is None else h_max
    r = corr.r_centres
    sel = r <= h_max
    y = corr.g2_radial[sel] - (1.0 if log else 0.0)
    ax.errorbar(
        r[sel], y, yerr=corr.g2_radial_err[sel], fmt=".", ms=3, lw=0.6, label="data (±1 s.e.)"
    )
    fit = corr.clustering
    if fit.converged:
        hh = np.linspace(r[sel][0] if log else 0.0, h_max, 400)
        model = g2_model(hh, fit.c, fit.a, fit.b) - (1.0 if log else 0.0)
        label = f"fit: C={fit.c:.3g}, a={fit.a:.3g}, b={fit.b:.3g}"
        ax.plot(hh, model, "-", lw=1.2, label=label)
        ax.axvline(
            fit.xi_hwhm,
            ls=":",
            lw=0.8,
            color="k",
            label=rf"$\xi$ = {fit.xi_hwhm:.3g} {FORCE_UNIT} (HWHM)",
        )
    if log:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlabel(f"$h = |\\vec h|$ [{FORCE_UNIT}]")
    ax.set_ylabel("$g_2(h) - 1$" if log else "$g_2(h)$")
    ax.set_xlim(0.0 if not log else None, h_max)
    ax.legend(fontsize="small")
    return ax


def plot_radial_fits(results: Sequence[Any], axes: Sequence[Axes]) -> list[Axes]:
    """:func:`plot_radial_fit` of each result on its own axes (small multiples), one shared
    logarithmic y range (the peak grows from g2 ~ 3 to a few hundred across a grid: on a
    shared linear axis the weak panels are flat lines); the legend on the first panel only
    (the marks are the same on every one)."""
    out = [plot_radial_fit(corr, ax) for corr, ax in zip(results, axes)]
    shown = []
    for corr in results:
        sel = corr.r_centres <= 2.0 * corr.clustering.fit_h_max
        y = np.asarray(corr.g2_radial[sel], dtype=float)
        top = y + np.nan_to_num(np.asarray(corr.g2_radial_err[sel], dtype=float))
        shown.append((y[np.isfinite(y) & (y > 0)], top[np.isfinite(top)]))
    low = [y.min() for y, _ in shown if y.size]
    high = [t.max() for _, t in shown if t.size]
    for k, ax in enumerate(out):
        if low and high:
            ax.set_yscale("log")
            ax.set_ylim(0.8 * min(low), 1.25 * max(high))
        legend = ax.get_legend()
        if k and legend is not None:
            legend.remove()
        elif legend is not None:
            for text in legend.get_texts():  # the fit's parameters differ panel to panel
                if text.get_text().startswith("fit:"):
                    text.set_text("SI fit form")
                elif text.get_text().startswith(r"$\xi$"):
                    text.set_text(r"$\xi$ (HWHM)")
    return out


def plot_lobe_profile(corr: Any, ax: Axes | None = None) -> Axes:
    """Angular profile of g2 on the lobe annulus, its smoothing and the lobe angles."""
    ax = _axes(ax)
    lob = corr.lobes
    edges = np.rad2deg(lob.theta_edges)
    centres = 0.5 * (edges[1:] + edges[:-1])
    ax.errorbar(
        centres, lob.profile, yerr=lob.profile_err, fmt=".", ms=3, lw=0.6, label="data (±1 s.e.)"
    )
    grid = np.linspace(0.0, np.pi, 721)
    ax.plot(np.rad2deg(grid), lob.smooth_profile(grid), "-", lw=1.2, label="smoothed")
    for k, (theta, ls) in enumerate(((lob.theta_1, ":"), (lob.theta_2, "--"))):
        if np.isfinite(theta):  # a line style each, so the legend tells them apart
            ax.axvline(
                theta, ls=ls, color="k", lw=0.8, label=rf"$\theta_{k + 1}$ = {theta:.0f}$^\circ$"
            )
    ax.set_xlabel(r"$\theta$ [deg]")
    ax.set_ylabel(rf"$g_2$ on ${lob.r_in:g} \leq |\vec h| < {lob.r_out:g}$ $F_s$")
    ax.set_xlim(0, 180)
    ax.legend(fontsize="small")
    return ax


def plot_measure(
    results: Sequence[Any],
    phi: Sequence[float],
    sigma: Sequence[float],
    measure: str = "peak_height",
    ax: Axes | None = None,
    *,
    against: str = "phi",
) -> Axes:
    """One of H, xi, I, theta_1, theta_2 (``MEASURES``) against phi (a line per sigma)
    or against sigma (a line per phi), with error bars (SI figures)."""
    if measure not in MEASURES:
        from forcespace.errors import ParameterError

        raise ParameterError(f"measure={measure!r} must be one of {', '.join(MEASURES)}")
    ax = _axes(ax)
    label, value, error = MEASURES[measure]
    x_all, group_all = (phi, sigma) if against == "phi" else (sigma, phi)
    for group in sorted(set(group_all)):
        idx = [k for k, g in enumerate(group_all) if g == group]
        idx.sort(key=lambda k: x_all[k])
        xs = [x_all[k] for k in idx]
        ys = [value(results[k]) for k in idx]
        es = [error(results[k]) for k in idx]
        name = r"\sigma" if against == "phi" else r"\phi"
        ax.errorbar(xs, ys, yerr=es, marker="o", ms=4, capsize=2, label=f"${name} = {group:g}$")
    ax.set_xlabel(r"$\phi$" if against == "phi" else r"$\sigma_{xy}/\sigma_0$")
    if against != "phi":
        ax.set_xscale("log")
    ax.set_ylabel(label)
    ax.legend(fontsize="small")
    return ax
