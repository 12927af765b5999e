"""The paper's numbers, stated beside the report's figures.

Every value is from the seed paper (Thomas et al., PRL 121, 128002 (2018), main text
and Supplemental Material) unless marked "derived": H, xi and I from the SI's fit
parameters C, a, b (the formulas of :mod:`forcespace.correlation.clustering`), and the
ideal-gas mu* from the free energy of a vertex gas without interactions. The texts cite
nothing outside the paper and this repository (a test checks the files they name exist).

:data:`PAPER_TEXT` maps a summary column or figure id to one sentence;
:data:`PAPER_POINT_VALUES` gives point-specific values, keyed by column, as
``{(phi, sigma): value}``, shown in the tables beside the measured ones.

>>> PAPER_POINT_VALUES["peak_height"][(0.76, 10.0)]
45.352
>>> paper_value("xi_hwhm", 0.76, 10)
0.0595
>>> paper_value("xi_hwhm", 0.78, 10) is None
True
"""

from __future__ import annotations

import math

from forcespace.paper import SIGMA_BOX

__all__ = ["PAPER_POINT_VALUES", "PAPER_REFERENCE_LINES", "PAPER_TEXT", "paper_value"]

PAPER_POINT_VALUES: dict[str, dict[tuple[float, float], float]] = {
    "fit_c": {(0.76, 10.0): 5.17576},
    "fit_a": {(0.76, 10.0): 0.438877},
    "fit_b": {(0.76, 10.0): 43.8752},
    "peak_height": {(0.76, 10.0): 45.352},
    "xi_hwhm": {(0.76, 10.0): 0.0595},
    "intensity": {(0.76, 10.0): 2.19693},
}
"""Point-specific values of the paper: the radial fit at phi = 0.76, sigma = 10 sigma0 (SI)."""

PAPER_REFERENCE_LINES: dict[str, float] = {
    "sigma_box": SIGMA_BOX,
    "n1_script": 0.0,
}
"""Columns for which the paper states one value for every state point (drawn as a line)."""

