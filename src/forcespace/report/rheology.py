"""The stage-7 figures' tables and captions: the viscosity grid, the DST roots, the
simulated slopes, and the Wyart-Cates fit with the parameters the data do not determine
flagged (:func:`wyart_cates_flags`)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from forcespace.io.hdf5 import is_complete
from forcespace.plots.rheology import WYART_CATES_LABELS
from forcespace.report.elements import ReportFigure, Table
from forcespace.report.load import StudyResults
from forcespace.report.numbers import phi_dst_text, plus_minus
from forcespace.report.summary import StudySummary

__all__ = [
    "WC_AT_BOUND",
    "WC_UNDETERMINED",
    "rheology_captions",
    "rheology_tables",
    "with_rheology_tables",
    "wyart_cates_at_bound",
    "wyart_cates_flags",
    "wyart_cates_rows",
    "wyart_cates_text",
]


def with_rheology_tables(
    figures: list[ReportFigure], results: StudyResults, summary: StudySummary
) -> list[ReportFigure]:
    """``figures`` with each stage-7 figure's table and caption those of
    :func:`rheology_tables` and :func:`rheology_captions` (none changed without a
    complete rheology result)."""
    tables = rheology_tables(results, summary)
    captions = (
        rheology_captions(results.load("rheology"), summary)
        if tables  # the rheology result is there
        else {}
    )
    return [
        dataclasses.replace(
            f,
            table=tables.get(f.id.removeprefix("rheology_"), f.table),
            caption=captions.get(f.id.removeprefix("rheology_"), f.caption),
        )
        if f.stage == "rheology"
        else f
        for f in figures
    ]


def rheology_tables(results: StudyResults, summary: StudySummary) -> dict[str, Table]:
    """Tables behind the stage-7 figures of :mod:`forcespace.plots.rheology`, by plot name."""
    if not results.has("rheology") or not is_complete(results.task("rheology").path):
        return {}
    flow = results.load("rheology")
    grid_table = _grid_table(flow)
    dst_table = _dst_table(flow)
    slope_table = _simulated_slope_table(flow)
    scalars = _scalars_table(flow, summary)
    return {
        "viscosity": grid_table,
        "eta_vs_mu": grid_table,
        "mu_star": grid_table,
        "flow_curves": slope_table or grid_table,
        "mu_comparison": scalars,
        "flow_diagram": dst_table,
        "dst_condition": dst_table,
    }


def _grid_table(flow: Any) -> Table:
    """mu*, the theory's and the simulated eta and mu, and jamming at every grid point."""
    grid_rows = []
    for a, phi in enumerate(flow.phi):
        for b, sigma in enumerate(flow.sigma):
            grid_rows.append(
                (
                    phi,
                    sigma,
                    flow.mu_star[a, b],
                    flow.eta[a, b],
                    None if flow.eta_sim is None else flow.eta_sim[a, b],
                    None if flow.mu_sim is None else flow.mu_sim[a, b],
                    bool(flow.jammed[a, b]),
                )
            )
    return Table(
        ("phi", "sigma", "mu*", "eta theory", "eta_r sim", "mu sim", "jammed"), tuple(grid_rows)
    )


def _dst_table(flow: Any) -> Table:
    """Per phi, the theory's largest slope and its two DST roots beside the simulation's."""
    sim_roots = flow.dst_roots_sim
    dst_rows = tuple(
        (
            phi,
            flow.max_slope[a],
            *(flow.dst_roots[a][:2]),
            *(sim_roots[a][:2] if sim_roots is not None else (None, None)),
        )
        for a, phi in enumerate(flow.phi)
    )
    return Table(
        ("phi", "max S", "theory root 1", "theory root 2", "sim root 1", "sim root 2"), dst_rows
    )


def _scalars_table(flow: Any, summary: StudySummary) -> Table:
    """mu_c, phi_DST, f_p*, K and the Wyart-Cates parameters, the flagged ones in red."""
    wc_rows, wc_flagged = wyart_cates_rows(flow)
    head = (
        ("mu_c", flow.mu_c, "mu*(0.80, 100); 0.285 = lowest simulated mu"),
        ("phi_DST (theory)", phi_dst_text(flow.phi_dst, flow.phi, flow.phi_dst_err), "0.785"),
        (
            "phi_DST (simulation)",
            "n/a" if flow.phi_dst_sim is None else phi_dst_text(flow.phi_dst_sim, flow.phi),
            "",
        ),
        ("f_p*", summary.scalars.get("f_p_star", float("nan")), "6.5e-4"),
        ("K (eta prefactor)", flow.eta_prefactor, ""),
    )
    return Table(
        ("quantity", "value", "paper"),
        head + wc_rows,
        frozenset((len(head) + k, 1) for k in wc_flagged),  # red: see wyart_cates_flags
    )


