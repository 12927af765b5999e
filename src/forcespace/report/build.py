"""``build_report(root)``: one self-contained HTML report of a finished study.

Reads the results that :func:`forcespace.study.runner.plan_study` lists for the
study of ``root`` (nothing else), summarizes them per state point
(:mod:`forcespace.report.summary`), draws each stage's figures (the table
:data:`forcespace.report.figures.FIGURES`) and the summary figures
(:mod:`forcespace.plots.report`), and writes

* ``<root>/report/index.html``: self-contained (PNGs as base64 data URIs), with the
  paper's value beside each figure, the numbers behind it, its provenance, the
  study file and the software versions;
* ``<root>/report/figures/<id>.png``: every figure, named in the page;
* ``<root>/report/summary.csv``: the per-point summary table.

Each stage's per-point figures are drawn at every grid point (``points="all"``, the
default) or only at the representative points (``points="representative"``: the
grid points nearest the paper's examples; a large study's report stays a few MB);
the page groups them by state point under each stage.

By default a study with a missing or incomplete result is refused
(:class:`~forcespace.errors.DataFormatError` naming the first one); with
``allow_missing=True`` the report is drawn from what exists and lists the rest.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib
import importlib.metadata
import io
import math
import os
import platform
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from forcespace.errors import DataFormatError
from forcespace.io.hdf5 import is_complete
from forcespace.plots.rheology import WYART_CATES_LABELS
from forcespace.progress import ProgressCallback, report
from forcespace.report.figures import (
    FORCE_UNIT_NOTE,
    POINT_CHOICES,
    ReportFigure,
    Table,
    figure_points,
    force_unit_note,
    render_png,
    stage_figures,
    state_table,
)
from forcespace.report.html import render_html
from forcespace.report.load import StudyResults, collect_summary, open_study
from forcespace.report.paper import PAPER_REFERENCE_LINES, PAPER_TEXT, paper_value
from forcespace.report.summary import COLUMNS, StudySummary

__all__ = [
    "SECTIONS",
    "THEORY_CHI2_LIMIT",
    "build_report",
    "phi_dst_text",
    "sigma_trend",
    "software_versions",
    "theory_table",
    "trend",
    "trend_table",
    "wyart_cates_at_bound",
    "wyart_cates_flags",
    "wyart_cates_rows",
]

SECTIONS: tuple[tuple[str, str, str], ...] = (
    (
        "simulate",
        "Stage 1: simulation",
        "Steady-state rheology of the sheared monolayer. With several replicas per state "
        "point ([grid] replicas), the trajectory figures show the first replica; the "
        "averages and tables pool all of them.",
    ),
    ("summarize", "Stage 1: simulated rheology across the grid", ""),
    (
        "tile",
        "Stage 2: force tilings",
        "Tiling box, tiling stresses and vertex density. " + FORCE_UNIT_NOTE,
    ),
    (
        "correlate",
        "Stage 3: pair correlation in force space",
        r"$g_2(\vec h)$, its clustering peak and lobes. " + FORCE_UNIT_NOTE,
    ),
    ("potential", "Stage 4: effective potential", ""),
    ("mc", "Stage 5: Monte Carlo of the vertex gas", ""),
    ("freeenergy", "Stage 6: free energy and mu*", ""),
    (
        "paper_route",
        "Stage 6: the paper's literal route to mu*",
        "The bare potential with the paper's uniform-sampling estimator and its N_v^3 "
        "extrapolation to the physical N_v, beside the corrected route above.",
    ),
    ("calibrate", "Stage 6: calibrated mu* across the grid", ""),
    ("rheology", "Stage 7: viscosity and DST flow diagram", ""),
)
"""(section key, heading, intro) in page order."""

# (column, section, against) of the summary figures drawn with plot_state.
STATE_FIGURES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("eta_r", "summarize", ("sigma",)),
    ("mu_sim", "summarize", ("sigma", "phi")),
    ("pressure", "summarize", ("sigma",)),
    ("n1", "summarize", ("sigma",)),
    ("frictional_fraction", "summarize", ("sigma",)),
    ("sigma_box", "tile", ("sigma",)),
    ("p_script", "tile", ("sigma", "phi")),
    ("n1_script", "tile", ("sigma", "phi")),
    ("rho_v", "tile", ("sigma", "phi")),
    ("n_v_per_particle", "tile", ("phi",)),
    ("mu_tiling", "tile", ("sigma",)),
    ("peak_height", "correlate", ("phi", "sigma")),
    ("xi_hwhm", "correlate", ("phi", "sigma")),
    ("intensity", "correlate", ("phi", "sigma")),
    ("theta_1", "correlate", ("phi", "sigma")),
    ("theta_2", "correlate", ("phi", "sigma")),
    ("mc_mu", "mc", ("sigma",)),
    ("mu_star_raw", "freeenergy", ("sigma",)),
    ("mu_star", "calibrate", ("sigma", "phi")),
)


def software_versions() -> dict[str, str]:
    """Versions of Python, forcespace and its numerical stack, and the sparse solver."""
    out = {"Python": platform.python_version(), "platform": platform.platform()}
    for name in (
        "forcespace",
        "numpy",
        "scipy",
        "numba",
        "h5py",
        "dask",
        "distributed",
        "matplotlib",
        "mkl",
        "qdldl",
        "scikit-sparse",
        "freud-analysis",
    ):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    from forcespace.suspension.resistance import resolve_solver

    names = {"pardiso": "oneMKL PARDISO", "cholmod": "CHOLMOD (scikit-sparse)", "qdldl": "qdldl"}
    small, large = resolve_solver("auto", 200), resolve_solver("auto", 2000)
    out["sparse solver"] = (
        names[large] if small == large else f"{names[small]} (N < 1000), {names[large]}"
    )
    return out


def _summary_figures(results: StudyResults, summary: StudySummary) -> list[ReportFigure]:
    from forcespace.plots import report as plots

    figures: list[ReportFigure] = []
    for column, section, againsts in STATE_FIGURES:
        if not results.has(section) or not summary.has(column):
            continue
        stage = next(c.stage for c in COLUMNS if c.name == column)
        tasks = [t for t in results.tasks if t.stage == stage]
        ref = PAPER_REFERENCE_LINES.get(column)
        for against in againsts:
            x_name = r"$\sigma_{xy}/\sigma_0$" if against == "sigma" else r"$\phi$"
            title = f"{summary.label(column)} against {x_name}"

            def draw(
                fig: Any, column: str = column, against: str = against, ref: Any = ref
            ) -> None:
                ax = fig.add_subplot()
                plots.plot_state(summary, column, ax, against=against, reference=ref)
                per = r"$\phi$" if against == "sigma" else r"$\sigma$"
                ax.set_title(f"all state points, one line per {per}", fontsize="medium")

            figures.append(
                ReportFigure(
                    id=f"summary_{column}_vs_{against}",
                    title=title,
                    caption=(
                        "Points with 1 standard error (over frames or blocks); a dashed "
                        "line is the paper's value where it states one for every point."
                        if ref is not None
                        else "Points with 1 standard error (over frames or blocks)."
                    )
                    + _no_value_note(summary, column),
                    section=section,
                    png=render_png(draw),
                    stage=stage,
                    keys=tuple(t.key for t in tasks),
                    params=tasks[0].params.canonical_json(),
                    paper=PAPER_TEXT.get(column, ""),
                    table=state_table(summary, column),
                )
            )
    figures.extend(_mc_traces(results))
    figures.extend(_theory_figure(results, summary))
    return figures


def _no_value_note(summary: StudySummary, column: str) -> str:
    """The caption's note on the state points a summary figure has no point for (a fit
    that did not converge, a quantity not defined there), so that a gap is not misread."""
    values = summary.column(column)[0]
    gaps = [
        f"({summary.phi[k]:g}, {summary.sigma[k]:g})"
        for k in range(summary.n_points)
        if not np.isfinite(values[k])
    ]
    if not gaps:
        return ""
    return (
        f" No value at $(\\phi, \\sigma/\\sigma_0)$ = {', '.join(gaps)} (NaN in the "
        "summary, e.g. a fit that did not converge)."
    )


def _theory_figure(results: StudyResults, summary: StudySummary) -> list[ReportFigure]:
    """mu* of both routes against the simulated mu; the f_p* each point's box implies."""
    from forcespace.plots import theory

    if not summary.has("mu_sim") or not (summary.has("mu_star") or summary.has("mu_star_paper")):
        return []
    tasks = [t for t in results.tasks if t.stage in ("summarize", "mc", "calibrate")]
    calibrate = [t for t in tasks if t.stage == "calibrate"]

    def draw(fig: Any) -> None:
        left, right = fig.subplots(1, 2)
        theory.plot_theory_vs_simulation(summary, ax=left)
        theory.plot_implied_f_p_star(summary, ax=right)
        left.set_title(r"$\mu^*$ of both routes against the simulated $\mu$", fontsize="medium")
        right.set_title(r"$f_p^*$ for which each point's box is the minimum", fontsize="medium")

    return [
        ReportFigure(
            id="summary_theory_vs_simulation",
            title=r"Theory against simulation: $\mu^*$ (both routes) against the simulated "
            r"$\mu$; the $f_p^*$ implied by each point's box",
            section="calibrate",
            png=render_png(draw, (10.4, 4.0)),
            stage="calibrate",
            keys=tuple(t.key for t in tasks),
            params=(calibrate or tasks)[0].params.canonical_json(),
            paper="The test the paper proposes: mu*(phi, sigma) from the vertex gas's free "
            "energy at one f_p* should match the simulated mu at every point (Fig. 3). A "
            "single f_p* can only do so if the f_p* implied by every point's own box is the "
            "same.",
            table=theory_table(summary, _theory_flags(results, summary)),
        )
    ]


