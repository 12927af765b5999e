"""The page's comparison tables: the study's headline numbers beside the paper's
(:func:`comparison_table`), and theory against simulation point by point
(:func:`theory_table`) and in its trends (:func:`theory_tables`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from forcespace.io.hdf5 import is_complete
from forcespace.paper import F_P_STAR, SIGMA_BOX
from forcespace.report.elements import Table
from forcespace.report.load import StudyResults
from forcespace.report.numbers import phi_dst_text, plus_minus
from forcespace.report.paper import paper_value
from forcespace.report.summary import StudySummary
from forcespace.report.trends import sigma_trend, trend_table

__all__ = [
    "THEORY_CHI2_LIMIT",
    "comparison_table",
    "theory_flags",
    "theory_table",
    "theory_tables",
]


THEORY_CHI2_LIMIT = 2.0
"""chi2 per bin of the Monte Carlo g2 against the data above which g2 is not reproduced."""


def theory_flags(results: StudyResults, summary: StudySummary) -> list[tuple[str, str]] | None:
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
                plus_minus(mu[k], mu_err[k]),
                plus_minus(own[k], own_err[k]),
                own_flag,
                plus_minus(paper[k], paper_err[k]),
                paper_flag,
                chi2[k] if np.isfinite(chi2[k]) else "n/a",
                conv,
                plus_minus(fp[k], fp_err[k]),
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


def theory_tables(results: StudyResults, summary: StudySummary) -> list[tuple[str, str, Table]]:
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
            theory_table(summary, theory_flags(results, summary)),
        ),
        (
            "Theory against simulation: trends",
            "Direction of mu from the lowest to the highest sigma at each phi, and from the "
            "lowest to the highest phi at each sigma, and how many steps agree. Red: a "
            "theory route whose direction differs from the simulation's.",
            trend_table(summary),
        ),
    ]


def _g2_reproduced(summary: StudySummary) -> str:
    chi2 = summary.column("mc_g2_chi2")[0]
    finite_chi2 = chi2[np.isfinite(chi2)]
    if finite_chi2.size == 0:
        return "n/a (no chi2 recorded)"
    return f"{int(np.sum(finite_chi2 <= THEORY_CHI2_LIMIT))} of {finite_chi2.size} points"


def _nanmean(x: Any) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.mean(x[np.isfinite(x)])) if np.any(np.isfinite(x)) else float("nan")


def comparison_table(summary: StudySummary) -> Table:
    """The study's headline numbers beside the paper's: the force tiling, mu and phi_DST,
    the trends of mu along sigma, and the radial fit at the paper's (0.76, 10)."""
    rows = [
        *_tiling_rows(summary),
        *_mu_and_dst_rows(summary),
        *_trend_rows(summary),
        *_radial_fit_rows(summary),
    ]
    return Table(("quantity", "this study", "paper", "note"), tuple(rows))


def _tiling_rows(summary: StudySummary) -> list[tuple[Any, ...]]:
    """sigma_box, |N1-script| / P-script and N_v / N against the paper's."""
    p_script = summary.column("p_script")[0]
    n1_script = summary.column("n1_script")[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        n1_ratio = _nanmean(np.abs(n1_script) / p_script)
    return [
        (
            "sigma_box = mean Gamma_yy",
            _nanmean(summary.column("sigma_box")[0]),
            SIGMA_BOX,
            "set by the force scale F_s (TilingParams.scale = 'sigma_box')",
        ),
        ("|N1-script| / P-script", n1_ratio, "~0", "mean over state points"),
        (
            "N_v / N",
            _nanmean(summary.column("n_v_per_particle")[0]),
            "~1.5",
            "N_v ~ 3000 at N = 2000; LF_DEM frames 1.33-1.48",
        ),
    ]


def _mu_and_dst_rows(summary: StudySummary) -> list[tuple[Any, ...]]:
    """f_p*, mu_c, the lowest simulated mu and phi_DST of the theory and the simulation."""
    sc = summary.scalars
    return [
        (
            "f_p*",
            sc.get("f_p_star", float("nan")),
            F_P_STAR,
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
    ]


def _trend_rows(summary: StudySummary) -> list[tuple[Any, ...]]:
    """mu against sigma (simulation, both theory routes) and whether g2 is reproduced."""
    return [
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


def _radial_fit_rows(summary: StudySummary) -> list[tuple[Any, ...]]:
    """The radial fit's parameters at (0.76, 10), the SI's point; none off the grid."""
    hit = np.flatnonzero(np.isclose(summary.phi, 0.76) & np.isclose(summary.sigma, 10.0))
    if not hit.size:
        return []
    k = int(hit[0])
    return [
        (
            f"radial fit at (0.76, 10): {label}",
            summary.column(name)[0][k],
            paper_value(name, 0.76, 10.0),
            "SI; H, xi, I derived from its C, a, b",
        )
        for name, label in (
            ("fit_c", "C"),
            ("fit_a", "a"),
            ("fit_b", "b"),
            ("peak_height", "H"),
            ("xi_hwhm", "xi (HWHM)"),
            ("intensity", "I"),
        )
    ]