def _simulated_slope_table(flow: Any) -> Table | None:
    """S = d ln eta_r/d ln sigma of the simulations between adjacent stresses, with errors.

    A row per phi and pair of adjacent simulated stresses (a dropped point, e.g. one
    that shear-jams, is skipped, so its neighbours pair up); "DST" where S - err >= 1
    (one standard error above the DST line), "S >= 1" where the slope reaches the
    line but its error reaches below.
    """
    from forcespace.rheology.dst import adjacent_slopes

    if flow.eta_sim is None or flow.eta_sim_err is None:
        return None
    rows = []
    for a, phi in enumerate(flow.phi):
        eta, err = flow.eta_sim[a], flow.eta_sim_err[a]
        ok = np.isfinite(eta) & (eta > 0)
        if ok.sum() < 2:
            continue
        sig = flow.sigma[ok]
        slope, slope_err = adjacent_slopes(sig, eta[ok], err[ok])
        for b, (s, e) in enumerate(zip(slope[0], slope_err[0])):
            verdict = "DST" if s - e >= 1.0 else ("S >= 1" if s >= 1.0 else "")
            rows.append((phi, sig[b], sig[b + 1], eta[ok][b], eta[ok][b + 1], s, e, verdict))
    if not rows:
        return None
    return Table(
        ("phi", "sigma 1", "sigma 2", "eta_r 1", "eta_r 2", "S sim", "S err", "DST"),
        tuple(rows),
    )


_WC_NAMES: tuple[tuple[str, str], ...] = tuple(WYART_CATES_LABELS.items())


def wyart_cates_at_bound(flow: Any) -> tuple[str, ...]:
    """Names of the Wyart-Cates parameters that sit at a bound of their fit range.

    Read from the flow diagram's ``wyart_cates_at_bound`` (parameter names); the stage-7
    result does not record it yet (:func:`forcespace.rheology.wyart_cates.fit_wyart_cates`
    keeps its bounds to itself), so today this is empty and nothing is flagged.

    >>> from types import SimpleNamespace
    >>> wyart_cates_at_bound(SimpleNamespace(wyart_cates_at_bound=["beta"]))
    ('beta',)
    >>> wyart_cates_at_bound(SimpleNamespace())
    ()
    """
    return tuple(getattr(flow, "wyart_cates_at_bound", None) or ())


WC_AT_BOUND = "at a bound of its fit range"


WC_UNDETERMINED = "error larger than the value: not determined by the data"


def wyart_cates_flags(flow: Any) -> dict[str, str]:
    """Why each Wyart-Cates parameter is not to be trusted, by name (absent: fine).

    :data:`WC_AT_BOUND` where the fit says so (:func:`wyart_cates_at_bound`), else
    :data:`WC_UNDETERMINED` where its standard error is at least its magnitude (a
    parameter pinned at a bound usually shows this too: beta = 5.8 +- 449 on the demo).

    >>> from forcespace.rheology.wyart_cates import WyartCates
    >>> from types import SimpleNamespace
    >>> flow = SimpleNamespace(wyart_cates=WyartCates(0.99, 0.78, 0.8, 5.8, 0.44),
    ...     wyart_cates_errors={"phi_j0": 0.07, "beta": 449.0, "alpha_s": 0.17},
    ...     wyart_cates_at_bound=("phi_j0",))
    >>> wyart_cates_flags(flow) == {"phi_j0": WC_AT_BOUND, "beta": WC_UNDETERMINED}
    True
    """
    wc = getattr(flow, "wyart_cates", None)
    if wc is None:
        return {}
    errors = getattr(flow, "wyart_cates_errors", None) or {}
    at_bound = wyart_cates_at_bound(flow)
    out: dict[str, str] = {}
    for name, _ in _WC_NAMES:
        value, error = float(getattr(wc, name)), float(errors.get(name, math.nan))
        if name in at_bound:
            out[name] = WC_AT_BOUND
        elif np.isfinite(error) and error >= abs(value):
            out[name] = WC_UNDETERMINED
    return out


def wyart_cates_rows(flow: Any) -> tuple[tuple[tuple[str, str, str], ...], tuple[int, ...]]:
    """The table rows ``(quantity, value +- error, paper)`` of the Wyart-Cates parameters
    (none without a fit), and the indices of those :func:`wyart_cates_flags` flags (the
    report shows their values in red, the reason beside the value).

    >>> from forcespace.rheology.wyart_cates import WyartCates
    >>> from types import SimpleNamespace
    >>> flow = SimpleNamespace(wyart_cates=WyartCates(0.99, 0.78, 0.8, 5.8, 0.44),
    ...     wyart_cates_errors={"phi_j0": 0.07, "beta": 449.0})
    >>> rows, flagged = wyart_cates_rows(flow)
    >>> flagged, rows[3][1]
    ((3,), '5.8 +- 4.5e+02 (error larger than the value: not determined by the data)')
    """
    if getattr(flow, "wyart_cates", None) is None:
        return (), ()
    flags = wyart_cates_flags(flow)
    errors = getattr(flow, "wyart_cates_errors", None) or {}
    rows = tuple(
        (
            f"Wyart-Cates {label}",
            plus_minus(getattr(flow.wyart_cates, name), errors.get(name, math.nan))
            + (f" ({flags[name]})" if name in flags else ""),
            "",
        )
        for name, label in _WC_NAMES
    )
    return rows, tuple(k for k, (name, _) in enumerate(_WC_NAMES) if name in flags)