def _mc_traces(results: StudyResults) -> list[ReportFigure]:
    from forcespace.plots import report as plots

    tasks = [t for t in results.tasks if t.stage == "mc" and is_complete(t.path)]
    if not tasks:
        return []
    runs = [results.load("mc", t.point) for t in tasks]
    labels = [t.point.label if t.point else t.stage for t in tasks]
    rows = tuple(
        (
            t.point.phi,
            t.point.sigma,
            len(r.sweep),
            float(r.vertex_acceptance),
            float(r.box_acceptance),
        )
        for t, r in zip(tasks, runs)
        if t.point is not None
    )
    return [
        ReportFigure(
            id="summary_mc_traces",
            title="Monte Carlo convergence: $U/N_v$ along each run",
            section="mc",
            png=render_png(_titled(lambda ax: plots.plot_mc_traces(runs, labels, ax), _TRACES)),
            stage="mc",
            keys=tuple(t.key for t in tasks),
            params=tasks[0].params.canonical_json(),
            paper=PAPER_TEXT["mc_traces"],
            table=Table(("phi", "sigma", "records", "vertex acceptance", "box acceptance"), rows),
        )
    ]


_TRACES = "every Monte Carlo run, one line per state point"


def _titled(plot: Any, title: str) -> Any:
    """A ``draw(fig)`` for :func:`render_png`: ``plot(ax)`` on one axes titled ``title``."""

    def draw(fig: Any) -> None:
        ax = fig.add_subplot()
        plot(ax)
        ax.set_title(title, fontsize="medium")

    return draw