PAPER_TEXT: dict[str, str] = {
    "sigma_box": "Paper: sigma = Gamma_yy = -Gamma_xx = 15 'as observed' (units not stated); "
    "forcespace divides each state point's forces by the one constant F_s that makes the mean "
    "Gamma_yy 15 (TilingParams.scale = 'sigma_box'), so this checks the scaling, not the "
    "physics.",
    "p_script": "Paper (SI, 'Constraints on the stress'): P-script = Gamma_yx - Gamma_xy = 2 L P, "
    "so mu ~ 2 sigma / P-script when N1-script is small; with sigma = 15 it grows as mu falls "
    "(e.g. about 90 at mu = 0.33). The SI plots it (its 'Observed P' figure) without a value.",
    "n1_script": "Paper (SI): N1-script = Gamma_yx + Gamma_xy is small against P-script at every "
    "state point (N1 ~ 0), so that mu ~ 2 sigma / P-script.",
    "rho_v": "Paper: rho_v = N_v/A with N_v ~ 3000 vertices at N = 2000 (SI); it is the "
    "ideal-gas pressure scale of the vertex gas.",
    "n_v": "Paper: N_v ~ 3000 at N = 2000 (N_v/N ~ 1.5).",
    "n_v_per_particle": "Paper: N_v ~ 3000 at N = 2000, N_v/N ~ 1.5.",
    "mu_sim": "Paper: mu decreases as phi increases and as sigma increases (main text, "
    "Fig. 3); the lowest simulated mu is mu_c = 0.285.",
    "mu_tiling": "The tiling box's own mu = 2 sigma / P-script is that of the pair forces "
    "the tiling is built from; the simulated mu also holds the solvent's share of the stress, "
    "so the two differ by it.",
    "peak_height": "Paper (SI, phi = 0.76, sigma = 10): H = C(e^{1/a} - 1) = 45.352 "
    "(derived from C = 5.17576, a = 0.438877).",
    "xi_hwhm": "Paper (SI, phi = 0.76, sigma = 10): xi = 0.0595 (half-width at half-maximum, "
    "although the SI calls it the FWHM).",
    "intensity": "Paper (SI, phi = 0.76, sigma = 10): I = int_0^xi g2 dh = 2.19693 (derived).",
    "theta_1": "Paper (main text, Fig. 2): the lobes of g2 rotate with sigma and phi; no "
    "numbers are given.",
    "theta_2": "Paper (main text, Fig. 2): the lobes of g2 rotate with sigma and phi; no "
    "numbers are given.",
    "mc_mu": "Paper: MC with displacement variance 1e-4, a box move every tenth step, "
    "beta = 1; its g2 must overlay the data's (Fig. 2c).",
    "mc_traces": "Paper (SI): N_MC = 25,000 (N_v = 1024) to 50,000 (N_v = 512) "
    "configurations; epsilon settles after about 20,000.",
    "mu_star_raw": "Ideal-gas limit (derived: the minimum of f_p* A(mu) - ln A(mu)): mu* = "
    "(1 + 1/(f_p* sigma^2))^(-1/2) = 0.3572 at f_p* = 6.5e-4, sigma = 15.",
    "mu_star": "Paper: f_p* = 6.5e-4, chosen so that mu*(phi = 0.80, sigma = 100) equals the "
    "simulated mu there; mu* decreases with phi and sigma (Fig. 3).",
    "mu_comparison": "Paper (Fig. 3): theory and simulation agree by construction at "
    "(0.80, 100) and follow the same trends elsewhere.",
    "viscosity": "Paper (Fig. 4a): eta = K mu (mu - mu_c)^-2 with mu_c = mu*(0.80, 100) "
    "reproduces the simulated flow curves and their thickening.",
    "eta_vs_mu": "Paper: mu_c = 0.285 (the lowest simulated mu) for the eta-mu plot; "
    "eta ~ mu (mu - mu_c)^-2.",
    "flow_diagram": "Paper (Fig. 4b): two DST roots for 0.785 <= phi <= 0.8 with "
    "mu_c = mu*(0.80, 100).",
    "g2_comparison": "Paper (Fig. 2c): the g2 of the Monte Carlo vertex gas overlays the "
    "data's g2 (also the test of the box map's orientation: docs/theory.md, 'Orientation').",
    "g2_map": "Paper (Fig. 2a): anisotropic g2(h) with two lobes whose angles change with phi "
    "and sigma, and a sharp clustering peak at h = 0.",
    "radial_fit": "Paper (SI, phi = 0.76, sigma = 10): g2 = 1 + C(exp(1/(a + b h^2)) - 1) with "
    "C = 5.17576, a = 0.438877, b = 43.8752 (H = 45.352, xi = 0.0595, I = 2.19693).",
    "lobe_profile": "Paper (Fig. 2a): two lobes in the angular profile of g2; no angles given.",
    "tiling": "Paper (Fig. 1b): the force tiling of a flowing suspension; larger polygons are "
    "grains with higher stress.",
    "force_network": "Paper (Fig. 1a): a sheared suspension of 2000 frictional disks with its "
    "pair forces.",
    "potential": "Paper: V2 = -ln(g2/g2_radial) plus the hard core (h_HC = 0.02) and a Fermi "
    "cut-off at h_CO = 10, steepness 3.",
    "nv_scaling": "Paper (SI): epsilon(mu, N_v) collapses as N_v^3 over N_v = 128 ... 1024 and "
    "is extrapolated to N_v ~ 3000 (docs/theory.md section 2 measures the paper's protocol).",
    "convergence": "Paper (SI): the mu-averaged epsilon settles for N_MC ~ 20,000.",
    "epsilon": "Paper (SI, phi = 0.79, sigma = 5, mu = 0.33, N_v = 512): the energy per "
    "vertex of uniform configurations.",
    "free_energy": "Paper (Eq. 6): f(mu) = f_p* A(mu) - ln A(mu) + epsilon/N_v, minimum at mu*.",
    "eta_r": "Paper (SI): LF_DEM 2D monolayer, N = 2000, relative viscosity including the solvent.",
    "frictional_fraction": "Wyart-Cates: the frictional fraction rises from 0 to 1 across "
    "the thickening stress (main text).",
}
"""One sentence per summary column or figure id: what the paper says about it."""


def paper_value(column: str, phi: float, sigma: float) -> float | None:
    """The paper's value of ``column`` at (phi, sigma), or ``None`` if it gives none."""
    for (p, s), value in PAPER_POINT_VALUES.get(column, {}).items():
        if math.isclose(p, phi, abs_tol=1e-9) and math.isclose(s, sigma, rel_tol=1e-9):
            return value
    return None