def wyart_cates_text(flow: Any) -> str:
    r"""The Wyart-Cates fit's parameters with their standard errors, or why there is none;
    a parameter at a bound of its fit range or not determined by the data says so
    (:func:`wyart_cates_flags`).

    >>> from forcespace.rheology.wyart_cates import WyartCates
    >>> from types import SimpleNamespace
    >>> flow = SimpleNamespace(wyart_cates=WyartCates(0.84, 0.79, 2.0, 1.0, 1.5),
    ...     wyart_cates_errors={"phi_j0": 0.004, "phi_jmu": 0.003, "sigma_star": 0.5,
    ...                         "beta": 0.1, "alpha_s": 0.2}, wyart_cates_chi2=1.3)
    >>> print(wyart_cates_text(flow)[:69])
    Wyart-Cates fit to the simulated $\eta_r$: $\phi_J^0$ = 0.84 +- 0.004
    """
    wc = getattr(flow, "wyart_cates", None)
    if wc is None:
        return (
            "No Wyart-Cates fit ([rheology] fit_wyart_cates = false, or too few simulated "
            "viscosities)."
        )
    errors = getattr(flow, "wyart_cates_errors", None) or {}
    flags = wyart_cates_flags(flow)
    parts = [f"{label} = {plus_minus(getattr(wc, name), errors.get(name, math.nan))}"
             + (f" ({flags[name]})" if name in flags else "")
             for name, label in _WC_NAMES]  # fmt: skip
    chi2 = getattr(flow, "wyart_cates_chi2", None)
    tail = "" if chi2 is None or not np.isfinite(chi2) else f"; $\\chi^2$/dof = {chi2:.3g}"
    return (
        "Wyart-Cates fit to the simulated $\\eta_r$: " + ", ".join(parts) + tail + " "
        "(standard errors from the fit's covariance)."
    )


def rheology_captions(flow: Any, summary: StudySummary) -> dict[str, str]:
    """What the marks of each stage-7 figure are, with the numbers they depend on."""
    wc = wyart_cates_text(flow)
    mu_c = f"$\\mu_c$ = {flow.mu_c:.4g}" + (
        f" ({flow.mu_c_source})" if getattr(flow, "mu_c_source", "") else ""
    )
    law = (
        f"Lines: the theory $\\eta_r = K\\mu^*(\\mu^*-\\mu_c)^{{-2}}$ with "
        f"$K$ = {flow.eta_prefactor:.3g}, {mu_c}, from the interpolated $\\mu^*(\\sigma)$."
    )
    return {
        "viscosity": law + " Points: the simulated $\\eta_r$ with 1 standard error, dotted to "
        "join a $\\phi$ row. Dash-dotted: $\\eta \\sim \\sigma$ (a constant shear rate, "
        "the DST slope) through the median simulated point. Dashed: the Wyart-Cates fit. " + wc,
        "flow_curves": law.replace("Lines: the theory", "Lines: the theory's rate, from")
        + " Points: the simulated rate $\\dot\\gamma = \\sigma/\\eta_r$ with 1 standard "
        "error. DST is where a curve bends back ($d\\dot\\gamma/d\\sigma \\leq 0$).",
        "flow_diagram": "Shaded: where the theory's slope $d\\ln\\eta/d\\ln\\sigma$ exceeds 1; "
        "circles: the theory's DST roots with bootstrap errors; open squares: the simulation's "
        "(adjacent stresses); crosses: grid points with $\\mu^* \\leq \\mu_c$. " + wc,
        "mu_star": "Points: $\\mu^*$ from the calibrated free energy with 1 standard error; "
        f"lines: the interpolant the flow curves use; dotted: {mu_c}.",
        "mu_comparison": "Each point a grid point, with 1 standard error on both axes; on the "
        "dotted diagonal the theory reproduces the simulation.",
        "eta_vs_mu": "Points: simulated $\\eta_r$ against simulated $\\mu$ with 1 standard "
        "error on both; line: the law fitted to them, its $K$ and $\\mu_c$ in the legend.",
        "dst_condition": f"Seed Eq. 8 at the grid's largest $\\phi$ with {mu_c}: DST where the "
        "two sides cross (dashed verticals).",
    }