def _rheology_tables(results: StudyResults, summary: StudySummary) -> dict[str, Table]:
    """Tables behind the stage-7 figures of :mod:`forcespace.plots.rheology`, by plot name."""
    if not results.has("rheology") or not is_complete(results.task("rheology").path):
        return {}
    flow = results.load("rheology")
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
    grid_table = Table(
        ("phi", "sigma", "mu*", "eta theory", "eta_r sim", "mu sim", "jammed"), tuple(grid_rows)
    )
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
    dst_table = Table(
        ("phi", "max S", "theory root 1", "theory root 2", "sim root 1", "sim root 2"), dst_rows
    )
    slope_table = _simulated_slope_table(flow)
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
    scalars = Table(
        ("quantity", "value", "paper"),
        head + wc_rows,
        frozenset((len(head) + k, 1) for k in wc_flagged),  # red: see wyart_cates_flags
    )
    return {
        "viscosity": grid_table,
        "eta_vs_mu": grid_table,
        "mu_star": grid_table,
        "flow_curves": slope_table or grid_table,
        "mu_comparison": scalars,
        "flow_diagram": dst_table,
        "dst_condition": dst_table,
    }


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
            _pm(getattr(flow.wyart_cates, name), errors.get(name, math.nan))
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
    parts = [f"{label} = {_pm(getattr(wc, name), errors.get(name, math.nan))}"
             + (f" ({flags[name]})" if name in flags else "")
             for name, label in _WC_NAMES]  # fmt: skip
    chi2 = getattr(flow, "wyart_cates_chi2", None)
    tail = "" if chi2 is None or not np.isfinite(chi2) else f"; $\\chi^2$/dof = {chi2:.3g}"
    return (
        "Wyart-Cates fit to the simulated $\\eta_r$: " + ", ".join(parts) + tail + " "
        "(standard errors from the fit's covariance)."
    )


