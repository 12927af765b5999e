"""The seed paper's numbers, defined once (issue 15 item 4).

Every default that is the paper's own value reads it from here, so that a number is
written once and cited once. "Main text" and "SI" refer to the seed paper
(``/work/shared/seed/000_243052bb1485afd6.txt``: main text, then the supplementary
information); METHODS.md decisions are the project's conventions where the paper is
silent. Plain floats and ints, exactly as the defaults held them before (the content
keys of results hash the parameters' values, so these must not change).

Numbers the paper gives that forcespace deliberately does not use by default (they are
documented where the choice is made, :mod:`forcespace.montecarlo.sample`): the vertex
displacement "from a Gaussian distribution with variance 1e-4" and a box move "at
every tenth Monte Carlo step" (SI, Monte Carlo sampling of the energy function).

>>> round((1.0 + 1.0 / (F_P_STAR * SIGMA_BOX**2)) ** -0.5, 4) == IDEAL_GAS_MU_STAR
True
"""

from __future__ import annotations

__all__ = [
    "CALIBRATION_PHI",
    "CALIBRATION_SIGMA",
    "EPSILON_FIT_N_V",
    "EPSILON_N_MC",
    "EPSILON_N_V",
    "EPSILON_POWER",
    "FERMI_STEEPNESS",
    "F_P_STAR",
    "H_CO",
    "H_HC",
    "IDEAL_GAS_MU_STAR",
    "N_V",
    "SIGMA_BOX",
]

# --- the tiling box and the vertex gas -------------------------------------------

SIGMA_BOX: float = 15.0
"""sigma_box = Gamma_yy = -Gamma_xx of the force-tiling box [force units of the heights].

SI, "Monte Carlo Sampling of the Energy function": "We fix Gamma_yy = -Gamma_xx =
sigma = 15 as observed from the data" (units not stated). forcespace scales each state
point's forces so that its mean Gamma_yy is this value (METHODS.md decision 7). Not
the imposed shear stress sigma_xy, which the paper also writes sigma."""

F_P_STAR: float = 6.5e-4
"""f_p*, the "pressure" conjugate to the tiling area A [1/force units^2].

Main text, after the free energy f(mu; phi, sigma): "We fix f_p* = 6.5 x 10^-4 to
reproduce the observed value of mu at phi = 0.8 and sigma_xy = 100 sigma_0" (also the
caption of the epsilon figure). forcespace fits it by default (METHODS.md decision 13);
this is the start value and the fixed one."""

N_V: int = 3000
"""N_v, the number of vertices of a force tiling at N = 2000 particles.

SI, the epsilon sampling: "N_v ~ 3000 points, which is the actual number of vertices
observed in the force tiles from the NESS"; the free energies of the main text's
epsilon figure (inset) are at N_v = 3000."""

IDEAL_GAS_MU_STAR: float = 0.3572
"""mu* of the ideal vertex gas (V = 0) at F_P_STAR and SIGMA_BOX, to four digits.

Not in the paper: derived from its numbers (METHODS.md section 0 item 7 and section 5.2),
mu* = (1 + 1/(f_p* sigma^2))^(-1/2) = 0.357197... for f_p* = 6.5e-4, sigma = 15. The
Monte Carlo's default starting box (``MonteCarloParams.mu_init``) is this rounded value.
"""

# --- the effective potential (SI) ---------------------------------------------------

H_HC: float = 0.02
"""h_HC of the hard core V_2,HC(h) = exp((h_HC/|h|)^2) - 1 [force units].

SI, Monte Carlo sampling: "we choose h_HC = 0.02"."""

H_CO: float = 10.0
"""h_CO, the centre of the Fermi cut-off 1/(1 + exp(3(|h| - h_CO))) [force units].

SI, Monte Carlo sampling: "a Fermi function that falls off sharply at a distance
h_CO = 10"."""

FERMI_STEEPNESS: float = 3.0
"""k = 3 of the Fermi cut-off 1/(1 + exp(k(|h| - h_CO))) [1/force units] (SI, the
equation of V_phi,sigma(h))."""

# --- the paper's estimator of epsilon (SI) ----------------------------------------

EPSILON_N_V: tuple[int, ...] = (128, 256, 512, 768, 1024)
"""The vertex numbers at which the SI samples epsilon(mu, N_v): "N_v = 128, 256, 512,
768 and 1024" (SI, and the caption of its N_v-scaling figure)."""

EPSILON_N_MC: tuple[int, ...] = (50000, 50000, 50000, 37500, 25000)
"""Configurations N_MC per mu at each of EPSILON_N_V.

SI: "The number of MC steps, N_MC, ranged from 25000 for N_v = 1024 to 50000 for
N_v = 512"; the counts at 128 and 256 (those of 512) and at 768 (the midpoint) are
forcespace's reading of "ranged"."""

EPSILON_FIT_N_V: tuple[int, ...] = (512, 1024)
"""The sizes whose epsilon is extrapolated to N_v: "we used the epsilon(mu, N_v)
computation for smaller sizes (N_v = 512 and 1024) to extrapolate to N_v = 3000" (SI)."""

EPSILON_POWER: float = 3.0
"""The exponent of the SI's scaling form epsilon(mu, N_v) = N_v^3 e(mu)."""

# --- the calibration and jamming point (main text) ---------------------------------

CALIBRATION_PHI: float = 0.80
"""phi of the state that fixes f_p* and mu_c: f_p* reproduces the simulated mu "at
phi = 0.8 and sigma_xy = 100 sigma_0", and "we choose mu_c to be mu(0.8, 100)" (main
text, the DST condition)."""

CALIBRATION_SIGMA: float = 100.0
"""sigma_xy of that state [sigma_0 = F_0/(6 pi a^2)] (main text, as CALIBRATION_PHI)."""