def _rheology_captions(flow: Any, summary: StudySummary) -> dict[str, str]:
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


def _nanmean(x: Any) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.mean(x[np.isfinite(x)])) if np.any(np.isfinite(x)) else float("nan")


def sigma_trend(summary: StudySummary, column: str) -> str:
    """How ``column`` runs along sigma, row by phi row, step by step (not end to end).

    Counts the rows that fall at every step between adjacent stresses with a value, and
    names every run of steps that does not fall: where it rises (or is flat), between
    which stresses, at which phi, and whether the rise is within one combined standard
    error. A row with fewer values than stresses says how many it has.

    >>> s = StudySummary.from_rows(
    ...     np.array([0.76] * 3 + [0.78] * 3), np.array([1.0, 10, 100] * 2),
    ...     [{"mu_sim": (v, 0.001)} for v in (0.5, 0.4, 0.3, 0.5, 0.3, 0.4)])
    >>> sigma_trend(s, "mu_sim")
    'falls monotonically in 1 of 2 phi rows; rises between sigma = 10 and 100 at phi = 0.78'
    """
    values, errors = summary.column(column)
    monotone = total = 0
    notes: list[str] = []
    skipped: list[str] = []
    for phi in np.unique(summary.phi):
        idx = np.flatnonzero(summary.phi == phi)
        idx = idx[np.argsort(summary.sigma[idx])]
        ok = idx[np.isfinite(values[idx])]
        if ok.size < 2:
            if idx.size >= 2:
                skipped.append(f"phi = {phi:g} not counted ({ok.size} of {idx.size} values)")
            continue
        total += 1
        v, e, s = values[ok], errors[ok], summary.sigma[ok]
        steps = np.diff(v)
        if np.all(steps < 0):
            monotone += 1
        k = 0
        while k < steps.size:  # each run of steps that do not fall
            if steps[k] < 0:
                k += 1
                continue
            end = k
            while end + 1 < steps.size and steps[end + 1] >= 0:
                end += 1
            rise = v[end + 1] - v[k]
            err = math.hypot(*(x if np.isfinite(x) else 0.0 for x in (e[k], e[end + 1])))
            word = "rises" if rise > 0 else "is flat"
            within = " (within 1 s.e.)" if err > 0 and rise <= err else ""
            notes.append(
                f"{word} between sigma = {s[k]:g} and {s[end + 1]:g} at phi = {phi:g}{within}"
            )
            k = end + 1
        if ok.size < idx.size:
            notes.append(f"phi = {phi:g} has values at {ok.size} of {idx.size} stresses")
    if total == 0:
        return "n/a (no phi row with two values)"
    head = f"falls monotonically in {monotone} of {total} phi rows"
    return "; ".join([head, *notes, *skipped])


def phi_dst_text(phi_dst: float, grid_phi: Any, error: float = math.nan) -> str:
    """phi_DST as what the grid can say: a value between grid phis, or a bound.

    The threshold is the smallest phi where the largest slope d ln eta/d ln sigma reaches
    1, interpolated between the grid's phi rows; when the lowest row it can use already
    has DST, it is that row's phi, only a bound (<= that phi), and when no row has it, a
    bound the other way.

    >>> phi_dst_text(0.72, [0.72, 0.74, 0.76])
    "<= 0.72 (DST already at the grid's lowest phi)"
    >>> phi_dst_text(0.74, [0.72, 0.74, 0.76], 1e-16)
    '<= 0.74 (DST already at the lowest phi with enough values to tell)'
    >>> phi_dst_text(float("nan"), [0.72, 0.76])
    'none on the grid (no DST up to phi = 0.76)'
    >>> phi_dst_text(0.7512, [0.74, 0.76], 0.002)
    '0.7512 +- 0.002'
    """
    phis = np.asarray(grid_phi, dtype=float)
    phis = phis[np.isfinite(phis)]
    if not np.isfinite(phi_dst):
        return f"none on the grid (no DST up to phi = {phis.max():g})" if phis.size else "n/a"
    if phis.size and phi_dst <= phis.min() + 1e-9:
        return f"<= {phis.min():g} (DST already at the grid's lowest phi)"
    if np.any(np.isclose(phis, phi_dst, rtol=0.0, atol=1e-9)):  # a row, not a crossing
        return f"<= {phi_dst:g} (DST already at the lowest phi with enough values to tell)"
    return _pm(phi_dst, error)


THEORY_CHI2_LIMIT = 2.0
"""chi2 per bin of the Monte Carlo g2 against the data above which g2 is not reproduced."""

_SIGNS = {1: "rises", -1: "falls", 0: "flat"}


def trend(x: np.ndarray, y: np.ndarray) -> str:
    """Sign of dy/dx from the lowest to the highest x, and whether every step agrees.

    ``"falls (every step)"``, ``"rises (2 of 3 steps)"``, ...; ``"n/a"`` with fewer than
    two points or a NaN at either end; a NaN in between leaves the steps ``"n/a"``.

    >>> trend(np.array([1.0, 10.0, 100.0]), np.array([0.5, 0.4, 0.3]))
    'falls (every step)'
    >>> trend(np.array([1.0, 10.0, 100.0]), np.array([0.5, 0.6, 0.3]))
    'falls (1 of 2 steps)'
    >>> trend(np.array([1.0, 10.0]), np.array([np.nan, 0.3]))
    'n/a'
    """
    order = np.argsort(np.asarray(x, dtype=float))
    y = np.asarray(y, dtype=float)[order]
    if y.size < 2 or not np.all(np.isfinite(y[[0, -1]])):
        return "n/a"
    sign = int(np.sign(y[-1] - y[0]))
    if not np.all(np.isfinite(y)):
        return f"{_SIGNS[sign]} (steps n/a)"
    steps = np.sign(np.diff(y)).astype(int)
    agree = int(np.sum(steps == sign))
    if agree == steps.size:
        return f"{_SIGNS[sign]} (every step)"
    return f"{_SIGNS[sign]} ({agree} of {steps.size} steps)"


_TREND_ROUTES: tuple[tuple[str, str], ...] = (
    ("mu_sim", "simulation"),
    ("mu_star", "theory, corrected route"),
    ("mu_star_paper", "theory, paper's route"),
)


def trend_table(summary: StudySummary) -> Table:
    """d mu/d sigma at each phi and d mu/d phi at each sigma: simulation and both routes.

    A theory cell whose direction differs from the simulation's is flagged (red).
    """
    rows: list[tuple[Any, ...]] = []
    flagged: set[tuple[int, int]] = set()
    for along, fixed_name, fixed, moving in (
        ("sigma", "phi", summary.phi, summary.sigma),
        ("phi", "sigma", summary.sigma, summary.phi),
    ):
        for value in np.unique(fixed):
            idx = np.flatnonzero(fixed == value)
            cells = [trend(moving[idx], summary.column(c)[0][idx]) for c, _ in _TREND_ROUTES]
            sim = cells[0].split(" ")[0]
            for j, cell in enumerate(cells[1:], start=3):
                if sim != "n/a" and cell != "n/a" and cell.split(" ")[0] != sim:
                    flagged.add((len(rows), j))
            rows.append((f"d mu / d {along}", f"{fixed_name} = {value:g}", *cells))
    return Table(
        ("derivative", "at", *(label for _, label in _TREND_ROUTES)),
        tuple(rows),
        frozenset(flagged),
    )


def _pm(value: float, error: float) -> str:
    """``"0.312 +- 0.004"``; ``"n/a"`` for NaN (the error left off when NaN)."""
    if not np.isfinite(value):
        return "n/a"
    return f"{value:.4g}" if not np.isfinite(error) else f"{value:.4g} +- {error:.2g}"


def _theory_flags(results: StudyResults, summary: StudySummary) -> list[tuple[str, str]] | None:
    """Per point, the calibrate stage's (corrected route, paper route) flags; None if absent."""
    if not results.has("calibrate") or not is_complete(results.task("calibrate").path):
        return None
    cal = results.load("calibrate")
    own = tuple(getattr(cal, "mu_star_flag", ()))
    paper = tuple(getattr(cal, "paper_mu_star_flag", ()))
    out = []
    for phi, sigma in zip(summary.phi, summary.sigma):
        hit = np.flatnonzero(np.isclose(cal.phi, phi) & np.isclose(cal.sigma, sigma))
        k = int(hit[0]) if hit.size else -1
        out.append(
            (
                own[k] if 0 <= k < len(own) else "",
                paper[k] if 0 <= k < len(paper) else "",
            )
        )
    return out


def theory_table(summary: StudySummary, flags: list[tuple[str, str]] | None = None) -> Table:
    """Theory against simulation, point by point, with untrustworthy cells flagged.

    ``flags`` are the calibrate stage's per-point ``(mu_star_flag, paper_mu_star_flag)``
    ("" = fine). Flagged (red): a mu* with a flag, a Monte Carlo g2 chi2/bin above
    :data:`THEORY_CHI2_LIMIT`, a Monte Carlo run that did not converge.
    """
    columns = (
        "phi",
        "sigma",
        "mu sim",
        "mu* corrected",
        "flag (corrected)",
        "mu* paper route",
        "flag (paper)",
        "MC g2 chi2/bin",
        "MC converged",
        "f_p* implied",
    )
    mu, mu_err = summary.column("mu_sim")
    own, own_err = summary.column("mu_star")
    paper, paper_err = summary.column("mu_star_paper")
    chi2 = summary.column("mc_g2_chi2")[0]
    converged = summary.column("mc_converged")[0]
    fp, fp_err = summary.column("f_p_star_implied")
    rows: list[tuple[Any, ...]] = []
    flagged: set[tuple[int, int]] = set()
    for k in range(summary.n_points):
        own_flag, paper_flag = flags[k] if flags is not None else ("", "")
        conv = "n/a" if not np.isfinite(converged[k]) else ("yes" if converged[k] else "no")
        rows.append(
            (
                summary.phi[k],
                summary.sigma[k],
                _pm(mu[k], mu_err[k]),
                _pm(own[k], own_err[k]),
                own_flag,
                _pm(paper[k], paper_err[k]),
                paper_flag,
                chi2[k] if np.isfinite(chi2[k]) else "n/a",
                conv,
                _pm(fp[k], fp_err[k]),
            )
        )
        if own_flag:
            flagged.update({(k, 3), (k, 4)})
        if paper_flag:
            flagged.update({(k, 5), (k, 6)})
        if np.isfinite(chi2[k]) and chi2[k] > THEORY_CHI2_LIMIT:
            flagged.add((k, 7))
        if conv == "no":
            flagged.add((k, 8))
    return Table(columns, tuple(rows), frozenset(flagged))


def _g2_reproduced(summary: StudySummary) -> str:
    chi2 = summary.column("mc_g2_chi2")[0]
    finite_chi2 = chi2[np.isfinite(chi2)]
    if finite_chi2.size == 0:
        return "n/a (no chi2 recorded)"
    return f"{int(np.sum(finite_chi2 <= THEORY_CHI2_LIMIT))} of {finite_chi2.size} points"


def comparison_table(summary: StudySummary) -> Table:
    """The study's headline numbers beside the paper's."""
    p_script = summary.column("p_script")[0]
    n1_script = summary.column("n1_script")[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        n1_ratio = _nanmean(np.abs(n1_script) / p_script)
    sc = summary.scalars
    rows: list[tuple[Any, ...]] = [
        (
            "sigma_box = mean Gamma_yy",
            _nanmean(summary.column("sigma_box")[0]),
            15.0,
            "set by the force scale F_s (TilingParams.scale = 'sigma_box')",
        ),
        ("|N1-script| / P-script", n1_ratio, "~0", "mean over state points"),
        (
            "N_v / N",
            _nanmean(summary.column("n_v_per_particle")[0]),
            "~1.5",
            "N_v ~ 3000 at N = 2000; LF_DEM frames 1.33-1.48",
        ),
        (
            "f_p*",
            sc.get("f_p_star", float("nan")),
            6.5e-4,
            "calibrated at one grid point or fixed ([calibrate] mode of the study file)",
        ),
        ("mu_c (theory)", sc.get("mu_c", float("nan")), "mu*(0.80, 100)", ""),
        (
            "lowest simulated mu",
            float(np.nanmin(summary.column("mu_sim")[0]))
            if summary.has("mu_sim")
            else float("nan"),
            0.285,
            "the paper's mu_c for eta(mu)",
        ),
        (
            "phi_DST (theory)",
            phi_dst_text(sc.get("phi_dst", math.nan), summary.phi, sc.get("phi_dst_err", math.nan))
            if "phi_dst" in sc
            else "n/a",
            0.785,
            "two DST roots for 0.785 <= phi <= 0.8",
        ),
        (
            "phi_DST (simulation)",
            phi_dst_text(sc.get("phi_dst_sim", math.nan), summary.phi)
            if "phi_dst_sim" in sc
            else "n/a",
            "",
            "smallest phi with d ln eta_r / d ln sigma >= 1 between adjacent stresses",
        ),
        ("simulated mu against sigma", sigma_trend(summary, "mu_sim"), "falls", "Fig. 3"),
        ("theory mu* against sigma", sigma_trend(summary, "mu_star"), "falls", "Fig. 3"),
        (
            "paper-route mu* against sigma",
            sigma_trend(summary, "mu_star_paper"),
            "falls",
            "Fig. 3; bare V2, uniform sampling, N_v^3",
        ),
        (
            f"g2 reproduced (chi2/bin <= {THEORY_CHI2_LIMIT:g})",
            _g2_reproduced(summary),
            "all",
            "Monte Carlo g2 against the data's, at the data's box",
        ),
    ]
    hit = np.flatnonzero(np.isclose(summary.phi, 0.76) & np.isclose(summary.sigma, 10.0))
    if hit.size:
        k = int(hit[0])
        for name, label in (
            ("fit_c", "C"),
            ("fit_a", "a"),
            ("fit_b", "b"),
            ("peak_height", "H"),
            ("xi_hwhm", "xi (HWHM)"),
            ("intensity", "I"),
        ):
            ref = paper_value(name, 0.76, 10.0)
            rows.append(
                (
                    f"radial fit at (0.76, 10): {label}",
                    summary.column(name)[0][k],
                    ref,
                    "SI; H, xi, I derived from its C, a, b",
                )
            )
    return Table(("quantity", "this study", "paper", "note"), tuple(rows))


def _summary_csv(summary: StudySummary) -> str:
    out = io.StringIO()
    writer = csv.writer(out)
    names = [c.name for c in COLUMNS]
    writer.writerow(["phi", "sigma", *[x for n in names for x in (n, f"{n}_err")]])
    for k in range(summary.n_points):
        row: list[Any] = [summary.phi[k], summary.sigma[k]]
        for n in names:
            v, e = summary.column(n)
            row.extend([repr(float(v[k])), repr(float(e[k]))])
        writer.writerow(row)
    return out.getvalue()


def _write_text(path: Path, text: str | bytes) -> None:
    """Write atomically (temporary name, then rename)."""
    data = text.encode("utf-8") if isinstance(text, str) else text
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def build_report(
    root: str | Path,
    study_path: str | Path | None = None,
    *,
    allow_missing: bool = False,
    progress: ProgressCallback | None = None,
    points: str = "all",
) -> Path:
    """Build ``<root>/report/index.html`` from the study's results; return its path.

    ``points`` (:data:`~forcespace.report.figures.POINT_CHOICES`): where the per-point
    figures are drawn, ``"all"`` grid points or the ``"representative"`` ones.
    """
    if points not in POINT_CHOICES:
        raise ValueError(f"points = {points!r}: expected one of {', '.join(POINT_CHOICES)}")
    import matplotlib

    matplotlib.use("Agg")
    results = open_study(root, study_path)
    missing = results.missing()
    if missing and not allow_missing:
        first = missing[0]
        raise DataFormatError(
            f"{first.path}: no complete result for {first.label} ({len(missing)} of "
            f"{len(results.tasks)} results missing); run the study first, or allow a "
            "partial report (--partial)"
        )
    report(progress, 0, 3, "summary")
    summary = collect_summary(results)
    report(progress, 1, 3, "stage figures")
    figures, skipped = stage_figures(results, summary, points=points)
    tables = _rheology_tables(results, summary)
    captions = (
        _rheology_captions(results.load("rheology"), summary)
        if tables  # the rheology result is there
        else {}
    )
    figures = [
        dataclasses.replace(
            f,
            table=tables.get(f.id.removeprefix("rheology_"), f.table),
            caption=captions.get(f.id.removeprefix("rheology_"), f.caption),
        )
        if f.stage == "rheology"
        else f
        for f in figures
    ]
    report(progress, 2, 3, "summary figures")
    figures.extend(_summary_figures(results, summary))
    out = results.root / "report"
    (out / "figures").mkdir(parents=True, exist_ok=True)
    seen: set[str] = set()
    unique = []
    for fig in figures:
        if fig.id in seen:
            continue
        seen.add(fig.id)
        unique.append(fig)
        _write_text(out / "figures" / f"{fig.id}.png", fig.png)
    for stale in (out / "figures").glob("*.png"):  # an earlier report's (other --points)
        if stale.stem not in seen:
            stale.unlink()
    _write_text(out / "summary.csv", _summary_csv(summary))
    note = FORCE_UNIT_NOTE
    if results.has("tile") and results.grid:
        note = force_unit_note(results.task("tile", results.grid[0]).params)
    unique = [
        dataclasses.replace(f, caption=f.caption.replace(FORCE_UNIT_NOTE, note)) for f in unique
    ]
    sections = [
        (heading, intro.replace(FORCE_UNIT_NOTE, note), [f for f in unique if f.section == key])
        for key, heading, intro in SECTIONS
    ]
    study = results.study
    overview = Table(
        ("item", "value"),
        (
            ("study", study.name),
            ("study file", str(results.study_file)),
            (
                "state points",
                f"{len(study.grid)}: phi in {sorted({p.phi for p in study.grid})}, "
                f"sigma in {sorted({p.sigma for p in study.grid})}",
            ),
            ("results", f"{len(results.tasks) - len(missing)} of {len(results.tasks)} complete"),
            ("per-point figures", _points_text(results, points)),
            *_overview_scalars(summary),
        ),
    )
    results_table = Table(
        ("stage", "point", "key", "file", "complete"),
        tuple(
            (
                t.stage,
                t.point.label if t.point else "(study)",
                t.key,
                str(t.path.relative_to(results.root)),
                t not in missing,
            )
            for t in results.tasks
        ),
    )
    page = render_html(
        title=f"forcespace report: {study.name}",
        overview=overview,
        sections=sections,
        skipped=skipped + [f"{t.label}: result missing ({t.path})" for t in missing],
        results_table=results_table,
        study_text=results.study_file.read_text(encoding="utf-8"),
        versions=software_versions(),
        comparison=comparison_table(summary),
        tables=_theory_tables(results, summary),
    )
    index = out / "index.html"
    _write_text(index, page)
    report(progress, 3, 3, f"{len(unique)} figures")
    return index


def _points_text(results: StudyResults, points: str) -> str:
    """Where the per-point figures are drawn, for the overview."""
    drawn = figure_points(results.grid, points)
    if points == "all":
        return f"at every state point ({len(drawn)}; forcespace report --points all)"
    return (
        f"at {len(drawn)} of {len(results.grid)} state points, those nearest the paper's "
        f"examples: {', '.join(p.label for p in drawn)} (forcespace report --points "
        "representative; --points all draws every point)"
    )


def _overview_scalars(summary: StudySummary) -> list[tuple[str, Any]]:
    """The study-wide numbers, phi_DST as a value or a bound (:func:`phi_dst_text`)."""
    sc = summary.scalars
    rows: list[tuple[str, Any]] = []
    for key, value in sc.items():
        if key == "phi_dst":
            value = phi_dst_text(value, summary.phi, sc.get("phi_dst_err", math.nan))
        elif key == "phi_dst_sim":
            value = phi_dst_text(value, summary.phi)
        elif key == "phi_dst_err":
            continue
        rows.append((key, value))
    return rows


def _theory_tables(results: StudyResults, summary: StudySummary) -> list[tuple[str, str, Table]]:
    """The page's "theory against simulation" tables (point by point; trends)."""
    if not summary.has("mu_sim"):
        return []
    return [
        (
            "Theory against simulation, point by point",
            "The test the paper proposes: at every grid point the theory's mu* (corrected "
            "route: inverted potential and mechanical estimator; the paper's literal route: "
            "bare V2, uniform sampling, N_v^3) beside the simulated mu, with standard errors. "
            f"Red: a mu* the calibration flags, a Monte Carlo g2 with chi2/bin above "
            f"{THEORY_CHI2_LIMIT:g} against the data, a Monte Carlo run not converged. "
            "f_p* implied: the f_p* for which the point's own box is the free-energy "
            "minimum; one f_p* can only track mu if it is the same at every point.",
            theory_table(summary, _theory_flags(results, summary)),
        ),
        (
            "Theory against simulation: trends",
            "Direction of mu from the lowest to the highest sigma at each phi, and from the "
            "lowest to the highest phi at each sigma, and how many steps agree. Red: a "
            "theory route whose direction differs from the simulation's.",
            trend_table(summary),
        ),
    ]
